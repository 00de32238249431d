"""Plane-stress P2 elasticity against exact solutions: patch test and Lamé's thick cylinder."""
import numpy as np
import pytest

from fem import elasticity, meshes
from fem.constraints import ConstraintBuilder, mean_motion_rows
from fem.material import Material
from fem.recovery import facet_trace, nodal_stress, principal, von_mises
from fem.solver import Problem, Step
from fem.surface import Surface, pressure_load

E, NU = 206000.0, 0.3


def _solve_static(model, K, cb, f=None):
    pr = Problem(K, cb.build(), [])
    fq = pr.dofmap.T.T @ f if f is not None else np.zeros(pr.dofmap.nq)
    pr.run_step(Step("static", 1, apply=lambda t: t * fq, u_D_scale=lambda t: t))
    return pr


def test_patch_linear_field_exact():
    """A linear displacement on the boundary of an unstructured mesh is reproduced to round-off,
    and so is the constant stress it implies (P2, isoparametric boundary)."""
    m = meshes.rectangle(2.0, 1.0, 0.3)
    mat = {"plate": Material(E, NU)}
    K = elasticity.stiffness(m, mat, 1.0)
    X = m.node_coords()
    A = np.array([[1e-3, 2e-3], [-5e-4, 3e-3]])
    c = np.array([1e-3, -2e-3])
    d = m.node_dofs(np.arange(X.shape[1]))
    uex = np.zeros(m.ndof)
    uu = A @ X + c[:, None]
    uex[d[0]], uex[d[1]] = uu
    bd = m.node_dofs(m.facet_nodes("plate_boundary")).ravel()
    cb = ConstraintBuilder(m.ndof)
    cb.prescribe(bd, uex[bd])
    pr = _solve_static(m, K, cb)
    err = np.abs(pr.u() - uex).max() / np.abs(uex).max()
    assert err < 1e-12, err
    lam, mu = Material(E, NU).plane_stress_lame()
    exx, eyy, gxy = A[0, 0], A[1, 1], A[0, 1] + A[1, 0]
    s_ex = np.array([lam * (exx + eyy) + 2 * mu * exx, lam * (exx + eyy) + 2 * mu * eyy, mu * gxy])
    S = nodal_stress(m, mat, pr.u())
    assert np.abs(S - s_ex[:, None]).max() / np.abs(s_ex).max() < 1e-10


def test_lame_thick_cylinder_plane_stress():
    """Internal pressure p on a ring a = 10, b = 20 mm: σθ(a) = p(b² + a²)/(b² − a²) within 0.5 %
    at every bore node (recovered nodal stress), u_r(a) within 0.1 %; rigid modes held by the
    bore's mean translation/rotation, whose reactions must vanish."""
    a, b, p = 10.0, 20.0, 100.0
    m = meshes.ring(a, b, 1.0, h_in=0.25)
    mat = {"ring": Material(E, NU)}
    K = elasticity.stiffness(m, mat, 1.0)
    sin = Surface.from_model(m, "ring_in")
    cb = ConstraintBuilder(m.ndof)
    mean_motion_rows(cb, sin, "bore")
    pr = _solve_static(m, K, cb, pressure_load(sin, p, 1.0, m.ndof))
    u = pr.u()
    nodes = m.facet_nodes("ring_in")
    dd, XX = m.node_dofs(nodes), m.node_coords()[:, nodes]
    th = np.arctan2(XX[1], XX[0])
    S = nodal_stress(m, mat, u)[:, nodes]
    s_th = S[0] * np.sin(th) ** 2 + S[1] * np.cos(th) ** 2 - 2 * S[2] * np.sin(th) * np.cos(th)
    s_ex = p * (b**2 + a**2) / (b**2 - a**2)
    assert np.abs(s_th / s_ex - 1).max() < 0.005
    ur = (u[dd[0]] * XX[0] + u[dd[1]] * XX[1]) / np.hypot(*XX)
    ur_ex = p * a**2 / (E * (b**2 - a**2)) * ((1 - NU) * a + (1 + NU) * b**2 / a)
    assert np.abs(ur / ur_ex - 1).max() < 1e-3
    assert max(abs(v) for v in pr.reaction_rows().values()) < 1e-6 * p * a
    # von Mises / principal at the bore: σr = −p, σθ = s_ex
    s1, s2 = principal(S)
    assert np.allclose(s1, s_ex, rtol=5e-3) and np.allclose(s2, -p, rtol=0.05, atol=2.0)
    vm_ex = np.sqrt(s_ex**2 + s_ex * p + p**2)
    assert np.abs(von_mises(S) / vm_ex - 1).max() < 0.005


def test_facet_trace_between_nodes():
    """The trace of a nodal P2 field along facets: a quadratic field is reproduced exactly on
    straight facets (to round-off), so a peak between nodes is found to the sampling resolution
    that a max over the nodes misses; on a curved boundary the sample positions stay on the
    circle to the P2 geometric error (~h⁴/R³, far below 1e-6·R)."""
    m = meshes.rectangle(2.0, 1.0, 0.3)
    X = m.node_coords()
    x0 = 0.6371                                          # not a node: facets are ~0.3 long

    def q(x):
        return np.stack([1.0 - (x[0] - x0) ** 2 + 0.5 * x[1], x[0] * x[1], 3.0 + 0 * x[0]])

    f = m.facets["plate_boundary"]
    n = 9
    v, xs = facet_trace(m, q(X), f, n)
    assert v.shape == (3, f.size, n) and xs.shape == (2, f.size, n)
    assert np.abs(v - q(xs)).max() < 1e-12
    bottom = np.abs(xs[1]).max(axis=1) < 1e-12
    h = np.hypot(*(m.mesh.p[:, m.mesh.facets[0, f]] - m.mesh.p[:, m.mesh.facets[1, f]])).max()
    nb = m.facet_nodes("plate_boundary")
    nodal_max = q(X[:, nb[np.abs(X[1, nb]) < 1e-12]])[0].max()
    trace_max = v[0][bottom].max()
    assert 1.0 - trace_max <= (h / (2 * (n - 1))) ** 2 + 1e-12
    assert nodal_max < trace_max                          # x0 lies between nodes
    ring = meshes.ring(10.0, 20.0, 1.0, h_in=0.25)
    _, xr = facet_trace(ring, ring.node_coords(), ring.facets["ring_in"], n)
    assert np.abs(np.hypot(*xr) - 10.0).max() < 1e-5


def test_material_rejects_bad_values():
    with pytest.raises(ValueError):
        Material(-1.0, 0.3)
    with pytest.raises(ValueError):
        Material(1.0, 0.5)


def test_rigid_ring_torque_annulus_torsion():
    """Annulus a = 10, b = 20 mm, bore clamped, outer circle tied to a rigid ring θ loaded by a
    torque T (the CS boundary condition). Closed form (pure shear, u_θ = A r + B/r):
    θ = T/(4π μ t)·(1/a² − 1/b²), within 1e-4 (measured −1.6e-6)."""
    a, b, t, T = 10.0, 20.0, 2.0, 5.0e4
    m = meshes.ring(a, b, 1.5, h_in=0.5)
    mat = Material(E, NU)
    K = elasticity.stiffness(m, {"ring": mat}, t)
    X = m.node_coords()
    cb = ConstraintBuilder(m.ndof)
    cb.prescribe(m.node_dofs(m.facet_nodes("ring_in")).ravel(), 0.0)
    out = m.facet_nodes("ring_out")
    cb.rigid_ring("theta", m.node_dofs(out), X[:, out])
    dm = cb.build()
    fq = np.zeros(dm.nq)
    fq[dm.extra["theta"]] = T
    pr = Problem(K, dm, [])
    pr.run_step(Step("torque", 1, apply=lambda s: s * fq))
    th = pr.q[dm.extra["theta"]]
    mu = mat.plane_stress_lame()[1]
    th_ex = T / (4 * np.pi * mu * t) * (1 / a**2 - 1 / b**2)
    assert abs(th / th_ex - 1) < 1e-4
    print(f"torsion: theta/theta_exact - 1 = {th / th_ex - 1:.2e}")


def test_translation_held_by_an_antipodal_tie():
    """The Lamé ring with its rigid translation held by tying two antipodal bore nodes (u_B = −u_A,
    ``ConstraintBuilder.tie``) and its rotation by the mean-rotation row, as the gear model holds
    the FS: the same solution as with the three mean-motion rows (the load is axisymmetric, so both
    sets of constraints carry no force), u_r within 0.1 % of Lamé, tie and row reactions ≈ 0; and the
    tie is built as stated (T maps the slave DOFs to −1 × the master's column)."""
    a, b, p = 10.0, 20.0, 100.0
    m = meshes.ring(a, b, 1.0, h_in=0.25)
    mat = {"ring": Material(E, NU)}
    K = elasticity.stiffness(m, mat, 1.0)
    sin = Surface.from_model(m, "ring_in")
    f = pressure_load(sin, p, 1.0, m.ndof)
    cb = ConstraintBuilder(m.ndof)
    mean_motion_rows(cb, sin, "bore")
    u_rows = _solve_static(m, K, cb, f).u()
    nodes = m.facet_nodes("ring_in")
    XX = m.node_coords()[:, nodes]
    ia = int(np.argmax(XX[0]))
    ib = int(np.argmin(np.hypot(*(XX + XX[:, [ia]]))))
    da, db = m.node_dofs(nodes[[ia]]), m.node_dofs(nodes[[ib]])
    cb = ConstraintBuilder(m.ndof)
    cb.tie(db, da, -1.0)
    mean_motion_rows(cb, sin, "bore", translation=False)
    dm = cb.build()
    T = dm.T.tocsr()
    for s_, m_ in zip(db.ravel(), da.ravel()):
        row = T[s_]
        assert row.nnz == 1 and row.data[0] == -1.0 and T[m_].indices[0] == row.indices[0]
    pr = _solve_static(m, K, cb, f)
    u = pr.u()
    # both constraint sets carry no force under the axisymmetric load; 1e-6: the ring mesh is not exactly
    # 180°-symmetric, so the two fix the rigid translation at points a discretisation error apart
    assert np.abs(u - u_rows).max() < 1e-6 * np.abs(u_rows).max()
    dd = m.node_dofs(nodes)
    ur = (u[dd[0]] * XX[0] + u[dd[1]] * XX[1]) / np.hypot(*XX)
    ur_ex = p * a**2 / (E * (b**2 - a**2)) * ((1 - NU) * a + (1 + NU) * b**2 / a)
    assert np.abs(ur / ur_ex - 1).max() < 1e-3
    r = pr.constraint_reaction_vector(f)
    assert np.abs(r[dm.tied]).max() < 1e-6 * p * a and abs(pr.reaction_rows()["bore.rot"]) < 1e-6 * p * a * a


def test_stiffness_equals_scikit_fem_assembly(monkeypatch):
    """The vectorised element-block assembly gives scikit-fem's ``asm`` of the same bilinear form
    (an independent implementation) to round-off, with two materials on curved (isoparametric)
    elements and blocks smaller than the mesh (CHUNK = 50 elements: the block seams are crossed)."""
    from skfem import asm

    m = meshes.two_rings(3.0, 4.0, 4.0, 6.0, 0.6)
    mats = {m.body_names[0]: Material(E, NU), m.body_names[1]: Material(0.5 * E, 0.25)}
    monkeypatch.setattr(elasticity, "CHUNK", 50)
    K = elasticity.stiffness(m, mats, 2.5)
    lam, mu = elasticity.lame_fields(m, mats)
    nq = m.basis.X.shape[1]
    one = np.ones((1, nq))
    K_ref = asm(elasticity.elasticity_form, m.basis, lam=lam[:, None] * one, mu=mu[:, None] * one,
                thk=2.5 * np.ones((m.mesh.nelements, nq))).tocsr()
    assert m.mesh.nelements > 50 and len(set(m.body.tolist())) == 2
    # round-off: sums of ~10 products of O(1) gradients, relative to the largest entry
    assert abs(K - K_ref).max() <= 1e-13 * abs(K_ref).max()
    # symmetric, and the rigid motions are in its null space (|u| ≤ 6 mm, ~20 entries per row:
    # round-off ≈ 1e-14 of the largest entry; 1e-10 leaves room and still catches a wrong term)
    assert abs(K - K.T).max() <= 1e-13 * abs(K_ref).max()
    X = m.node_coords()
    d = m.node_dofs(np.arange(X.shape[1]))
    for ux, uy in ((1.0, 0.0), (0.0, 1.0), (-X[1], X[0])):
        u = np.zeros(m.ndof)
        u[d[0]], u[d[1]] = ux, uy
        assert np.abs(K @ u).max() <= 1e-10 * abs(K_ref).max()


def test_l2_projection_by_cg_equals_the_direct_solve():
    """``recovery.L2Projection`` (Jacobi-preconditioned CG on the P2 mass matrix, kept between
    calls) gives the sparse-LU projection of the same fields to 1e-11 (its tolerance 1e-13 times
    the mass matrix's condition number after diagonal scaling, O(10)), on a graded mesh of two
    bodies; the mass matrix is assembled once per projection object."""
    from scipy.sparse import linalg as spla
    from skfem import asm

    from fem import recovery

    m = meshes.two_rings(3.0, 4.0, 4.0, 6.0, 0.6, h_fit=0.1)
    names = m.body_names
    mats = {names[0]: Material(E, NU), names[1]: Material(0.5 * E, 0.25)}
    rng = np.random.default_rng(5)
    u = rng.standard_normal(m.ndof) * 1e-3
    sq = elasticity.stress_at_quadrature(m, mats, u)
    proj = recovery.L2Projection(m)
    S = recovery.nodal_stress(m, mats, u, proj)
    M0 = proj._M
    sb = proj.basis()
    lu = spla.splu(asm(recovery._mass, sb).tocsc())
    ref = np.stack([lu.solve(asm(recovery._load, sb, s=f)) for f in sq])
    assert np.abs(S - ref).max() <= 1e-11 * np.abs(ref).max()
    recovery.nodal_stress(m, mats, 2 * u, proj)
    assert proj._M is M0
    proj.maxiter = 1   # CG cannot converge in one iteration: the LU fallback, and a warning saying so
    with pytest.warns(RuntimeWarning, match="CG did not reach"):
        S1 = recovery.nodal_stress(m, mats, u, proj)
    assert np.abs(S1 - ref).max() <= 1e-11 * np.abs(ref).max()
