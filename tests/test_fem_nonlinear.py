"""Geometrically nonlinear elasticity (fem.total_lagrangian): invariants, the consistent tangent,
the elastica, and the plain ring on the cam against CalculiX NLGEOM and thin-ring theory."""
import math

import numpy as np
import pytest
from scipy import sparse
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from fem import elasticity, meshes
from fem.constraints import ConstraintBuilder, mean_motion_rows
from fem.contact import ContactPair
from fem.linsolve import AnalysedPattern, UpperPart
from fem.material import Material
from fem.recovery import nodal_stress
from fem.rigid import CamContour
from fem.solver import Problem, Settings, Step
from fem.surface import Surface
from fem.symmetry import half_turn_pairs
from fem.total_lagrangian import TotalLagrangian

E, NU = 206000.0, 0.3
R_M, A, T = 24.745, 24.745 + 0.3175, 0.55      # dca160's rim and cam (a = r_m + w0* m)


@pytest.fixture(scope="module")
def small_ring():
    m = meshes.polar_ring(10.0, 11.0, 3, 96)
    mats = {"fs": Material(E, NU)}
    return m, mats, TotalLagrangian(m, mats, 2.0)


def _nodal(m, field_of_X):
    """A displacement vector from a function of the reference node coordinates (2, n) → (2, n)."""
    X = m.node_coords()
    d = m.node_dofs(np.arange(X.shape[1]))
    u = np.zeros(m.ndof)
    U = field_of_X(X)
    u[d[0]], u[d[1]] = U[0], U[1]
    return u


def test_rigid_rotation_gives_zero_stress(small_ring):
    """u = (R − I)X for a rotation of 0.05 rad (the rim turns by ≈ 0.03 rad on the cam): F = R,
    E = 0 exactly, so stress and internal force vanish to round-off (|H| ~ 0.05: the products
    of the strain carry ~1e-17 relative error, × E = 2e5 MPa → < 1e-8 MPa). The linear model's
    strain of the same field is −θ²/2 ≈ −1.25e-3: 300 MPa."""
    m, mats, tl = small_ring
    th = 0.05
    R = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    u = _nodal(m, lambda X: R @ X - X)
    assert np.abs(tl.stress(u)).max() < 1e-7
    f = tl.force(u)
    K = elasticity.stiffness(m, mats, 2.0)
    assert np.abs(f).max() < 1e-10 * np.abs(K @ u).max()
    lin = elasticity.stress_at_quadrature(m, mats, u)
    assert np.abs(lin).max() > 200.0


def test_tangent_equals_finite_differences_of_the_internal_force(small_ring):
    """K_T(u)·v against the central difference (f(u + hv) − f(u − hv))/2h at a state with
    displacement gradients ~0.05 (rotations and strains well beyond the gear's): the difference
    error is O(h²·|f'''|) ≈ 1e-12 relative for h = 1e-7; measured 1.2e-11. Symmetric (a
    potential's Hessian) to round-off. At u = 0 the tangent is the linear stiffness."""
    m, mats, tl = small_ring
    rng = np.random.default_rng(1)
    u = _nodal(m, lambda X: 0.05 * np.stack([np.sin(X[1]), np.cos(X[0])]) + 1e-3 * rng.normal(size=X.shape))
    v = rng.normal(size=m.ndof)
    Kt = tl.tangent(u)
    h = 1e-7
    fd = (tl.force(u + h * v) - tl.force(u - h * v)) / (2 * h)
    assert np.linalg.norm(fd - Kt @ v) < 1e-9 * np.linalg.norm(Kt @ v)
    assert abs(Kt - Kt.T).max() < 1e-14 * abs(Kt).max()
    K = elasticity.stiffness(m, mats, 2.0)
    assert abs(tl.tangent(np.zeros(m.ndof)) - K).max() < 1e-14 * abs(K).max()


def test_small_displacements_reduce_to_the_linear_model(small_ring):
    """f_int(u) = K u + O(|H|²): at |H| ~ 1e-6 the two differ by ~1e-6 relative, at 1e-4 by 1e-4
    (the quadratic terms of the strain): the linear model is the nonlinear one's first order."""
    m, mats, tl = small_ring
    K = elasticity.stiffness(m, mats, 2.0)
    rel = []
    for s in (1e-6, 1e-4):
        u = _nodal(m, lambda X: s * np.stack([np.sin(X[1]), np.cos(X[0])]))
        rel.append(np.linalg.norm(tl.force(u) - K @ u) / np.linalg.norm(K @ u))
    assert rel[0] < 5e-6 and 20 < rel[1] / rel[0] < 500


def test_q_space_tangent_equals_the_projected_tangent(small_ring):
    """tangent_upper (element entries scattered once-found positions, ties ±1) equals the upper
    triangle of Tᵀ K_T T of the tangent elements; its pattern arrays are the same object on every
    call (the linear solver keys its layout positions on it); a tangent element coupling beyond
    the leading block is refused."""
    m, mats, _ = small_ring
    half = np.arange(m.mesh.nelements // 2)
    tl = TotalLagrangian(m, mats, 2.0, tangent_elements=half)
    X = m.node_coords()
    sl, ms = half_turn_pairs(X, [np.arange(X.shape[1])])
    cb = ConstraintBuilder(m.ndof)
    cb.tie(m.node_dofs(sl), m.node_dofs(ms), -1.0)
    dm = cb.build()
    tl.bind(dm.T)
    rng = np.random.default_rng(2)
    u = dm.T @ rng.normal(size=dm.nq) * 1e-2
    rows, cols, vals = [], [], []
    for e in np.array_split(half, 3):
        Ke = tl.element_tangents(u, e)
        d = m.basis.element_dofs.T[e]
        rows.append(np.broadcast_to(d[:, :, None], Ke.shape).ravel())
        cols.append(np.broadcast_to(d[:, None, :], Ke.shape).ravel())
        vals.append(Ke.ravel())
    Kh = sparse.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                           shape=(m.ndof, m.ndof)).tocsr()
    ref = sparse.triu(dm.T.T @ Kh @ dm.T).tocsr()
    U1, U2 = tl.tangent_upper(u), tl.tangent_upper(2 * u)
    assert abs(U1 - ref).max() < 1e-13 * abs(ref).max()
    assert U1.indptr is U2.indptr or np.shares_memory(U1.indptr, U2.indptr)
    assert U1.nnz == ref.nnz
    with pytest.raises(ValueError, match="beyond the leading"):
        tl.bind(dm.T, size=dm.nq // 3)
    # the fixed part: the linear stiffness of the other elements
    K_rest = elasticity.stiffness(m, mats, 2.0, elements=np.arange(m.mesh.nelements // 2, m.mesh.nelements))
    assert abs(tl.K_fixed - K_rest).max() == 0.0


def test_fixed_pattern_part_in_the_factorisation():
    """AnalysedPattern with an UpperPart: the factor of base + part solves the summed matrix, and a
    second part with new values on the same pattern reuses the analysis (no new analysis)."""
    rng = np.random.default_rng(3)
    n = 60
    B = sparse.random(n, n, density=0.08, random_state=4)
    base = (B @ B.T + n * sparse.identity(n)).tocsr()
    C = sparse.random(n // 2, n // 2, density=0.2, random_state=5)
    Cs = (C + C.T).tocsr()
    U = sparse.triu(Cs).tocsr()
    key = object()
    ap = AnalysedPattern()
    pad = sparse.csr_matrix((n - n // 2, n - n // 2))
    full = base + sparse.block_diag([Cs, pad])
    b = rng.normal(size=n)
    x = ap.factor(base, extra=UpperPart(U, key)).solve(b)
    assert np.linalg.norm(full @ x - b) < 1e-10 * np.linalg.norm(b)
    na = len(ap.log)
    U2 = sparse.csr_matrix((2 * U.data, U.indices, U.indptr), shape=U.shape)
    full2 = base + sparse.block_diag([2 * Cs, pad])
    x2 = ap.factor(base, extra=UpperPart(U2, key)).solve(b)
    assert np.linalg.norm(full2 @ x2 - b) < 1e-10 * np.linalg.norm(b)
    assert len(ap.log) == na
    v = rng.normal(size=n)
    y = UpperPart(U, key).matvec(v)
    assert np.allclose(y[: n // 2], Cs @ v[: n // 2]) and not y[n // 2:].any()


def _elastica_tip(alpha: float) -> tuple[float, float, float]:
    """Inextensible, shear-rigid cantilever (Euler's elastica) under a dead transverse tip force:
    θ'' = −α cos θ in s/L, θ(0) = 0, θ'(1) = 0 (α = P L²/EI), by shooting on θ'(0) with a
    12-digit ODE integration. Returns the tip rotation, x/L and y/L."""
    def rhs(s, y):
        return [y[1], -alpha * math.cos(y[0]), math.cos(y[0]), math.sin(y[0])]

    def end(k0):
        return solve_ivp(rhs, (0.0, 1.0), [0.0, k0, 0.0, 0.0], rtol=1e-12, atol=1e-14).y[:, -1]

    th, _, x, y = end(brentq(lambda k: end(k)[1], 0.0, alpha))
    return th, x, y


def test_cantilever_large_tip_force_against_the_elastica():
    """A strip L/h = 100 clamped at x = 0, a dead transverse force at the tip with PL²/EI = 2: the
    tip turns by 0.78 rad and moves 0.50 L sideways (the linear model: 0.67 L, no shortening).
    Against the elastica: tip position within 2e-4·L and rotation within 2e-4 (the continuum's
    shear and Poisson deformation, (E/G)(h/L)²/(4κ_s) ≈ 8e-5; measured 5e-5 and 9e-5).
    (A dead tip *couple* is not the elastica's pure moment: the loaded face's own deformation
    changes its moment arm, measured +0.34 % at 0.74 rad, so the test uses the tip force, whose
    moment arm is the load point's position.)"""
    L, h, b, alpha = 10.0, 0.1, 1.0, 2.0
    m = meshes.strip(L, h, 200, 4)
    mats = {"beam": Material(E, NU)}
    tl = TotalLagrangian(m, mats, b)
    cb = ConstraintBuilder(m.ndof)
    cb.prescribe(m.node_dofs(m.facet_nodes("beam_left")).ravel(), 0.0)
    dm = cb.build()
    P = alpha * E * (b * h**3 / 12) / L**2
    tip = Surface.from_model(m, "beam_right")
    _, N, w, _ = tip.quadrature(4)
    f = np.zeros(m.ndof)
    np.add.at(f, tip.dofs[1].T, np.einsum("iq,fq->fi", N, w) * P / h)
    pr = Problem(elasticity.stiffness(m, mats, b), dm, [], Settings(), elastic=tl)
    pr.run_step(Step("tip force", 2, apply=lambda t: t * (dm.T.T @ f)))
    u = pr.u()
    X = m.node_coords()
    d = m.node_dofs(np.arange(X.shape[1]))
    x = X + np.stack([u[d[0]], u[d[1]]])
    k = np.argmin(np.hypot(X[0] - L, X[1] - h / 2))
    kt, kb = np.argmin(np.hypot(X[0] - L, X[1] - h)), np.argmin(np.hypot(X[0] - L, X[1]))
    v = x[:, kt] - x[:, kb]
    th, xt, yt = _elastica_tip(alpha)
    assert np.hypot(x[0, k] - L * xt, x[1, k] - (L * yt + h / 2)) < 2e-4 * L
    assert abs(math.atan2(-v[0], v[1]) / th - 1) < 2e-4


# ---------------------------------------------------------------------------- the ring on the cam
def _ring_on_cam(nonlinear: bool, t: float = T, n_r: int = 4, n_t: int = 2000, max_penetration: float = 0.05e-3):
    """A plain ring r_m ± t/2 (plane stress, 10 mm face, structured P2, n_r × n_t cells) pushed
    out by the growing dca160 cam (the inward parallel curve at t/2 of the same-perimeter
    ellipse) in one increment; half-turn ties and the bore's mean rotation hold its rigid motion."""
    m = meshes.polar_ring(R_M - t / 2, R_M + t / 2, n_r, n_t)
    mats = {"fs": Material(E, NU)}
    K = elasticity.stiffness(m, mats, 10.0)
    tl = TotalLagrangian(m, mats, 10.0) if nonlinear else None
    bore = Surface.from_model(m, "fs_in")
    cb = ConstraintBuilder(m.ndof)
    X = m.node_coords()
    sl, ms = half_turn_pairs(X, [np.arange(X.shape[1])])
    cb.tie(m.node_dofs(sl), m.node_dofs(ms), -1.0)
    mean_motion_rows(cb, bore, "bore", translation=False)
    dm = cb.build()
    pair = ContactPair("cam", bore, CamContour.grown(R_M, A, t / 2, 0.0), 10.0, m.ndof, eps=E / R_M)

    def grow(s):
        pair.master = CamContour.grown(R_M, A, t / 2, s)
        return np.zeros(dm.nq)

    pr = Problem(K, dm, [pair], Settings(max_penetration=max_penetration), elastic=tl)
    pr.run_step(Step("assembly", 1, apply=grow))
    u = pr.u()
    d = m.node_dofs(np.arange(X.shape[1]))
    x = X + np.stack([u[d[0]], u[d[1]]])
    S = nodal_stress(m, mats, u, stress_q=tl.stress(u) if nonlinear else None)
    return {"m": m, "pair": pair, "u": u, "X": X, "x": x, "S": S, "n_t": n_t, "n_r": n_r, "t": t}


def _ring_figures(r: dict) -> dict:
    """The CalculiX comparison's figures: bore–cam gaps at the minor axis and at 45° (µm), the
    bore's radial displacement at the minor axis (mm), the contact extent from the major axis
    (deg: the last bore node carrying pressure), the bore hoop stress at the major and minor axes
    (MPa) and the total cam force (N)."""
    n_t, X, x, pair = r["n_t"], r["X"], r["x"], r["pair"]
    cam = pair.master
    st = pair.evaluate(r["u"])
    k90, k45 = n_t // 4, n_t // 8
    node = {int(v): i for i, v in enumerate(pair.node_xdof)}
    d = r["m"].node_dofs(np.arange(n_t))
    pn = st.pn[[node[int(v)] for v in d[0]]]
    ang = np.degrees(np.arctan2(X[0, :n_t], X[1, :n_t]))
    from_major = np.minimum(np.abs(ang), 180 - np.abs(ang))
    return {"gap_minor_um": 1e3 * float(cam.gap(x[:, [k90]])[0][0]),
            "gap_45_um": 1e3 * float(cam.gap(x[:, [k45]])[0][0]),
            "u_r_minor_mm": float(np.hypot(*x[:, k90]) - np.hypot(*X[:, k90])),
            "extent_deg": float(from_major[pn > 0].max()),
            "hoop_major_MPa": float(r["S"][0, 0]), "hoop_minor_MPa": float(r["S"][1, k90]),
            "cam_force_N": float(np.sum(pair.w * st.p))}


def _same_arc_length_deviation(r: dict) -> tuple[np.ndarray, np.ndarray]:
    """Distance (mm) of each mid-surface node (r = r_m) from the neutral ellipse's point at the same
    arc length from the major axis (the conjugate theory's kinematics), and the nodes' angle from
    the major axis (deg). Arc length of the ellipse (b sin τ, a cos τ) by the trapezoidal rule on
    4·10⁵ intervals (error ~1e-10 mm)."""
    n_t, X, x = r["n_t"], r["X"], r["x"]
    cam = r["pair"].master
    mid = (r["n_r"] // 2) * n_t + np.arange(n_t)
    tau = np.linspace(0.0, 2 * np.pi, 400_001)
    speed = np.hypot(cam.b * np.cos(tau), cam.a * np.sin(tau))
    s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(tau))])
    th = np.mod(np.arctan2(X[0, mid], X[1, mid]), 2 * np.pi)
    tq = np.interp(R_M * th * s[-1] / (2 * np.pi * R_M), s, tau)
    ex = np.stack([cam.b * np.sin(tq), cam.a * np.cos(tq)])
    ang = np.degrees(np.arctan2(X[0, mid], X[1, mid]))
    return np.hypot(*(x[:, mid] - ex)), np.minimum(np.abs(ang), 180 - np.abs(ang))


@pytest.fixture(scope="module")
def ring_nl():
    return _ring_on_cam(True)


@pytest.fixture(scope="module")
def ring_nl_exact():
    """The same with the penetration bounded at 1e-7 mm (0.1 nm): the exact-contact limit."""
    return _ring_on_cam(True, max_penetration=1e-7)


@pytest.fixture(scope="module")
def ring_lin():
    return _ring_on_cam(False)


# CalculiX 2.20 on the same ring and cam (4 × 2000 quadratic plane-stress elements, frictionless
# node-to-surface penalty contact). CCX_LINEAR, CCX_NLGEOM: the figures of the team's first comparison
# (issue 30; its deck is lost). CCX_NLGEOM_K: the runs of validation/calculix (quarter ring, the cam a
# kinematic layer of CPS8) at penalty slopes K = 1e4 and 1e7 MPa/mm, penetration 4.4 and 0.005 nm:
# the extent shrinks with the penetration (57.15, 56.25, 55.80, 55.62° at K = 1e4 … 1e7), every other
# figure stays within 0.01 µm and 0.1 %. The first comparison's ±59.6° is where the gap has already
# opened to 10 nm: not the converged extent (docs/validation.md).
CCX_LINEAR = {"gap_minor_um": 8.59, "gap_45_um": 0.32, "u_r_minor_mm": -0.31096, "extent_deg": 38.1,
              "hoop_major_MPa": -90.71, "hoop_minor_MPa": 83.52, "cam_force_N": 23.0}
CCX_NLGEOM = {"gap_minor_um": 0.58, "gap_45_um": 0.00, "u_r_minor_mm": -0.31897, "extent_deg": 59.6,
              "hoop_major_MPa": -90.53, "hoop_minor_MPa": 87.46, "cam_force_N": 28.3}
CCX_NLGEOM_K = {
    1e4: {"gap_minor_um": 0.612, "gap_45_um": -0.0016, "u_r_minor_mm": -0.31894, "extent_deg": 57.15,
          "hoop_major_MPa": -90.51, "hoop_minor_MPa": 87.38, "cam_force_N": 28.24},
    1e7: {"gap_minor_um": 0.602, "gap_45_um": 0.0000, "u_r_minor_mm": -0.31895, "extent_deg": 55.62,
          "hoop_major_MPa": -90.51, "hoop_minor_MPa": 87.39, "cam_force_N": 28.27},
}


def _check_against(fig: dict, ref: dict, extent_tol: float | None = 1.0) -> None:
    """Gaps within 0.05 µm and u_r within 0.05 µm (the contact tolerance; CalculiX's figures are
    given to 0.01 µm or better), stresses and the cam force within 2 %, the contact extent within
    ``extent_tol`` degrees (None: not compared)."""
    assert abs(fig["gap_minor_um"] - ref["gap_minor_um"]) <= 0.05
    assert abs(fig["gap_45_um"] - ref["gap_45_um"]) <= 0.05
    assert abs(fig["u_r_minor_mm"] - ref["u_r_minor_mm"]) <= 0.05e-3
    for k in ("hoop_major_MPa", "hoop_minor_MPa", "cam_force_N"):
        assert abs(fig[k] / ref[k] - 1) <= 0.02, k
    if extent_tol is not None:
        assert abs(fig["extent_deg"] - ref["extent_deg"]) <= extent_tol


CCX_LINEAR_K1E6 = {"gap_minor_um": 8.600, "gap_45_um": 0.2871, "u_r_minor_mm": -0.31095, "extent_deg": 36.18,
                   "hoop_major_MPa": -90.67, "hoop_minor_MPa": 83.48, "cam_force_N": 23.00}   # penetration 0.14 nm


def test_linear_ring_on_the_cam_against_calculix(ring_lin):
    """The linear model lifts off the cam: 8.6 µm at the minor axis, contact over ±36–38° only
    (default penalty, 5 nm: 8.593 µm, 0.284 µm at 45°, ±37.8°, −90.66 / 83.48 MPa, 23.01 N, against
    the first comparison; exact contact, 0.1 nm: 8.586 µm, 0.286 µm, ±36.0°, against CalculiX at
    K = 1e6, 0.14 nm: ±36.18°)."""
    _check_against(_ring_figures(ring_lin), CCX_LINEAR)
    _check_against(_ring_figures(_ring_on_cam(False, max_penetration=1e-7)), CCX_LINEAR_K1E6)


def test_nonlinear_ring_on_the_cam_against_calculix_nlgeom(ring_nl, ring_nl_exact):
    """Geometrically nonlinear: the ring stays on the cam to ±56–57° and is 0.58–0.59 µm off it at
    the minor axis. With the default penalty (penetration 5.2 nm; measured 0.588 µm, −0.002 µm at
    45°, u_r −0.318962 mm, ±57.42°, −90.49 / 87.40 MPa, 28.31 N) against the first comparison's
    figures (extent not compared: see CCX_NLGEOM_K) and CalculiX at a like penetration (K = 1e4,
    4.4 nm: ±57.15°); in the exact-contact limit (measured 0.577 µm, ±55.80°, 28.33 N) against
    CalculiX's stiffest penalty (K = 1e7: ±55.62°). At the major axis the bore's hoop stress is the
    thin-ring bending stress of the cam's curvature, −E(t/2)(a/b² − 1/r_m) = −90.44 MPa, within
    0.5 % (curved-beam and contact-pressure corrections)."""
    fig = _ring_figures(ring_nl)
    _check_against(fig, CCX_NLGEOM, extent_tol=None)
    _check_against(fig, CCX_NLGEOM_K[1e4])
    _check_against(_ring_figures(ring_nl_exact), CCX_NLGEOM_K[1e7])
    cam = ring_nl["pair"].master
    thin = -E * (T / 2) * (cam.a / cam.b**2 - 1 / R_M)
    assert abs(fig["hoop_major_MPa"] / thin - 1) < 0.005


def test_mid_surface_on_the_same_arc_length_point_of_the_neutral_ellipse(ring_nl, ring_lin):
    """The conjugate theory places each rim point at the point of the neutral ellipse with the
    same arc length from the major axis. Over the engagement zones (≤ 45° from the major axis)
    the nonlinear ring's mid-surface is there within 0.1 µm (measured 0.081 µm at 45°, 0.054 at
    30°); the linear one is 1.9 µm off at 45° (0.27 / 0.77 µm at 20 / 30°): more than the
    backlash the designs differ by."""
    dev, ang = _same_arc_length_deviation(ring_nl)
    assert dev[ang <= 45.0].max() < 0.1e-3
    dev_l, ang_l = _same_arc_length_deviation(ring_lin)
    assert dev_l[np.argmin(np.abs(ang_l - 45.0))] > 1.5e-3


def _mid_perimeter_stretch(r: dict) -> float:
    """Deformed over reference length of the mid-surface node polygon, minus 1 (the chord error,
    (2π/n_t)²/24 ≈ 4e-7 relative, is common to both and cancels to first order)."""
    mid = (r["n_r"] // 2) * r["n_t"] + np.arange(r["n_t"])
    length = lambda P: np.sum(np.hypot(*(np.roll(P, -1, axis=1) - P)))   # noqa: E731
    return length(r["x"][:, mid]) / length(r["X"][:, mid]) - 1.0


def test_membrane_strain_vanishes_as_the_ring_thins(ring_nl, ring_lin):
    """An inextensible ring on a same-perimeter ellipse: as t → 0 the nonlinear ring's mid-surface
    stretch vanishes like t² (the membrane-to-bending stiffness ratio; measured 4.0e-6, 1.03e-6,
    2.6e-7 at t = 0.55, 0.275, 0.1375 mm: × 3.9 per halving), while the linear model's
    "inextensible" ring is too long by (9/16)(w0/r_m)² = 9.3e-5 at any thickness (its
    displacement w0 cos 2θ radially, −(w0/2) sin 2θ along the ring leaves a slope 1.5 w0 sin 2θ/r_m
    of second order): 14 µm of excess rim, which the linear model takes up by lifting off."""
    st = [_mid_perimeter_stretch(ring_nl)] + [_mid_perimeter_stretch(_ring_on_cam(True, t=t)) for t in (T / 2, T / 4)]
    assert 0 < st[0] < 5e-6
    assert all(3.5 < a / b < 4.5 for a, b in zip(st[:-1], st[1:]))
    w0 = A - R_M
    assert abs(_mid_perimeter_stretch(ring_lin) / (9 / 16 * (w0 / R_M) ** 2) - 1) < 0.03
