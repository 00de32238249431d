"""Contact against closed-form solutions: Hertz line contact and a two-ring shrink fit."""
import math

import numpy as np
import pytest

from fem import elasticity, meshes
from fem.constraints import ConstraintBuilder, mean_motion_rows
from fem.contact import ContactPair
from fem.hertz import e_star_plane_stress, line_contact
from fem.material import Material
from fem.recovery import nodal_stress, von_mises
from fem.rigid import RigidPlane
from fem.solver import Problem, Settings, Step
from fem.surface import Surface, p2_line_shape

E, NU = 206000.0, 0.3


def _hertz(R: float, h_far: float, h_contact: float, reuse: bool = True, eps: float | None = None,
           pressure_check: bool = False):
    """Half disc of radius R (mm) pushed 0.004·R onto a rigid flat in two increments (the R = 10 mm
    case scaled: zone 0.08·R); returns the model, the contact pair and the solved problem.
    ``pressure_check``: the pressure-error check of the gear's flanks (E* = E on a rigid flat)."""
    m = meshes.half_disc(R, h_far, h_contact, 0.08 * R)
    K = elasticity.stiffness(m, {"disc": Material(E, NU)}, 1.0)
    top = m.node_dofs(m.facet_nodes("disc_top"))
    cb = ConstraintBuilder(m.ndof)
    cb.prescribe(top[1], -0.004 * R)
    cb.prescribe(top[0], 0.0)
    dm = cb.build()
    pair = ContactPair("hertz", Surface.from_model(m, "disc_arc"), RigidPlane((0, 0), (0, 1)), 1.0, m.ndof,
                       eps=10 * E / h_contact if eps is None else eps)
    if pressure_check:
        pair.pressure_modulus = e_star_plane_stress(E, math.inf)
    pr = Problem(K, dm, [pair], Settings(max_penetration=0.05e-3), reuse_states=reuse)
    pr.run_step(Step("load", 2, apply=lambda t: np.zeros(dm.nq), u_D_scale=lambda t: t))
    return m, pair, pr


def test_hertz_cylinder_on_rigid_flat_plane_stress():
    """Half disc R = 10 mm pressed on a rigid flat by a prescribed approach (plane stress, E* = E).

    With the measured load P (N/mm): a = √(4PR/(πE*)), p0 = 2P/(πa), p(x) = p0√(1 − x²/a²).
    Tolerances: peak pressure and half-width 3 %, distribution 5 % pointwise over |x| ≤ 0.8a;
    penetration at convergence ≤ 0.05 µm (augmented Lagrangian). Plane stress has no out-of-plane
    stress, so McEwen's subsurface field gives max von Mises = p0 at the surface centre (σx = σz =
    −p0 there; plane strain would give 0.557·p0 at 0.70a deep): the recovered nodal von Mises
    maximum is p0 within 5 % (L2 projection of a P1 stress on a contact 10 elements wide), at
    less than 0.2a depth — the reason the FS maximum of a loaded tooth tip is its peak pressure."""
    R = 10.0
    m, pair, pr = _hertz(R, 1.0, 0.02)
    st = pair.evaluate(pr.u())
    assert pair.penetration(st) <= 0.05e-3
    assert pair.open_pressure(st) <= 0.05e-3     # complementarity: no pressure on an open gap
    P = np.sum(pair.w * st.p)
    a = np.sqrt(4 * P * R / (np.pi * E))
    p0 = 2 * P / (np.pi * a)
    assert 0.02 < a / R < 0.1  # a genuine small-contact regime
    x, p = st.x[0].ravel(), st.p.ravel()
    assert abs(p.max() / p0 - 1) < 0.03
    a_fe = np.abs(x[p > 0]).max()
    assert abs(a_fe / a - 1) < 0.03
    c = np.abs(x) <= 0.8 * a
    ph = p0 * np.sqrt(1 - x[c] ** 2 / a**2)
    assert np.abs(p[c] / ph - 1).max() < 0.05
    b_h, p0_h = line_contact(P, R, e_star_plane_stress(E, math.inf))   # fem/hertz.py, the same closed form
    assert abs(b_h / a - 1) < 1e-12 and abs(p0_h / p0 - 1) < 1e-12 and abs(p.max() / p0_h - 1) < 0.03
    vm = von_mises(nodal_stress(m, {"disc": Material(E, NU)}, pr.u()))
    X = m.node_coords()
    i = int(np.argmax(vm))
    assert abs(vm[i] / p0 - 1) < 0.05 and X[1, i] < 0.2 * a, (vm[i] / p0, X[:, i] / a)


def _hertz_errors(pair, pr, R):
    st = pair.evaluate(pr.u())
    P = np.sum(pair.w * st.p)
    a = np.sqrt(4 * P * R / (np.pi * E))
    p0 = 2 * P / (np.pi * a)
    x, p = st.x[0].ravel(), st.p.ravel()
    return pair.penetration(st), p.max() / p0 - 1, np.abs(x[p > 0]).max() / a - 1


def test_hertz_small_round_needs_the_pressure_error_check():
    """The R = 10 mm Hertz test scaled to dca160's FS tip round, R = 0.03 mm (a ≈ 1.3 µm, 50 nm
    facets): geometry and load scale, so the exact answer is the same in units of R, but 0.05 µm of
    penetration is now ~2Rδ/a² ≈ 1.8 of the contact's own approach. With the flanks' former penalty
    (E/m, m = 0.3175 mm) the Uzawa loop stops on the absolute bound with the peak pressure far off
    (measured: peak −28 %, half-width +61 %; so the check below is not vacuous); with the size penalty E*/h_j and the
    pressure-error check (``ContactPair.pressure_error`` ≤ 1 %) it meets the R = 10 mm test's 3 %
    on peak and half-width."""
    R = 0.03
    _, pair, pr = _hertz(R, 0.1 * R, 0.002 * R, eps=E / 0.3175)
    pen, dp0, da = _hertz_errors(pair, pr, R)
    assert pen <= 0.05e-3 and dp0 < -0.10 and da > 0.3, (pen, dp0, da)
    _, pair, pr = _hertz(R, 0.1 * R, 0.002 * R, eps=E / 0.3175, pressure_check=True)
    pen, dp0, da = _hertz_errors(pair, pr, R)
    st = pair.evaluate(pr.u())
    assert pair.pressure_error(st) <= 0.01
    assert abs(dp0) < 0.03 and abs(da) < 0.03, (pen, dp0, da)


def test_shrink_fit_two_rings_deformable_master():
    """Inner ring 10–15.05 mm (E = 100 GPa, ν = 0.25) in an outer ring 15–25 mm (206 GPa, 0.3):
    radial interference δ = 0.05 mm on non-matching meshes. Lamé: δ = p·b[(1/E_o)((c²+b²)/(c²−b²)+ν_o)
    + (1/E_i)((b²+a²)/(b²−a²)−ν_i)]. Pressure within 1 % at every slave point; the resultant vanishes."""
    a, b, c, d = 10.0, 15.0, 25.0, 0.05
    m = meshes.two_rings(a, b, b + d, c, 1.0, 0.3)
    mats = {"outer": Material(206000.0, 0.3), "inner": Material(100000.0, 0.25)}
    K = elasticity.stiffness(m, mats, 1.0)
    cb = ConstraintBuilder(m.ndof)
    mean_motion_rows(cb, Surface.from_model(m, "inner_in"), "inner")
    mean_motion_rows(cb, Surface.from_model(m, "outer_out"), "outer")
    dm = cb.build()
    pair = ContactPair("fit", Surface.from_model(m, "inner_out"), Surface.from_model(m, "outer_in"), 1.0,
                       m.ndof, eps=10 * 206000 / 0.3, search_radius=0.1)
    pr = Problem(K, dm, [pair])
    pr.run_step(Step("fit", 1, apply=lambda t: np.zeros(dm.nq)))
    st = pair.evaluate(pr.u())
    bb = b + d / 2
    pex = d / (bb / 206000.0 * ((c**2 + bb**2) / (c**2 - bb**2) + 0.3)
               + bb / 100000.0 * ((bb**2 + a**2) / (bb**2 - a**2) - 0.25))
    assert np.abs(st.p / pex - 1).max() < 0.01
    assert pair.penetration(st) <= 0.05e-3
    assert pair.open_pressure(st) <= 0.05e-3     # complementarity: no pressure on an open gap
    # the axisymmetric answer on two unstructured meshes: the slave's contact resultant vanishes by
    # symmetry, not by equilibrium (no reaction is compared: that would follow from the residual)
    F = pair.force_vector(st)
    assert np.hypot(*F) < 1e-5 * pex * 2 * np.pi * bb


def test_insertion_rule_excludes_nodes_that_start_inside():
    """FS teeth are meshed undeformed and start inside CS teeth near the minor axis: at insertion
    a slave node is a candidate only if its weighted gap is ≥ −tol. On the shrink-fit pair every
    node starts δ = 0.05 mm inside (geometry), so tol = δ/2 excludes all, tol = 2δ none."""
    d = 0.05
    m = meshes.two_rings(10.0, 15.0, 15.0 + d, 25.0, 1.5, 0.5)
    pair = ContactPair("fit", Surface.from_model(m, "inner_out"), Surface.from_model(m, "outer_in"), 1.0,
                       m.ndof, eps=1.0, search_radius=0.1, enabled=False)
    u0 = np.zeros(m.ndof)
    st = pair.evaluate(u0)
    assert np.all(st.pn == 0)                     # disabled: no pressure
    assert pair.insert(u0, 0.5 * d) == pair.lam.size
    assert np.all(pair.evaluate(u0).pn == 0)      # excluded nodes carry nothing
    assert pair.insert(u0, 2 * d) == 0
    st = pair.evaluate(u0)
    assert np.allclose(st.gn, -d, rtol=1e-6)      # curved facets: the gap is the exact −δ
    assert np.all(st.pn > 0)



def test_excluded_nodes_return_once_their_gap_opens():
    """A node excluded at insertion comes back as a candidate when its weighted gap has opened
    (``ContactPair.readmit``, at the start of every increment after a converged one): the shrink-fit
    pair with every node excluded; the inner ring shrunk radially by 2δ opens every gap to +δ, and
    all nodes return; at the undeformed state (gap −δ) none does."""
    d = 0.05
    m = meshes.two_rings(10.0, 15.0, 15.0 + d, 25.0, 1.5, 0.5)
    pair = ContactPair("fit", Surface.from_model(m, "inner_out"), Surface.from_model(m, "outer_in"), 1.0,
                       m.ndof, eps=1.0, search_radius=0.1, enabled=False)
    u0 = np.zeros(m.ndof)
    assert pair.insert(u0, 0.5 * d) == pair.lam.size
    assert pair.readmit(pair.evaluate(u0)) == 0
    X = m.node_coords()
    inner = m.body_nodes("inner")
    dofs = m.node_dofs(inner)
    u = np.zeros(m.ndof)
    r = np.hypot(*X[:, inner])
    u[dofs[0]], u[dofs[1]] = -2 * d * X[0, inner] / r, -2 * d * X[1, inner] / r
    st = pair.evaluate(u)
    assert np.allclose(st.gn, d, rtol=1e-3)
    assert pair.readmit(st) == pair.lam.size
    assert np.all(pair.candidate)


def test_reused_contact_states_give_identical_results():
    """Problem.reuse_states (the contact states of the point the line search accepted are reused by
    the next Newton iteration) changes no number: Hertz problem solved both ways, bit-identical
    displacements and multipliers, and with fewer contact evaluations."""
    out = []
    for reuse in (False, True):
        _, pair, pr = _hertz(10.0, 2.0, 0.1, reuse)
        out.append((pr.q.copy(), pair.lam.copy(), pr.stats.get("contact_reused", 0)))
    (q0, l0, n0), (q1, l1, n1) = out
    assert np.array_equal(q0, q1) and np.array_equal(l0, l1)
    assert n0 == 0 and n1 > 0


def test_points_without_a_master_drop_out_of_the_node_gap():
    """The FS flank (10 < r < 12 mm) overlaps a CS flank that ends at r = 11 by dalpha: the slave
    node at r = 11 has master points on its inner facet only. Its weighted gap is the mean of the
    gaps it has (−r·sin(dalpha), within the 0.25 mm facet's spread of r), so it is closed and
    pressed, not opened by the points with no master (before: each counted as +search_radius);
    nodes beyond have no master (open, no pressure), and the traction is zero wherever no master
    point was found."""
    from fem.surface import Surface

    dalpha = 1e-4
    m = meshes.sectors(-dalpha, r_cs_out=11.0)
    pair = ContactPair("edge", Surface.from_model(m, "fs_flank"), Surface.from_model(m, "cs_flank"), 1.0,
                       m.ndof, eps=2e5, search_radius=0.01)
    st = pair.evaluate(np.zeros(m.ndof))
    X = m.node_coords()
    d = m.node_dofs(np.arange(X.shape[1]))
    node = np.full(m.ndof, -1)
    node[d[0]] = np.arange(X.shape[1])
    rn = np.hypot(*X[:, node[pair.node_xdof]])
    edge = np.argmin(np.abs(rn - 11.0))
    assert abs(rn[edge] - 11.0) < 1e-9
    inside = (rn > 10.0 + 1e-9) & (rn < 11.0 - 1e-9)   # the gap is linear in r: hat-weighted means are exact
    assert np.allclose(st.gn[inside], -rn[inside] * np.sin(dalpha), rtol=1e-9)
    # the edge node has its inner facet only: the φ-weighted mean radius of that facet, 11 − h/3
    assert st.gn[edge] == pytest.approx(-(11.0 - 0.25 / 3) * np.sin(dalpha), rel=1e-9)
    assert st.pn[edge] > 0
    beyond = rn > 11.0 + 1e-9
    assert np.all(st.pn[beyond] == 0) and np.all(~st.node_ok[beyond])
    assert np.all(st.p[~st.found] == 0)


def _arc_surface(R: float, th: np.ndarray, dof0: int, outward: float) -> tuple[Surface, int]:
    """P2 facets on the circle of radius R (mm) between the polar angles ``th`` (rad, from +Y
    towards +X), with their own DOFs from ``dof0``; ``outward`` = +1: normal away from the centre."""
    t0, t1 = th[:-1], th[1:]
    nf, nv = t0.size, th.size
    pt = lambda t: R * np.stack([np.sin(t), np.cos(t)])
    X = np.stack([pt(t0), pt(t1), pt(0.5 * (t0 + t1))], axis=1)
    vd, md = dof0 + 2 * np.arange(nv), dof0 + 2 * nv + 2 * np.arange(nf)
    dofs = np.stack([np.stack([vd[:-1], vd[1:], md]), np.stack([vd[:-1], vd[1:], md]) + 1])
    nrm = outward * np.stack([np.sin(0.5 * (t0 + t1)), np.cos(0.5 * (t0 + t1))])
    d = X[:, 1] - X[:, 0]
    sign = np.sign(np.sum(np.stack([d[1], -d[0]]) * nrm, axis=0))
    return Surface(np.arange(nf), X, dofs, nrm, sign, R * (t1 - t0)), dof0 + 2 * (nv + nf)


def test_closest_point_on_a_graded_master_matches_the_exact_foot_point():
    """A master arc (R = 5 mm) of 25 µm facets with a 5 µm stretch of 0.2 µm ones (a tip-contact
    core beside the flank, as on dca160's default mesh), and slave points 0.5 µm above it over
    both junctions. Beside a junction the four nearest facet midpoints are all small facets while
    the foot point lies on the large one (measured before the completeness check: feet up to
X. Every point must find the exact foot point
    of the circle: its radial projection, gap |x| − R. Tolerance 1e-8 mm: the P2 facet deviates
    from the circle by ≈ (L/2)⁴/R³ ≈ 2e-10 mm on the 25 µm facets."""
    R = 5.0
    big = 0.025 / R
    th_m = np.concatenate([np.arange(-0.05, 0.0, big), np.linspace(0.0, 0.005 / R, 26),
                           np.arange(0.005 / R + big, 0.05 + 1e-12, big)])
    master, n1 = _arc_surface(R, th_m, 0, +1.0)
    slave, n2 = _arc_surface(R + 0.5e-3, np.linspace(-0.002, 0.004, 61), n1, -1.0)
    pair = ContactPair("graded", slave, master, 1.0, n2, eps=1.0, search_radius=0.01)
    u = np.zeros(n2)
    xf = pair.slave_points(u).reshape(2, -1)
    g, n, found, facet, xi = pair._project(u, xf)
    assert found.all()
    foot = np.einsum("cif,if->cf", master.X[:, :, facet], p2_line_shape(xi))
    exact = R * xf / np.hypot(*xf)
    assert np.abs(foot - exact).max() < 1e-8
    assert np.abs(g - (np.hypot(*xf) - R)).max() < 1e-8
    assert np.abs(n - xf / np.hypot(*xf)).max() < 1e-8


def test_line_search_slope_equals_the_full_residual():
    """The line search evaluates only the contact forces along q + α·dq and takes the rest of
    R from R(q) and one product K_T dq (``Problem._slope``); on the solved Hertz disc, with a
    q spring and a held column added, slope and residual vector must equal the full residual's
    R(q + α·dq)·dq and R(q + α·dq) for steps that open and close contact nodes. Tolerance 1e-9
    of the terms' size: the two differ by the round-off of the affine split."""
    m, pair, pr = _hertz(10.0, 1.0, 0.05)
    f = np.zeros(pr.dofmap.nq)
    pr.set_q_spring(3, 1e4)
    pr.hold(5)
    rng = np.random.default_rng(0)
    R0 = pr.residual(pr.q, pr.mu, f)[0]
    for scale in (1e-4, 1e-3):            # mm: against the 0.04 mm approach, nodes switch
        dq = scale * rng.standard_normal(pr.dofmap.nq)
        dq[5] = 0.0                        # a held column does not move (Newton keeps it)
        slope, R_at = pr._slope(dq, R0)
        for a in (0.3, 1.0):
            R = pr.residual(pr.q + a * dq, pr.mu, f)[0]
            s, fa = slope(a)
            ref = np.linalg.norm(R) * np.linalg.norm(dq) + abs(float(R0 @ dq))
            assert abs(s - float(R @ dq)) <= 1e-9 * ref
            assert np.linalg.norm(R_at(a, fa) - R) <= 1e-9 * np.linalg.norm(R0)
    st0, st1 = pair.evaluate(pr.u()), pair.evaluate(pr.u(pr.q + dq))
    assert np.sum((st0.pn > 0) != (st1.pn > 0)) > 0   # the last step did switch contact nodes
