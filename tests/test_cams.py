"""Cams beyond the ellipse (conjugate/geometry/neutral.py) against independent results.

Independent references: QUADPACK (scipy.integrate.quad) for arc lengths, ∫ρ dφ and areas;
central differences for derivatives; the closed-form ellipse for an ellipse written as a
Fourier cam; the brute-force swept region (shapely union of tooth polygons) for the conjugate
points of every shape; the first-order rates of the approximate method as w0 → 0; doubled
seeding for the four-arc cam's zone bounds; a dense polyline for the rigid cam's signed distance.
"""
import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import shapely
from scipy import integrate

from casefile import CaseError, load_case, load_case_dict
from conjugate.geometry.neutral import GK_NODES, GK_WEIGHTS, G7_WEIGHTS, Ellipse, FourArcCam, FourierCam, gk15
from conjugate.envelope.solver import solve

ROOT = Path(__file__).resolve().parent.parent
BASE = tomllib.loads((ROOT / "cases" / "dca160.toml").read_text())
BASE["dca"]["tip_round"] = 0.0   # the spec's sharp tooth: these tests compare cams on the conjugate theory's tooth
FOURIER = [1.0, -0.05]          # the cam_shapes study's Fourier cam


def _sharp(case):
    """The case with the spec's sharp tooth (dca.tip_round = 0)."""
    import dataclasses

    return dataclasses.replace(case, dca=dataclasses.replace(case.dca, tip_round=0.0))


def case_with(cam: dict, **sections):
    raw = copy.deepcopy(BASE)
    raw["cam"] = cam
    for k, v in sections.items():
        raw.setdefault(k, {}).update(v)
    return load_case_dict(raw)


@pytest.fixture(scope="module")
def c160(case160_sharp):
    """The spec's sharp tooth (its results are compared with ``solutions``)."""
    return case160_sharp


@pytest.fixture(scope="module")
def curves(c160):
    w0 = c160.gear.m * c160.gear.w0_star
    return {
        "ellipse": c160.neutral,
        "cosine": FourierCam.inextensible(c160.r_m, [w0], "cosine"),
        "fourier": FourierCam.inextensible(c160.r_m, [w0 * c for c in FOURIER]),
        "four_arc": FourArcCam.inextensible(c160.r_m, c160.a, math.radians(65.0)),
        "four_arc_40": FourArcCam.inextensible(c160.r_m, c160.a, math.radians(40.0)),
    }


def quad(f, a, b, points=None):
    """QUADPACK to 1e-14; the join of a four-arc cam is passed as a breakpoint (ρ'' jumps there)."""
    pts = [p for p in (points or ()) if min(a, b) < p < max(a, b)] or None
    v, _ = integrate.quad(f, a, b, epsabs=1e-14, epsrel=1e-14, limit=400, points=pts)
    return v


# ---------------------------------------------------------------------------- quadrature and closed forms
def test_gauss_kronrod_rule_degrees():
    """K15 integrates polynomials up to degree 22 exactly, G7 up to degree 13 (and not beyond)."""
    for k in range(23):
        exact = (1 - (-1) ** (k + 1)) / (k + 1)
        assert abs(GK_NODES**k @ GK_WEIGHTS - exact) < 1e-14
        if k <= 13:
            assert abs(GK_NODES**k @ G7_WEIGHTS - exact) < 1e-14
    assert abs(GK_NODES**14 @ G7_WEIGHTS - 2 / 15) > 1e-6
    v, e = gk15(np.cos, np.array([0.0]), np.array([1.0]))
    assert abs(v[0] - math.sin(1.0)) < 1e-15 and e[0] < 1e-9


@pytest.mark.parametrize("shape", ["cosine", "fourier"])
def test_fourier_arc_length_against_quadpack(curves, shape):
    """The Gauss–Kronrod/Hermite table against QUADPACK's adaptive 21-point rule at angles in every
    quadrant (the table folds them onto [0, π/2]): agreement 1e-12 mm (s ≈ 40 mm: 2.5e-14 relative),
    and the table's own stated error bound is below that."""
    cv = curves[shape]
    assert cv.arc_length_error < 1e-12
    for phi in (0.05, 0.4, 0.9, 1.3, math.pi / 2, 1.9, 2.8, -0.7, -2.2, 4.0):
        s_q = quad(lambda t: float(cv.speed(np.array(t))), 0.0, phi)
        assert abs(float(cv.arc_length(np.array(phi))) - s_q) < 1e-12, phi
        i_q = quad(lambda t: float(cv.radius(np.array(t))[0]), 0.0, phi)
        assert abs(float(cv.radius_integral(np.array(phi))) - i_q) < 1e-12
    assert abs(cv.perimeter() / (2 * math.pi * cv.r_m) - 1) < 1e-14          # inextensible
    assert abs(cv.area() - quad(lambda t: 0.5 * float(cv.radius(np.array(t))[0]) ** 2, 0, 2 * math.pi)) < 1e-10


@pytest.mark.parametrize("shape", ["four_arc", "four_arc_40"])
def test_four_arc_closed_forms(curves, shape):
    """Arc length, ∫ρ dφ and area in closed form against QUADPACK; G1 joins (ρ, ρ' continuous, the
    curvature jumps from 1/R1 to 1/R2); the perimeter is 2π·r_m."""
    cv = curves[shape]
    pj = cv.joins[0]
    brk = [pj, math.pi - pj, -pj, pj - math.pi, math.pi + pj]
    for phi in (0.3, pj, 0.5 * (pj + math.pi / 2), math.pi / 2, 2.3, -0.9, 3.9):
        assert abs(float(cv.arc_length(np.array(phi))) - quad(lambda t: float(cv.speed(np.array(t))), 0, phi, brk)) < 1e-12
        assert abs(float(cv.radius_integral(np.array(phi)))
                   - quad(lambda t: float(cv.radius(np.array(t))[0]), 0, phi, brk)) < 1e-12
    area_q = sum(quad(lambda t: 0.5 * float(cv.radius(np.array(t))[0]) ** 2, a, b, brk)
                 for a, b in ((0, pj), (pj, math.pi / 2)))
    assert abs(cv.area() - 4 * area_q) < 1e-10
    assert abs(cv.perimeter() / (2 * math.pi * cv.r_m) - 1) < 1e-15
    r0, r1 = cv.radius(np.array(pj), 2, 0), cv.radius(np.array(pj), 2, 1)
    assert abs(r0[0] - r1[0]) < 1e-13 and abs(r0[1] - r1[1]) < 1e-13
    k0, k1 = float(cv.curvature(np.array(pj), 0)), float(cv.curvature(np.array(pj), 1))
    assert abs(k0 - 1 / cv.R1) < 1e-15 and abs(k1 - 1 / cv.R2) < 1e-15
    assert abs(float(cv.curvature(np.array(0.1))) - 1 / cv.R1) < 1e-15
    assert abs(float(cv.curvature(np.array(1.5))) - 1 / cv.R2) < 1e-15


@pytest.mark.parametrize("shape", ["ellipse", "cosine", "fourier", "four_arc"])
def test_radius_derivatives_and_inverse(curves, shape):
    """ρ', ρ'', ρ''' against central differences (away from joins); s → φ inverts s(φ) for any s;
    ρ is even and symmetric about the X axis."""
    cv = curves[shape]
    x = np.linspace(-3.0, 3.0, 121)
    for pj in cv.joins:
        for j in (pj, -pj, math.pi - pj, pj - math.pi):
            x = x[np.abs(x - j) > 1e-3]
    h = 1e-5
    r = cv.radius(x, 3)
    for k in range(3):
        fd = (cv.radius(x + h, 3)[k] - cv.radius(x - h, 3)[k]) / (2 * h)
        # truncation h²/6·ρ⁽ᵏ⁺³⁾ ≲ 1e-10·10 mm, round-off 1e-16·25/h ≈ 3e-10 mm
        assert np.max(np.abs(fd - r[k + 1])) < 1e-8
    assert np.allclose(cv.radius(-x)[0], r[0], rtol=0, atol=1e-13)
    assert np.allclose(cv.radius(math.pi - x)[0], r[0], rtol=0, atol=1e-13)
    s = np.linspace(-100.0, 100.0, 57)
    assert np.max(np.abs(cv.arc_length(cv.phi_of_arc_length(s)) - s)) < 1e-12


def test_growth_keeps_length_and_shape(curves):
    """grown(λ): inextensible at every λ, deformation λ·w0 at the major axis, λ = 0 the circle r_m."""
    for name in ("ellipse", "cosine", "fourier", "four_arc"):
        cv = curves[name]
        for lam in (0.0, 0.3, 1.0):
            g = cv.grown(lam)
            assert abs(g.perimeter() / (2 * math.pi * cv.r_m) - 1) < 1e-13
            if lam == 0:
                assert abs(g.major_radius - cv.r_m) < 1e-12 and abs(g.minor_radius - cv.r_m) < 1e-12
        if name == "four_arc":
            assert abs(cv.grown(0.3).major_radius - (cv.r_m + 0.3 * (cv.a - cv.r_m))) < 1e-12


# ---------------------------------------------------------------------------- case keys
@pytest.mark.parametrize("cam,key,words", [
    ({"shape": "oval"}, "cam.shape", "must be 'ellipse'"),
    ({"shape": "fourier", "fourier": []}, "cam.fourier", "non-empty list"),
    ({"shape": "fourier", "fourier": [1, 0, 0, 0, 0, 0.6]}, "cam.fourier", "must be convex"),
    ({"shape": "fourier", "fourier": [0.1, 1.0]}, "cam.fourier", "two lobes"),
    ({"shape": "four_arc", "join_deg": 85.0}, "cam.join_deg", "bending stress"),
    ({"shape": "four_arc", "join_deg": 90.0}, "cam.join_deg", "(0, 90)"),
    ({"shape": "cosine", "max_bending_ratio": 0.1}, "gear.w0_star", "bending stress"),
    ({"shape": "ellipse", "join_deg": 40.0}, "cam.join_deg", "only with cam.shape = 'four_arc'"),
    ({"shape": "cosine", "fourier": [1.0]}, "cam.fourier", "only with cam.shape = 'fourier'"),
])
def test_bad_cam_keys_are_rejected(cam, key, words):
    with pytest.raises(CaseError) as ei:
        case_with(cam)
    assert ei.value.key == key and words in str(ei.value), str(ei.value)


def test_bending_limit_reports_the_ellipse_at_about_90_mpa(c160):
    """E·t/2·|κ − 1/r_m| of the dca160 ellipse: at the major axis, κ = a/b² (closed form)."""
    ell = c160.neutral
    b = ell.bending(c160.gear.t, c160.fea.E_fs)
    expect = c160.fea.E_fs * c160.gear.t / 2 * (ell.a / ell.b**2 - 1 / c160.r_m)
    assert abs(b["stress_mpa"] - expect) < 1e-9 and b["at_phi_deg"] == 0.0
    assert 85 < b["stress_mpa"] < 95


# ---------------------------------------------------------------------------- conjugate results
def ellipse_fourier_coefficients(ell: Ellipse, n: int, w0: float) -> list[float]:
    """cos 2kφ coefficients (k = 1…n, units of w0) of the ellipse's polar form (FFT, 4096 samples)."""
    N = 4096
    rho = ell.radius(np.pi * np.arange(N) / N)[0]
    ck = 2 * np.fft.rfft(rho).real / N
    return [float(ck[k] / w0) for k in range(1, n + 1)]


@pytest.mark.parametrize("method", ["precise", "approximate"])
def test_ellipse_as_fourier_reproduces_the_ellipse(c160, solutions, method):
    """The ellipse written as a 10-term Fourier cam (coefficients decay like (ε²/4)^k ≈ 0.013^k, so
    the series is exact to round-off): its inextensible mean radius is the ellipse's mean radius,
    and its zones and CS points are the closed-form ellipse's to 1e-6° and 1e-6 mm."""
    w0 = c160.gear.m * c160.gear.w0_star
    coef = ellipse_fourier_coefficients(c160.neutral, 10, w0)
    cf = case_with({"shape": "fourier", "fourier": coef})
    rho = c160.neutral.radius(np.pi * np.arange(4096) / 4096)[0]
    assert abs(cf.neutral.r0 - rho.mean()) < 1e-12
    a, b = solutions[method], solve(cf, method)
    assert [z.ends for z in a.zones] == [z.ends for z in b.zones]
    assert max(abs(p - q) for za, zb in zip(a.zones, b.zones) for p, q in zip(za.x_deg, zb.x_deg)) < 1e-6
    pa, pb = a.points(), b.points()
    assert len(pa["x2"]) == len(pb["x2"])
    assert np.max(np.hypot(pa["x2"] - pb["x2"], pa["y2"] - pb["y2"])) < 1e-6


@pytest.fixture(scope="module")
def cam_solutions():
    """Conjugate solutions of the three new shapes (the shipped cases' cams and the study's Fourier cam)."""
    cases = {"cosine": _sharp(load_case(ROOT / "cases" / "dca160_cosine.toml")),
             "four_arc": _sharp(load_case(ROOT / "cases" / "dca160_fourarc.toml")),
             "fourier": case_with({"shape": "fourier", "fourier": FOURIER})}
    return {(s, m): solve(c, m) for s, c in cases.items() for m in ("precise", "approximate")}


@pytest.mark.parametrize("shape", ["cosine", "four_arc", "fourier"])
@pytest.mark.parametrize("method", ["precise", "approximate"])
def test_points_on_swept_boundary(cam_solutions, shape, method):
    """Valid conjugate points lie on the boundary of the region swept by the tooth (shapely union of
    tooth polygons every 0.02°, outline chords of 2 µm: sagitta 0.7 nm on ρ ≥ 0.63 mm — measured
    0.0007 µm for every shape; the issue's bound 0.05 µm), covered ones inside it; every branch point
    is a root (|f| < 1e-9) or, on a cam-join connector, lies where f jumps across zero."""
    from conjugate.envelope.meshing import Meshing
    from test_conjugate_zones import swept_region

    res = cam_solutions[(shape, method)]
    reg = swept_region(res, step_deg=0.02)
    p = res.points()
    d = shapely.distance(shapely.points(p["x2"], p["y2"]), reg.boundary)
    assert np.max(d) <= 0.05e-3, np.max(d)
    for b in res.branches:
        deep = (~b.valid) & (b.depth > 1e-4)
        pts = b.q[deep]
        inside = shapely.contains_xy(reg, pts[:, 0], pts[:, 1])
        inbox = shapely.contains_xy(shapely.envelope(reg), pts[:, 0], pts[:, 1])
        assert np.all(inside[inbox])
    mesh = Meshing(res.flank, res.kinematics, 1)
    for b in res.branches:
        on = np.zeros(len(b.u), bool)
        on[:-1] |= b.connector
        on[1:] |= b.connector
        for p_ in np.unique(b.piece):
            steps = np.nonzero(b.piece == p_)[0]
            idx = np.unique(np.concatenate([steps, steps + 1]))
            idx = idx[~on[idx]]
            if len(idx):
                assert np.max(np.abs(mesh.cell(None, int(p_)).f(b.u[idx], b.x[idx]))) < 1e-9
        if b.connector.any():
            j = np.nonzero(on)[0]
            fl, fr = (mesh.cell(None, k).f(b.u[j], b.x[j]) for k in (0, 1))
            assert np.all(fl * fr <= 1e-12)


def _scaled(case, s):
    from test_conjugate_zones import _scaled as scaled

    return scaled(case, s)


@pytest.mark.parametrize("shape,scales", [("cosine", (0.25, 0.125, 0.0625)), ("four_arc", (0.25, 0.125, 0.0625)),
                                          ("fourier", (0.0625, 0.03125, 0.015625))])
def test_approximate_converges_to_precise_as_w0_vanishes(shape, scales):
    """As for the ellipse (test_conjugate_zones): approximate − precise shrinks at the first-order
    rates as w0/r_m → 0 (zone bounds rate 1, CS points rate 2), with the same zone structure.

    The asymptotic range starts later than the ellipse's (0.5, 0.25, 0.125): the cosine's first
    halving from 0.5 has rate 1.41 (the ellipse's 1.13); the study's Fourier cam has one merged zone
    at full size and the two zones of the w0·cos 2φ limit only below s ≈ 1/8, its zone-II start
    (a crossing) converging slowly (rates 1.17, 1.07 at the scales used; measured 2.0 for the points).
    """
    cam = {"cosine": {"shape": "cosine"}, "four_arc": {"shape": "four_arc", "join_deg": 65.0},
           "fourier": {"shape": "fourier", "fourier": FOURIER}}[shape]
    base = case_with(cam)
    errs_b, errs_q = [], []
    for s in scales:
        c = _scaled(base, s)
        pre, app = solve(c, "precise"), solve(c, "approximate")
        zp = [z for z in pre.zones if z.flank == "right"]
        za = [z for z in app.zones if z.flank == "right"]
        assert [z.ends for z in zp] == [z.ends for z in za]
        errs_b.append(max(abs(a - b) for zp_, za_ in zip(zp, za) for a, b in zip(zp_.phi_deg, za_.phi_deg)))
        pp, pa = pre.points(), app.points()
        line = shapely.LineString(np.column_stack([pp["x2"], pp["y2"]]))
        sel = (pa["y2"] < pp["y2"].max()) & (pa["y2"] > pp["y2"].min())
        errs_q.append(np.max(shapely.distance(shapely.points(pa["x2"][sel], pa["y2"][sel]), line)))
    rb = [math.log2(errs_b[i] / errs_b[i + 1]) for i in range(len(scales) - 1)]
    rq = [math.log2(errs_q[i] / errs_q[i + 1]) for i in range(len(scales) - 1)]
    print(f"\n{shape}: zone-bound errors (deg)", errs_b, "rates", rb, "\nCS point errors (mm)", errs_q, "rates", rq)
    assert all(0.8 < r < 1.3 for r in rb), rb
    assert all(1.6 < r < 2.4 for r in rq), rq


@pytest.mark.parametrize("join_deg", [65.0, 40.0])
@pytest.mark.parametrize("method", ["precise", "approximate"])
def test_four_arc_zone_bounds_stable_under_doubled_seeding(method, join_deg):
    """Zone bounds and what ends them are unchanged (to 1e-3°) by doubling both seed grids, also when
    the joins lie inside the zones (40°: zone II ends on the connector at the join)."""
    c = case_with({"shape": "four_arc", "join_deg": join_deg})
    cj = c.conjugate
    import dataclasses

    fine = dataclasses.replace(c, conjugate=dataclasses.replace(cj, n_flank=2 * cj.n_flank - 1, n_wg=2 * cj.n_wg - 1))
    a, b = solve(c, method), solve(fine, method)
    assert [z.ends for z in a.zones] == [z.ends for z in b.zones]
    for za, zb in zip(a.zones, b.zones):
        assert max(abs(za.x_deg[0] - zb.x_deg[0]), abs(za.x_deg[1] - zb.x_deg[1])) < 1e-3
    if join_deg == 40.0:   # the zone that reaches the join ends there
        pj = math.degrees(c.neutral.joins[0])
        assert any(abs(z.x_deg[1] - pj) < 1e-9 for z in a.zones if z.flank == "right")
    assert a.trace.unclaimed_seeds == 0 and not [e for e in a.trace.events if e[0] == "stall"]


def test_left_flank_mirrors_right_on_a_four_arc_cam():
    """Independent left-flank computation (side −1) gives the mirrored zones on a cam with joins."""
    from conjugate.envelope.solver import solve_flank

    c = load_case(ROOT / "cases" / "dca160_fourarc.toml")
    right = [z for z in solve(c, "precise").zones if z.flank == "right"]
    _, left = solve_flank(c, "precise", -1)
    assert len(left) == len(right)
    for zl, zr in zip(sorted(left, key=lambda z: -z.x[1]), right):
        assert math.degrees(zl.x[0]) == pytest.approx(-zr.x_deg[1], abs=1e-6)
        assert math.degrees(zl.x[1]) == pytest.approx(-zr.x_deg[0], abs=1e-6)


# ---------------------------------------------------------------------------- rigid cam and drawing
@pytest.mark.parametrize("shape", ["cosine", "fourier", "four_arc_40"])
def test_rigid_cam_gap_against_dense_contour(curves, shape):
    """CamContour.from_curve: |gap| equals the distance to a 2·10⁶-segment polyline of the contour
    (chord sagitta ~1e-11 mm) to 1e-9 mm, its sign says inside/outside, the foot point has zero gap,
    and the curvature coefficient matches the second difference of g along the tangent (0.1 %)."""
    from scipy.spatial import cKDTree

    from fem.rigid import CamContour

    cv, T = curves[shape], 0.55
    cam = CamContour.from_curve(cv, T / 2, 1.0)
    phi = np.linspace(-np.pi, np.pi, 2_000_001)
    C = cv.contour(phi, offset=T / 2)
    rng = np.random.default_rng(0)
    ang = rng.uniform(-np.pi, np.pi, 300)
    if cv.joins:   # points whose foot lies right at a join
        ang[:8] = np.array([1, -1, 1, -1] * 2) * cv.joins[0] + np.repeat([0.0, np.pi], 4)
    rad = cv.radius(ang)[0] - T / 2 + rng.uniform(-0.05, 0.05, 300)
    x = np.stack([rad * np.sin(ang), rad * np.cos(ang)])
    g, n, c = cam.gap(x)
    _, i = cKDTree(C).query(x.T)

    def seg(P0, P1, q):
        v = P1 - P0
        s = np.clip(np.sum((q - P0) * v, 1) / np.sum(v * v, 1), 0, 1)
        return np.linalg.norm(q - P0 - s[:, None] * v, axis=1)

    d = np.minimum(seg(C[i - 1], C[i], x.T), seg(C[i], C[i + 1], x.T))
    assert np.abs(np.abs(g) - d).max() < 1e-9
    assert np.all((g < 0) == (np.hypot(*x) < np.hypot(*C[i].T)))
    assert np.abs(cam.gap(x - g * n)[0]).max() < 1e-12
    t = np.stack([-n[1], n[0]])
    h = 1e-4
    smooth = np.ones(len(g), bool)
    if cv.joins:   # the second difference straddles the curvature jump there
        smooth[:8] = False
    g2 = (cam.gap(x + h * t)[0] - 2 * g + cam.gap(x - h * t)[0]) / h**2
    assert np.allclose(g2[smooth], c[smooth], rtol=1e-3)
    assert abs(cam.area / shapely.Polygon(C[:-1]).area - 1) < 1e-10


def test_rigid_cam_growth_and_ellipse_path(c160, curves):
    """from_curve(λ = 0) is the bore circle for every shape; an ellipse gives exactly CamContour.grown."""
    from fem.rigid import CamContour

    T = c160.gear.t
    x = np.array([[0.0, 3.0], [c160.r_m - T / 2, 0.0]])
    for cv in curves.values():
        assert np.allclose(CamContour.from_curve(cv, T / 2, 0.0).gap(x)[0], [0.0, 3.0 - (c160.r_m - T / 2)],
                           atol=1e-12)
    for lam in (0.0, 0.4, 1.0):
        assert CamContour.from_curve(curves["ellipse"], T / 2, lam) == CamContour.grown(c160.r_m, c160.a, T / 2, lam)


def test_mesh_stage_cam_drawing(c160):
    """meshing.build's cam polygon for a four-arc case: vertices on the exact contour, sagitta within
    the asked bound, area → the exact Steiner area, smallest radius R1 − t/2."""
    from fem.rigid import CamContour
    from meshing.build import cam_area, cam_min_radius, cam_points

    c = load_case(ROOT / "cases" / "dca160_fourarc.toml")
    sag = 1e-4
    P = cam_points(c, sag)
    cam = CamContour.from_curve(c.neutral, c.gear.t / 2)
    assert np.abs(cam.gap(P.T)[0]).max() < 1e-12
    mid = 0.5 * (P + np.roll(P, -1, axis=0))
    assert -cam.gap(mid.T)[0].min() <= sag * 1.001
    assert abs(shapely.Polygon(P).area - cam_area(c)) < 2 * sag * c.neutral.perimeter()
    assert abs(cam_area(c) - cam.area) < 1e-9
    assert cam_min_radius(c) == pytest.approx(c.neutral.R1 - c.gear.t / 2, abs=1e-12)


def test_backlash_at_the_cam_joins_against_the_single_tooth_pose():
    """backlash_stage.join_events places tooth 0 by inverting the arc length; the gap there equals the
    shapely distance between the CS tooth space and the tooth posed by the precise kinematics at
    φ1 = φj directly (dense polylines, chord error < 2e-7 mm)."""
    from shapely.geometry import LineString

    from conjugate.backlash.cycle import fs_tooth_pieces
    from conjugate.stages.backlash import join_events
    from conjugate.profile.build import build_profile
    from conjugate.geometry.curves import sample_chain
    from conjugate.geometry.dca import DCAFlank
    from conjugate.motion.kinematics import Kinematics, rotate

    c = case_with({"shape": "four_arc", "join_deg": 65.0})
    res = solve(c, "precise")
    p = res.points()
    _, ts = build_profile(c, "precise", np.column_stack([p["x2"], p["y2"]]))
    ev = join_events(c, ts, [z.phi1_deg for z in res.zones if z.flank == "right"])
    assert len(ev) == 2 and not any(e["in_zone"] for e in ev)
    kin = Kinematics.from_case(c, "precise")
    fsp = sample_chain(fs_tooth_pieces(DCAFlank.from_case(c)), 2e-4)
    csl = LineString(sample_chain(ts.pieces, 2e-4))
    for e in ev:
        mo = kin(np.radians(np.array([e["phi1_deg"]])))
        assert abs(math.degrees(float(mo.phi2[0])) - e["phi2_deg"]) < 1e-9
        fs2 = LineString(rotate(mo.beta[0], fsp) + mo.p[0])
        assert abs(fs2.distance(csl) * 1e3 - e["backlash_um"]) < 2e-4


def test_cam_study_variants_validate():
    """cases/studies/cam_shapes.toml: one variant per shape, every variant a valid case."""
    from pipeline.studies.study import load_study

    st = load_study(ROOT / "cases" / "studies" / "cam_shapes.toml")
    assert sorted(v.overrides["cam.shape"] for v in st.variants) == ["cosine", "ellipse", "four_arc", "fourier"]
    assert "fea" in st.stages
