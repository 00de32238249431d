"""The FS tooth with its tip round and root fillet in the conjugate stage (issue 17, item 1).

Every check is against something computed independently of the code under test: the mesher's
outline (meshing.fs_geometry builds the same arcs in the global frame), finite differences of the
flank's own points, a shapely polygon of the tooth, the swept region of the rounded tooth built
from thousands of placed polygons, and the exact envelope densified between the fit's samples.
"""
import dataclasses
import math

import numpy as np
import pytest
import shapely

from conjugate.geometry.curves import Arc, sample_chain
from conjugate.geometry.dca import DCAFlank, RoundedDCAFlank
from conjugate.envelope.meshing import Meshing, to_s2


@pytest.fixture(scope="module")
def rounded_case(case160):
    assert case160.dca.tip_round > 0 and case160.dca.root_fillet > 0
    return case160


@pytest.fixture(scope="module")
def sharp_case(case160):
    return dataclasses.replace(case160, dca=dataclasses.replace(case160.dca, tip_round=0.0))


@pytest.fixture(scope="module")
def rounded(rounded_case):
    from conjugate.envelope.solver import solve

    return {m: solve(rounded_case, m) for m in ("precise", "approximate")}


def _outline(fl, ds=0.001):
    """Closed S1 outline: right flank tip → root, mirrored back; the tip circle arc in between.
    The round and the fillet (radii 0.03, 0.02 mm) are sampled 4× finer than ``ds``."""
    pcs = fl.pieces()
    parts = [sample_chain((pc,), ds / 4 if name in ("tip_round", "root_fillet") else ds)
             for pc, name in zip(pcs, fl.segment_names)]
    right = np.concatenate([parts[0]] + [p[1:] for p in parts[1:]])
    tip = sample_chain((fl.tip_piece(),), ds)
    return np.concatenate([tip[:-1], right, right[::-1][:-1] * [-1, 1]])


def test_tip_round_zero_is_the_sharp_tooth(sharp_case):
    """tip_round = 0: the flank the stages use is the spec's sharp DCA flank — convex arc from the tip
    corner, line, concave arc, no round and no fillet — whose arcs and line are those the mesher
    constructs on its own (meshing.fs_geometry: same centres and radii, the same line), the mesher
    cutting the convex arc at its tip circle instead of the tip line and adding its root fillet."""
    from meshing.fs_geometry import fs_tooth

    fl = DCAFlank.from_case(sharp_case)
    assert type(fl) is DCAFlank and fl.segment_names == ("convex", "line", "concave")
    sh = np.array([0.0, sharp_case.r_m])
    convex, line, concave = fl.pieces()
    m_convex, m_line, m_concave = fs_tooth(sharp_case).right()[:3]
    for a, b in ((convex, m_convex), (concave, m_concave)):
        assert np.allclose(np.array(a.center) + sh, b.center, atol=1e-10, rtol=0) and a.radius == pytest.approx(b.radius, abs=1e-12)
    for end in ("p0", "p1"):
        assert np.allclose(np.array(getattr(line, end)) + sh, getattr(m_line, end), atol=1e-10, rtol=0)
    assert fl.point(np.array([0.0]))[0, 1] == pytest.approx(fl.y_tip, abs=1e-13)   # a corner on the tip line


def test_conjugate_flank_is_the_meshed_outline(rounded_case):
    """Round, convex, line, concave and fillet coincide with the mesher's pieces (global frame)."""
    from meshing.fs_geometry import fs_tooth

    fl = DCAFlank.from_case(rounded_case)
    assert isinstance(fl, RoundedDCAFlank)
    assert fl.violation() is None
    t = fs_tooth(rounded_case)
    sh = np.array([0.0, rounded_case.r_m])
    mine = fl.pieces()
    theirs = t.right()
    assert fl.segment_names == ("tip_round", "convex", "line", "concave", "root_fillet")
    assert len(mine) == len(theirs)
    for a, b in zip(mine, theirs):
        for end in ("p0", "p1"):
            # the mesher intersects circles in the global frame (coordinates ~25 mm): 1e-12 relative
            assert np.allclose(np.array(getattr(a, end)) + sh, getattr(b, end), atol=1e-10, rtol=0)
        if isinstance(a, Arc):
            assert a.radius == pytest.approx(b.radius, abs=1e-12)
    # the flank's u-parametrisation reproduces the pieces' lengths
    assert np.allclose(np.diff(fl.breaks), [p.length for p in theirs], atol=1e-10)


def test_frame_is_consistent_with_finite_differences(rounded_case):
    """t1 = dr1/du, dn1/du = k·t1 inside every segment, G1 at the junctions."""
    fl = DCAFlank.from_case(rounded_case)
    h = 1e-6
    for s in range(len(fl.breaks) - 1):
        a, b = fl.breaks[s], fl.breaks[s + 1]
        u = np.linspace(a + 2 * h, b - 2 * h, 9)
        r, n, t, k = fl.frame(u, s)
        drdu = (fl.point(u + h, s) - fl.point(u - h, s)) / (2 * h)
        dndu = (fl.normal(u + h, s) - fl.normal(u - h, s)) / (2 * h)
        assert np.abs(drdu - t).max() < 1e-8
        assert np.abs(dndu - k[:, None] * t).max() < 1e-6 * max(1.0, np.abs(k).max())
        assert np.allclose(np.hypot(*n.T), 1.0) and np.allclose(np.sum(n * t, axis=1), 0.0, atol=1e-15)
    for s in range(1, len(fl.breaks) - 1):
        ub = fl.breaks[s]
        r0, n0, _, _ = fl.frame(np.array([ub]), s - 1)
        r1, n1, _, _ = fl.frame(np.array([ub]), s)
        assert np.abs(r0 - r1).max() < 1e-12 and np.abs(n0 - n1).max() < 1e-12
    # the round meets the tip circle tangentially: its start normal is radial from O
    r, n, _, _ = fl.frame(np.array([0.0]))
    radial = (r[0] - fl.O) / np.linalg.norm(r[0] - fl.O)
    assert np.linalg.norm(r[0] - fl.O) == pytest.approx(fl.R_tip, abs=1e-12)
    assert np.abs(n[0] - radial).max() < 1e-12


def test_inside_depth_against_polygon(rounded_case):
    """Sign of the inside depth agrees with a shapely polygon of the outline; zero on the boundary;
    the normal distance to first order next to the flank."""
    fl = DCAFlank.from_case(rounded_case)
    poly = shapely.Polygon(_outline(fl, 0.0005))
    rng = np.random.default_rng(1)
    # above the root circle (below it the polygon closes with a chord; the rim is no cover concern)
    lo, hi = np.array([-0.6, fl.y_root + 1e-3]), np.array([0.6, fl.y_tip + 0.05])
    p = lo + (hi - lo) * rng.random((20000, 2))
    d = fl.inside_depth(p)
    dist = shapely.distance(shapely.points(p), poly.boundary)
    clear = dist > 2e-6            # polygon chords of 0.5 µm on radii ≥ 0.02 mm: sag < 2 nm
    inside = shapely.contains_xy(poly, p[:, 0], p[:, 1])
    assert np.all((d > 0)[clear] == inside[clear])
    u = np.linspace(0.0, fl.length, 3001)
    assert np.abs(fl.inside_depth(fl.point(u))).max() < 1e-13
    # on the flank and most of the round the depth is the normal distance to first order: points
    # moved by 10 nm (the scale of the cover tolerance) along the outward normal have depth
    # −10 nm ± 1 % (the second-order term is offset/radius × slope). Left out, where only the sign
    # matters (checked above): the round's first 0.01 mm, nearly horizontal, whose offset points
    # leave the flank's height range, and the fillet, tangent to the root circle.
    r, n, _, _ = fl.frame(u[(u > 0.01) & (u < fl.breaks[4] - 1e-3)])
    assert np.allclose(fl.inside_depth(r + 1e-5 * n), -1e-5, rtol=0.01, atol=0)
    assert np.allclose(fl.inside_depth(r - 1e-5 * n), 1e-5, rtol=0.01, atol=0)


def _swept_region(res, step_deg=0.01, ds=0.002):
    """Union of rounded-tooth polygons over x ∈ [−90°, 90°], clipped to the tooth-space window."""
    outline = _outline(res.flank, ds)
    xs = np.radians(np.arange(-90, 90 + 1e-9, step_deg))
    pts = to_s2(res.kinematics(xs), outline[:, None, :]).transpose(1, 0, 2)
    p = res.points()
    xm = np.abs(p["x2"]).max() + 0.3
    box = shapely.box(-xm, p["y2"].min() - 0.3, xm, p["y2"].max() + 0.05)
    polys = shapely.polygons(pts)
    polys = polys[shapely.intersects(polys, box)]
    return shapely.intersection(shapely.union_all(polys), box)


@pytest.mark.parametrize("method", ["precise", "approximate"])
def test_round_points_on_swept_boundary(rounded, method):
    """The round's conjugate points (its own envelope branch), like the flank's, lie on the boundary
    of the region swept by the rounded tooth; covered points lie inside it."""
    res = rounded[method]
    reg = _swept_region(res)
    p = res.points()
    names = np.array(res.flank.segment_names)[p["segment"].astype(int)]
    on_round = names == "tip_round"
    assert on_round.sum() > 50                      # the round has its own envelope points
    d = shapely.distance(shapely.points(p["x2"], p["y2"]), reg.boundary)
    # chords of 0.5 µm on the 0.03 mm round: sag 1 nm; the 0.01° step moves the tip ≤ 0.02 µm
    assert d[on_round].max() <= 0.05e-3, d[on_round].max()
    # the flank's points too; the root fillet's few valid points (its end on the root circle near the
    # minor axis) are left out: there the polygon closes with a chord, not the root circle
    assert d[names != "root_fillet"].max() <= 0.05e-3, d[names != "root_fillet"].max()
    mesh = Meshing(res.flank, res.kinematics, 1)
    assert np.abs(mesh.f(p["u"], p["x"])).max() < 1e-9
    for b in res.branches:
        deep = (~b.valid) & (b.depth > 1e-4)
        inside = shapely.contains_xy(reg, b.q[deep, 0], b.q[deep, 1])
        inbox = shapely.contains_xy(shapely.envelope(reg), b.q[deep, 0], b.q[deep, 1])
        assert np.all(inside[inbox])


@pytest.mark.parametrize("method", ["precise", "approximate"])
def test_zones_name_the_round(rounded, method):
    """The flank zones end where contact passes onto the round; the round's envelope is its own zone."""
    res = rounded[method]
    zr = [z for z in res.zones if z.flank == "right"]
    assert len(zr) == 2
    assert zr[0].ends[0] == "tip_round" and zr[1].ends[1] == "tip_round"
    assert all("tip_round" not in z.segments for z in zr)
    ez = [z for z in res.edge_zones if z.flank == "right"]
    assert ez and all("tip_round" in z.segments for z in ez)
    # a flank zone and the edge zone next to it meet at the same WG angle (the hand-over)
    ends = {round(e, 9) for z in ez for e in z.x_deg}
    assert round(zr[0].x_deg[0], 9) in ends and round(zr[1].x_deg[1], 9) in ends


def _dense_valid(res, per_step=8):
    """Exact conjugate points between every pair of consecutive valid samples of every branch
    (Newton on the exact meshing function at intermediate u), with the samples' segment names."""
    from conjugate.envelope.branches import solve_x

    mesh = Meshing(res.flank, res.kinematics, 1)
    out, seg = [], []
    for b in res.branches:
        v = b.valid
        pair = v[:-1] & v[1:] & (b.segment[:-1] == b.segment[1:]) & ~b.connector
        i = np.nonzero(pair)[0]
        lam = np.arange(1, per_step) / per_step
        u = b.u[i, None] + lam * (b.u[i + 1] - b.u[i])[:, None]
        x0 = b.x[i, None] + lam * (b.x[i + 1] - b.x[i])[:, None]
        x = solve_x(mesh, u.ravel(), x0.ravel())
        ok = np.abs(x - x0.ravel()) <= np.abs(np.repeat(b.x[i + 1] - b.x[i], len(lam))) + 1e-9
        q = to_s2(res.kinematics(x[ok]), res.flank.point(u.ravel()[ok]))
        out.append(q)
        seg.append(np.repeat(b.segment[i], len(lam))[ok])
    return np.concatenate(out), np.concatenate(seg)


@pytest.fixture(scope="module")
def rounded_profile(rounded_case, rounded):
    from conjugate.profile.build import build_profile, fit_input

    qf, edge = fit_input(rounded["precise"])
    fr, ts = build_profile(rounded_case, "precise", qf, edge)
    return qf, edge, fr, ts


def test_fit_input_is_what_the_profile_stage_reads(tmp_path, rounded, rounded_profile):
    """The in-memory fit input (benchmarks, the Python API) equals the stage's: the conjugate stage's
    cs_conjugate.csv read back and split (written with 15 significant digits, hence 1e-12 mm)."""
    from conjugate.profile.build import split_edge_points
    from conjugate.stages.profile import load_conjugate_points
    from conjugate.stages.conjugate_output import write_conjugate

    write_conjugate(rounded["precise"], tmp_path, seconds=0.0)
    q, edge = split_edge_points(*load_conjugate_points(tmp_path / "cs_conjugate.csv", with_segments=True))
    qf, ef, _, _ = rounded_profile
    assert q.shape == qf.shape and np.abs(q - qf).max() < 1e-12
    assert len(edge) == len(ef) >= 1 and all(np.abs(a - b).max() < 1e-12 for a, b in zip(edge, ef))


@pytest.mark.filterwarnings("ignore:clearance arc fit. SLSQP stalled")
def test_clearance_fit_holds_between_samples(rounded, rounded_profile):
    """The fitted CS clears the exact envelope everywhere near the fitted range, not only at the
    fit's samples: flank and round points densified 8× by Newton on the meshing function."""
    qf, _, fr, _ = rounded_profile
    opt = fr.optimizer
    assert opt["continuous"]
    # converged, or a stall that is recorded as accepted (after restarts), never a silent one
    assert opt["status"] == 0 or (opt["status"] == 8 and opt["accepted_stalled"] and opt["restarts"] >= 1)
    assert opt["constraint_min_um"] >= -1e-6
    assert fr.deviation_um.min() >= 0
    q, _ = _dense_valid(rounded["precise"])
    near = (q[:, 1] >= qf[:, 1].min() - 0.1) & (q[:, 1] <= qf[:, 1].max())
    xi = np.interp(q[near, 1], qf[::-1, 1], qf[::-1, 0])
    qn = q[near][np.abs(q[near, 0] - xi) < 0.02]
    assert len(qn) > 1000
    assert fr.fit.deviation(qn).min() >= 0.0, fr.fit.deviation(qn).min() * 1e3


def test_backlash_of_rounded_design_nonnegative_continuously(rounded_case, rounded_profile):
    """Gap ≥ 0 over the whole quarter cycle: sampled every 0.05° and every local minimum refined to
    1e-9 rad (``continuous_min``), near the major axis against one CS space, beyond 60° against two."""
    from conjugate.backlash.cycle import fs_tooth_pieces
    from conjugate.backlash.sector import SectorGap, continuous_min, two_space_pieces
    from conjugate.geometry.distance import Chain
    from conjugate.motion.kinematics import Kinematics

    _, _, _, ts = rounded_profile
    kin = Kinematics.from_case(rounded_case, "precise")
    fs = Chain.from_pieces(fs_tooth_pieces(DCAFlank.from_case(rounded_case)), "left")
    near = SectorGap(fs, Chain.from_pieces(ts.pieces, "right"), kin)
    far = SectorGap(fs, Chain.from_pieces(two_space_pieces(ts.pieces, rounded_case.gear.zc), "right"), kin)
    m1 = continuous_min(near, 0.0, 60.0, 0.05, max_lanes=40)
    m2 = continuous_min(far, 60.0, 90.0, 0.05, max_lanes=40)
    assert min(m1.min_um, m2.min_um) >= 0.0, (m1, m2)
    # the minimum is a contact, not a gap everywhere: the fit is tight
    assert m1.min_um < 0.01
