"""The rigid cam: analytic signed distance, and a toothless ring assembled on it."""
import numpy as np

from conjugate.kinematics import Ellipse
from fem import elasticity, meshes
from fem.constraints import ConstraintBuilder, mean_motion_rows
from fem.contact import ContactPair
from fem.material import Material
from fem.rigid import CamContour
from fem.solver import Problem, Settings, Step
from fem.surface import Surface

R_M, A, T = 24.745, 24.745 + 0.3175, 0.55


def test_cam_signed_distance_against_dense_contour():
    """Gap, normal and foot point against the distance to a 2·10⁶-segment polyline of
    conjugate.kinematics.Ellipse.contour (independent code path; chord sagitta ~3e-11 mm)."""
    cam = CamContour.grown(R_M, A, T / 2, 1.0)
    ell = Ellipse.inextensible(R_M, A)
    assert cam.b == ell.b
    phi = np.linspace(-np.pi, np.pi, 2_000_001)
    C = ell.contour(phi, offset=T / 2)
    rng = np.random.default_rng(0)
    ang = rng.uniform(-np.pi, np.pi, 200)
    rad = ell.radius(ang)[0] - T / 2 + rng.uniform(-0.05, 0.05, 200)
    x = np.stack([rad * np.sin(ang), rad * np.cos(ang)])
    g, n, c = cam.gap(x)
    from scipy.spatial import cKDTree
    _, i = cKDTree(C).query(x.T)
    inside = np.hypot(*x) < np.hypot(*C[i].T)

    def seg_dist(P0, P1, q):
        v = P1 - P0
        s = np.clip(np.sum((q - P0) * v, axis=1) / np.sum(v * v, axis=1), 0, 1)
        return np.linalg.norm(q - P0 - s[:, None] * v, axis=1)

    q = x.T
    d = np.minimum(seg_dist(C[i - 1], C[i], q), seg_dist(C[i], C[i + 1], q))
    assert np.abs(np.abs(g) - d).max() < 1e-9
    assert np.all((g < 0) == inside)
    foot = x - g * n
    assert np.abs(cam.gap(foot)[0]).max() < 1e-12
    # curvature term: Hessian of g along the tangent by finite differences
    t = np.stack([-n[1], n[0]])
    h = 1e-4
    g2 = (cam.gap(x + h * t)[0] - 2 * g + cam.gap(x - h * t)[0]) / h**2
    assert np.allclose(g2, c, rtol=1e-3)


def test_cam_growth_law():
    """λ = 0: the bore circle; λ = 1: the case ellipse; perimeter of the neutral ellipse = 2πr_m."""
    c0 = CamContour.grown(R_M, A, T / 2, 0.0)
    x = np.array([[0.0, 3.0], [R_M - T / 2, 0.0]])
    assert np.allclose(c0.gap(x)[0], [0.0, 3.0 - (R_M - T / 2)])
    c5 = CamContour.grown(R_M, A, T / 2, 0.5)
    assert np.isclose(c5.a, R_M + 0.5 * (A - R_M))
    assert np.isclose(Ellipse(c5.a, c5.b, R_M).perimeter(), 2 * np.pi * R_M, rtol=1e-13)


def test_toothless_ring_assembled_on_cam():
    """A plain ring (the FS rim, r_m ± t/2) pushed out by the growing cam: forces balance (the
    contact resultant and moment vanish, as do the reactions of the held mean motions), the ring
    follows the cam where it carries pressure (|gap| ≤ 0.05 µm there), it lifts off near the minor
    axis, and the contact pattern has the cam's two-fold symmetry."""
    E = 206000.0
    m = meshes.ring(R_M - T / 2, R_M + T / 2, T / 3, name="fs")
    K = elasticity.stiffness(m, {"fs": Material(E, 0.3)}, 10.0)
    bore = Surface.from_model(m, "fs_in")
    cb = ConstraintBuilder(m.ndof)
    mean_motion_rows(cb, bore, "bore")
    dm = cb.build()
    pair = ContactPair("cam", bore, CamContour.grown(R_M, A, T / 2, 0.0), 10.0, m.ndof, eps=E / R_M)

    def grow(t):
        pair.master = CamContour.grown(R_M, A, T / 2, t)
        return np.zeros(dm.nq)

    pr = Problem(K, dm, [pair], Settings(max_penetration=0.05e-3))
    recs = pr.run_step(Step("assembly", 4, apply=grow))
    assert len(recs) >= 4
    st = pair.evaluate(pr.u())
    F = np.sum(pair.w * st.p)  # total normal force magnitude (N)
    assert F > 0
    # the unstructured mesh is not exactly 180°-symmetric: the resultant (held by the bore's mean
    # translation) is a round-off-to-discretisation-size residue, measured 4e-6·F
    assert np.hypot(*pair.force_vector(st)) < 1e-4 * F
    assert abs(pair.torque(st)) < 1e-4 * F * R_M
    assert max(abs(v) for v in pr.reaction_rows().values()) < 1e-4 * F * R_M
    loaded = st.p > 1e-3 * st.p.max()
    assert np.abs(st.g[loaded]).max() <= 0.05e-3
    ang = np.degrees(np.arctan2(st.x[0], st.x[1]))  # from +Y (major axis)
    assert loaded[np.abs(np.abs(ang) - 90) < 10].sum() == 0      # lifted off at the minor axis
    assert loaded[np.abs(ang) < 5].all() and loaded[np.abs(ang) > 175].all()
    # two-fold symmetry of the load: forces in the +Y and −Y halves are equal
    up = np.sum((pair.w * st.p)[st.x[1] > 0])
    assert abs(up / (F - up) - 1) < 1e-3
    # where the ring lies on the cam it takes the cam's curvature: at the major axis the outer-fibre
    # hoop stress is the thin-ring bending stress E·(t/2)·(a/b² − 1/r_m) (90.44 MPa; t/r = 0.022,
    # curved-beam and contact-pressure corrections < 1 %): measured 90.03 MPa
    from fem.recovery import nodal_stress
    S = nodal_stress(m, {"fs": Material(E, 0.3)}, pr.u())
    X = m.node_coords()
    out = m.facet_nodes("fs_out")
    th = np.arctan2(X[0, out], X[1, out])
    sel = np.abs(th) < np.radians(1.0)
    c, s_ = np.cos(th[sel]), np.sin(th[sel])
    s_th = S[0, out][sel] * c**2 + S[1, out][sel] * s_**2 - 2 * S[2, out][sel] * s_ * c
    cam = pair.master
    ring = E * (T / 2) * (cam.a / cam.b**2 - 1 / R_M)
    assert abs(s_th.mean() / ring - 1) < 0.01
