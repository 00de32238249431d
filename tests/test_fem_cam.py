"""The rigid cam: analytic signed distance, and a toothless ring assembled on it."""
from pathlib import Path

import numpy as np
import pytest

from casefile import load_case

from conjugate.motion.kinematics import Ellipse
from fem import elasticity, meshes
from fem.constraints import ConstraintBuilder, mean_motion_rows
from fem.contact import ContactPair
from fem.material import Material
from fem.rigid import CamContour
from fem.solver import Problem, Settings, Step
from fem.surface import Surface

ROOT = Path(__file__).resolve().parent.parent
R_M, A, T = 24.745, 24.745 + 0.3175, 0.55


def test_cam_signed_distance_against_dense_contour():
    """Gap, normal and foot point against the distance to a 2·10⁶-segment polyline of
    conjugate.motion.kinematics.Ellipse.contour (independent code path; chord sagitta ~3e-11 mm)."""
    cam = CamContour.grown(R_M, A, T / 2, 1.0)
    ell = Ellipse(cam.a, cam.b, R_M)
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


def _perimeter_by_trapezoid(a: float, b: float, n: int = 4096) -> float:
    """Perimeter of the ellipse (b sin τ, a cos τ) by the trapezoidal rule on its periodic speed
    √(a² sin² τ + b² cos² τ): exponentially convergent for a smooth periodic integrand (n = 4096
    is at round-off for b/a ≈ 0.98), and independent of scipy's elliptic integrals."""
    tau = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return float(np.mean(np.hypot(a * np.sin(tau), b * np.cos(tau))) * 2 * np.pi)


@pytest.mark.parametrize("lam", [0.0, 0.25, 0.5, 1.0])
def test_cam_growth_law(lam):
    """The cam at growth λ is the inward parallel curve at t/2 of an inextensible ellipse with
    a_λ − r_m = λ(a − r_m): the cam surface lies at r_m + λ(a − r_m) − t/2 on the major axis (its gap
    is 0 there), and the neutral ellipse it offsets has the perimeter 2πr_m (checked by an
    independent quadrature, to 1e-12: the root-finding tolerance of the minor axis is 1e-16·a)."""
    c = CamContour.grown(R_M, A, T / 2, lam)
    major = R_M + lam * (A - R_M) - T / 2
    x = np.array([[0.0, 0.0], [major, -major]])
    assert np.abs(c.gap(x)[0]).max() < 1e-12
    assert abs(_perimeter_by_trapezoid(c.a, c.b) / (2 * np.pi * R_M) - 1) < 1e-12
    # the minor axis of the cam: the curve's own minor radius b_λ minus the offset, gap 0 there
    xm = np.array([[c.b - T / 2, -(c.b - T / 2)], [0.0, 0.0]])
    assert np.abs(c.gap(xm)[0]).max() < 1e-12


def test_cam_from_any_curve_is_the_parallel_curve():
    """CamContour.from_curve for a non-elliptic neutral curve (the case's cosine cam): points on the
    neutral curve moved inward along its normal by t/2 have gap 0 (to 1e-10 mm, the foot-point Newton
    tolerance scaled by the 25 mm radius), and points ±1 µm off that curve along the normal have gap
    ±1 µm — the normal from finite differences of the curve, not from the cam's own code."""
    case = load_case(ROOT / "cases" / "dca160_cosine.toml")
    curve = case.neutral
    cam = CamContour.from_curve(curve, T / 2, 1.0)
    phi = np.linspace(-np.pi, np.pi, 181)[:-1]
    h = 1e-6

    def P(p):
        r = curve.radius(p)[0]
        return np.stack([r * np.sin(p), r * np.cos(p)])

    t = (P(phi + h) - P(phi - h)) / (2 * h)
    t /= np.hypot(*t)
    n_out = np.stack([t[1], -t[0]])            # outward normal of a curve traversed clockwise
    if np.mean(np.sum(n_out * P(phi), axis=0)) < 0:
        n_out = -n_out
    on = P(phi) - (T / 2) * n_out
    assert np.abs(cam.gap(on)[0]).max() < 1e-10
    for d in (1e-3, -1e-3):
        assert np.abs(cam.gap(on + d * n_out)[0] - d).max() < 1e-10


def test_toothless_ring_assembled_on_cam():
    """A plain ring (the FS rim, r_m ± t/2) pushed out by the growing cam: forces balance (the
    contact resultant and moment vanish by the cam's symmetry), the ring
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
