"""Conjugate points and zones against independent computations.

The swept region is built independently of the solver: the union (shapely) of
thousands of tooth polygons placed along the motion. Valid conjugate points
must lie on its boundary, rejected ones inside it.
"""
import math

import numpy as np
import pytest
import shapely

from conjugate.geometry.dca import DCAFlank
from conjugate.envelope.meshing import Meshing, to_s2
from conjugate.envelope.solver import solve, solve_flank

@pytest.fixture(scope="module")
def case160(case160_sharp):
    """The spec's sharp tooth: these tests pair the case with ``solutions`` (conftest)."""
    return case160_sharp



def swept_region(res, step_deg=0.01, ds=0.002):
    """Union of tooth polygons over x ∈ [−90°, 90°] (in S2, clipped to the tooth-space window)."""
    fl = res.flank
    right = fl.point(np.linspace(0, fl.length, int(fl.length / ds) + 1))
    outline = np.concatenate([right, right[::-1] * [-1, 1]])
    xs = np.radians(np.arange(-90, 90 + 1e-9, step_deg))
    mo = res.kinematics(xs)
    pts = to_s2(mo, outline[:, None, :]).transpose(1, 0, 2)   # (positions, vertices, 2)
    p = res.points()
    xm = np.abs(p["x2"]).max() + 0.3
    box = shapely.box(-xm, p["y2"].min() - 0.3, xm, p["y2"].max() + 0.05)
    polys = shapely.polygons(pts)
    polys = polys[shapely.intersects(polys, box)]
    return shapely.intersection(shapely.union_all(polys), box)


@pytest.fixture(scope="module")
def regions(solutions):
    return {m: swept_region(r) for m, r in solutions.items()}


@pytest.mark.parametrize("method", ["precise", "approximate"])
def test_points_satisfy_meshing_equation(solutions, method):
    res = solutions[method]
    mesh = Meshing(res.flank, res.kinematics, 1)
    for b in res.branches:
        assert np.max(np.abs(mesh.f(b.u, b.x))) < 1e-9        # normalised residual (spec: 1e-9)
    p = res.points()
    assert np.max(np.abs(mesh.f(p["u"], p["x"]))) < 1e-9
    # and the S2 points are r2 = R(β) r1 + p of those roots
    q = to_s2(res.kinematics(p["x"]), res.flank.point(p["u"]))
    assert np.max(np.abs(q - np.column_stack([p["x2"], p["y2"]]))) < 1e-12


@pytest.mark.parametrize("method", ["precise", "approximate"])
def test_valid_points_on_swept_boundary_rejected_inside(solutions, regions, method):
    res, reg = solutions[method], regions[method]
    bnd = reg.boundary
    p = res.points()
    d = shapely.distance(shapely.points(p["x2"], p["y2"]), bnd)
    # polygon chord error (0.002 mm chords on ρ ≥ 0.63 mm: 0.8 nm) and position step (0.01°) are far
    # below the 0.05 µm the issue asks for
    assert np.max(d) <= 0.05e-3, np.max(d)
    for b in res.branches:
        deep = (~b.valid) & (b.depth > 1e-4)   # clearly covered (0.1 µm inside)
        pts = b.q[deep]
        inside = shapely.contains_xy(reg, pts[:, 0], pts[:, 1])
        inbox = shapely.contains_xy(shapely.envelope(reg), pts[:, 0], pts[:, 1])
        assert np.all(inside[inbox])
        assert inbox.sum() > 0 or deep.sum() == 0


@pytest.mark.parametrize("method", ["precise", "approximate"])
def test_zone_bounds_converged(case160, solutions, method):
    import dataclasses

    cj = dataclasses.replace(case160.conjugate, n_flank=2 * case160.conjugate.n_flank - 1,
                             n_wg=2 * case160.conjugate.n_wg - 1)
    fine = solve(dataclasses.replace(case160, conjugate=cj), method)
    a, b = solutions[method].zones, fine.zones
    assert len(a) == len(b)
    for za, zb in zip(a, b):
        assert za.ends == zb.ends
        assert max(abs(za.x_deg[0] - zb.x_deg[0]), abs(za.x_deg[1] - zb.x_deg[1])) < 1e-3  # issue: 0.001°


@pytest.mark.parametrize("method", ["precise", "approximate"])
def test_left_flank_mirrors_right(case160, solutions, method):
    """Independent left-flank computation (side −1) gives the mirrored zones (φ1 → −φ1)."""
    _, left = solve_flank(case160, method, -1)
    right = [z for z in solutions[method].zones if z.flank == "right"]
    assert len(left) == len(right)
    for zl, zr in zip(sorted(left, key=lambda z: -z.x[1]), right):
        assert math.degrees(zl.x[0]) == pytest.approx(-zr.x_deg[1], abs=1e-6)
        assert math.degrees(zl.x[1]) == pytest.approx(-zr.x_deg[0], abs=1e-6)
        assert zl.ends == (zr.ends[1], zr.ends[0])


def test_dca160_zones_close_to_paper(solutions):
    """Zone I matches the paper's table within 0.1° for both methods; zone II ends within 0.3°.

    Zone II starts later than in the paper because the validity test removes the part of the
    branch between its fold and its crossing with zone I's envelope (README: "Conjugate zones").
    """
    paper = {"precise": ([2.91, 10.88], [12.49, 46.97]), "approximate": ([2.55, 7.79], [13.65, 46.02])}
    for m, (z1, z2) in paper.items():
        zr = [z for z in solutions[m].zones if z.flank == "right"]
        assert len(zr) == 2
        assert abs(zr[0].x_deg[0] - z1[0]) < 0.1 and abs(zr[0].x_deg[1] - z1[1]) < 0.1
        assert abs(zr[1].x_deg[1] - z2[1]) < 0.3
        assert zr[0].ends == ("tip", "junction") and zr[1].ends == ("crossing", "tip")
        # the fold the paper most likely reported as zone II's start exists on the rejected branch
        folds = [math.degrees(e.x) for b in solutions[m].branches for e in b.events if e.kind == "junction"]
        assert min(abs(f - z2[0]) for f in folds) < 0.5


def _scaled(case, s):
    """The gear scaled by s at the same pitch radius: m·s, zf/s teeth, tooth and rim ·s, w0* = 1.

    w0 = w0*·m → 0 with s while the tooth geometry stays similar, so the zone structure is
    preserved and only the small parameter w0/r_m of the first-order theory changes.
    """
    import dataclasses

    g, d = case.gear, case.dca
    zf = int(round(g.zf / s))
    gear = dataclasses.replace(g, m=g.m * s, zf=zf, zc=zf + (g.zc - g.zf), t=g.t * s)
    dca = dataclasses.replace(d, **{k: getattr(d, k) * s for k in
                                    ("ha", "hf", "sp", "hla", "hlf", "rho_a", "rho_f", "root_fillet")})
    return dataclasses.replace(case, gear=gear, dca=dca)


def test_approximate_converges_to_precise_as_w0_vanishes(case160):
    """Approximate − precise shrinks at the rate of a first-order theory as w0/r_m → 0.

    Neglected terms are O((w0/r_m)²) against O(w0/r_m) kept: zone bounds (angles, relative
    quantity) converge like w0 (rate 1), CS points (lengths ∝ w0) like w0² (rate 2).
    """
    errs_b, errs_q = [], []
    scales = (0.5, 0.25, 0.125)   # at s = 1 the zone-II crossing is still far from the asymptote
    for s in scales:
        c = _scaled(case160, s)
        pre, app = solve(c, "precise"), solve(c, "approximate")
        zp = [z for z in pre.zones if z.flank == "right"]
        za = [z for z in app.zones if z.flank == "right"]
        assert [z.ends for z in zp] == [z.ends for z in za]
        # zone bounds in the common physical time, the undeformed angle φ of the tooth
        errs_b.append(max(abs(a - b) for zp_, za_ in zip(zp, za) for a, b in zip(zp_.phi_deg, za_.phi_deg)))
        pp, pa = pre.points(), app.points()
        line = shapely.LineString(np.column_stack([pp["x2"], pp["y2"]]))
        sel = (pa["y2"] < pp["y2"].max()) & (pa["y2"] > pp["y2"].min())
        errs_q.append(np.max(shapely.distance(shapely.points(pa["x2"][sel], pa["y2"][sel]), line)))
    rb = [math.log2(errs_b[i] / errs_b[i + 1]) for i in range(len(scales) - 1)]
    rq = [math.log2(errs_q[i] / errs_q[i + 1]) for i in range(len(scales) - 1)]
    print("\nzone-bound errors (deg)", errs_b, "rates", rb, "\nCS point errors (mm)", errs_q, "rates", rq)
    assert all(0.8 < r < 1.3 for r in rb), rb
    assert all(1.6 < r < 2.4 for r in rq), rq


@pytest.mark.parametrize("method", ["precise", "approximate"])
def test_no_root_missed_by_the_tracer(solutions, method):
    """Brute force: every sign change of f(u, ·) on a dense x grid, at many u, lies on a traced branch."""
    res = solutions[method]
    mesh = Meshing(res.flank, res.kinematics, 1)
    from conjugate.envelope.branches import solve_x

    u = np.linspace(0, res.flank.length, 97)
    x = np.linspace(-np.pi / 2, np.pi / 2, 20001)
    F = mesh.f(u[:, None], x[None, :])
    iu, ix = np.nonzero(np.sign(F[:, :-1]) != np.sign(F[:, 1:]))
    roots = solve_x(mesh, u[iu], 0.5 * (x[ix] + x[ix + 1]))
    traced = np.concatenate([np.column_stack([b.u / res.flank.length, b.x]) for b in res.branches])
    # distance in (u/L, x) from each brute-force root to the traced polyline vertices
    d = np.min(np.hypot(traced[None, :, 0] - (u[iu] / res.flank.length)[:, None],
                        traced[None, :, 1] - roots[:, None]), axis=1)
    assert len(roots) > 100
    assert np.max(d) < 0.02   # vertex spacing of the traced branches is ~0.005 in these units
