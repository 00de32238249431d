"""Exact FS/CS ring geometry, the checks run before gmsh, sizes and the [mesh] case keys.

No gmsh here: everything is analytic geometry, each checked against an independent
construction (circle equations, shapely polygons of dense exact samples, the kinematics).
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import shapely

from casefile import CaseError, load_case, load_case_dict
from conjugate.geometry.curves import Arc, Line, sample_chain
from conjugate.motion.kinematics import Kinematics, rotate
from meshing.build import cam_area, cam_points, prepare
from meshing.chain import check_closed, distance_to_piece, signed_area
from meshing.cs_geometry import CSRing
from conjugate.geometry.manufacture import ToothBlank
from meshing.fs_geometry import fs_tooth
from meshing.interference import InterferenceError, assembly_poses, overlap
from meshing.sizes import sizes_for

from cs_fixture import fixture_tooth_space

CASE = Path(__file__).resolve().parent.parent / "cases" / "dca160.toml"


@pytest.fixture(scope="module")
def case():
    return load_case(CASE)


def _raw():
    return tomllib.loads(CASE.read_text())


def _with(section, **kw):
    raw = _raw()
    raw.setdefault(section, {}).update(kw)
    return load_case_dict(raw)


def _tangent(pc, at_end):
    if isinstance(pc, Line):
        d = np.subtract(pc.p1, pc.p0)
        return d / np.linalg.norm(d)
    th = pc.theta1 if at_end else pc.theta0
    return math.copysign(1, pc.theta1 - pc.theta0) * np.array([-math.sin(th), math.cos(th)])


def _richardson(pieces) -> float:
    a1 = shapely.Polygon(sample_chain(tuple(pieces), 0.001)).area
    a2 = shapely.Polygon(sample_chain(tuple(pieces), 0.0005)).area
    return a2 + (a2 - a1) / 3.0


# ---------------------------------------------------------------- FS tooth
def test_fillet_is_tangent_to_concave_arc_and_root_circle(case):
    """Centre distances |c| = R_r + r_f, |c − Cf| = ρf − r_f, tangent points on both circles (1e-12 mm)."""
    t = fs_tooth(case)
    c, rf = np.array(t.root_fillet.center), t.fillet
    cf, rho = np.array(t.concave.center), t.concave.radius
    assert abs(np.linalg.norm(c) - (t.r_root + rf)) < 1e-12
    assert abs(np.linalg.norm(c - cf) - (rho - rf)) < 1e-12
    assert abs(np.linalg.norm(np.array(t.root_fillet.p1)) - t.r_root) < 1e-12      # ends on the root circle
    assert abs(np.linalg.norm(np.array(t.root_fillet.p0) - cf) - rho) < 1e-12      # starts on the concave circle


@pytest.mark.parametrize("tip_round", [0.0, 0.03])
def test_outline_is_g1_except_at_tip_corners(tip_round):
    """Unit tangents continuous (1e-9 rad) at every joint except the sharp tip corners (a real
    corner); with a tip round every joint is G1."""
    t = fs_tooth(_with("dca", tip_round=tip_round))
    pieces = [p for p, _, _ in t.pitch()]
    roles = [r for _, _, r in t.pitch()]
    for i in range(len(pieces) - 1):
        ta, tb = _tangent(pieces[i], True), _tangent(pieces[i + 1], False)
        kink = abs(math.atan2(ta[0] * tb[1] - ta[1] * tb[0], ta @ tb))
        if tip_round == 0 and "tip" in (roles[i], roles[i + 1]):
            assert kink > 1e-3          # the tip corner stays a corner
        else:
            assert kink < 1e-9, (roles[i], roles[i + 1], kink)


def test_tip_corner_on_tip_circle_and_flank():
    t = fs_tooth(_with("dca", tip_round=0.0))
    assert t.tip_round is None
    T = np.array(t.convex.p0)
    assert abs(np.linalg.norm(T) - t.r_tip) < 1e-12
    assert abs(np.linalg.norm(T - np.array(t.convex.center)) - t.convex.radius) < 1e-12
    # the S1 corner of DCAFlank (on the line y = y_tip) lies just above the tip circle: the arc is trimmed
    assert T[1] < t.r_tip and 0 < t.tip_half_angle < math.pi / t.zf


@pytest.mark.parametrize("rt", [0.005, 0.03, 0.1])
def test_tip_round_is_tangent_to_convex_arc_and_tip_circle(rt):
    """Centre distances |c| = R_t − r_t and |c − Ca| = ρa − r_t (internal tangency), its ends on the
    tip circle and on the convex circle (1e-12 mm, round-off of the circle intersections). It only
    removes the corner: outside the disc about the sharp corner T that holds the round, the
    rounded outline is the sharp one (both flanks' corners); inside it the round stays within the tip circle."""
    sharp, t = fs_tooth(_with("dca", tip_round=0.0)), fs_tooth(_with("dca", tip_round=rt))
    r, ca = t.tip_round, np.array(t.convex.center)
    c = np.array(r.center)
    assert abs(r.radius - rt) < 1e-15
    assert abs(np.linalg.norm(c) - (t.r_tip - rt)) < 1e-12
    assert abs(np.linalg.norm(c - ca) - (t.convex.radius - rt)) < 1e-12
    assert abs(np.linalg.norm(np.array(r.p0)) - t.r_tip) < 1e-12                    # T_t on the tip circle
    assert abs(np.linalg.norm(np.array(r.p1) - ca) - t.convex.radius) < 1e-12      # T_a on the convex circle
    assert np.allclose(r.p1, t.convex.p0, atol=1e-12) and np.allclose(t.tip().p1, r.p0, atol=1e-12)
    assert 0 < t.tip_half_angle < sharp.tip_half_angle
    T = np.array(sharp.convex.p0)
    reach = max(np.linalg.norm(np.array(r.p0) - T), np.linalg.norm(np.array(r.p1) - T))
    pts = sample_chain(tuple(p for p, _, _ in sharp.pitch()), 0.0005)
    near = [np.linalg.norm(pts - corner, axis=1) <= reach * (1 + 1e-9) for corner in (T, T * [-1, 1])]
    far = pts[~(near[0] | near[1])]
    d = np.min([distance_to_piece(p, far) for p, _, _ in t.pitch()], axis=0)
    assert d.max() < 1e-12
    assert np.all(np.linalg.norm(sample_chain((r,), 0.0002), axis=1) <= t.r_tip + 1e-12)
    # exact (Green) area of the rounded ring against the dense polygon, as for the sharp one
    ring = [lp.piece for lp in t.ring()]
    check_closed(ring, 1e-12, "fs")
    assert abs(_richardson(ring) - math.pi * t.r_bore**2 - t.area()) / t.area() < 1e-8
    assert t.area() < sharp.area()


def test_tip_round_that_does_not_fit_is_caught():
    with pytest.raises(CaseError, match="smaller than the convex arc radius") as e:
        fs_tooth(_with("dca", tip_round=0.8))
    assert e.value.key == "dca.tip_round"
    with pytest.raises(CaseError, match="dca.tip_round"):
        fs_tooth(_with("dca", tip_round=0.5))          # passes A or eats the whole tip flat
    with pytest.raises(CaseError, match="must be >= 0"):
        _with("dca", tip_round=-0.01)


def test_ring_closed_simple_and_area_matches_dense_polygon(case):
    """Green's-theorem area (exact) vs shapely areas of dense exact samplings.

    A polygon through points spaced ds misses Σ Δθ·ds²/12 (O(ds²)): with ds = 1 and 0.5 µm,
    Richardson extrapolation removes that term, leaving O(ds⁴) ≈ 1e-9 relative."""
    t = fs_tooth(case)
    ring = [lp.piece for lp in t.ring()]
    check_closed(ring, 1e-12, "fs")
    assert shapely.Polygon(sample_chain(tuple(ring), 0.002)).is_valid
    assert abs(_richardson(ring) - math.pi * t.r_bore**2 - t.area()) / t.area() < 1e-8


def test_green_area_of_pieces():
    """Arc formula against the analytic sector + triangles of a half disc."""
    r = 2.0
    chain = [Arc((1.0, 0.5), r, 0.0, math.pi), Line((1.0 - r, 0.5), (1.0 + r, 0.5))]
    assert abs(signed_area(chain) - math.pi * r * r / 2) < 1e-14


def test_cam_area_against_polygon(case):
    """Steiner's formula for the parallel curve vs a 2^17-gon of exact contour points."""
    pts = cam_points(case, 1e-9)
    assert abs(shapely.Polygon(pts).area - cam_area(case)) / cam_area(case) < 1e-9


def test_root_fillet_that_does_not_fit_is_caught(case):
    rmax = ToothBlank.from_case(case).max_fillet_axis()
    assert 0.02 < rmax < 0.03
    fs_tooth(_with("dca", root_fillet=rmax * 0.999))
    with pytest.raises(CaseError, match="root fillet does not fit") as e:
        fs_tooth(_with("dca", root_fillet=rmax * 1.001))
    assert e.value.key == "dca.root_fillet"
    # the largest that fits is suggested rounded down, so that the value suggested is accepted
    suggested = float(str(e.value).split("use dca.root_fillet <= ")[1].split()[0])
    assert 0.999 * rmax < suggested < rmax
    # the mesher's own refusal (a case built in code): the largest fillet it suggests is rounded down,
    # so that value is accepted, not refused again (dca160: 0.026875 mm → 0.0268, not 0.0269)
    import dataclasses

    with pytest.raises(CaseError, match="fillets of adjacent teeth overlap") as e:
        fs_tooth(dataclasses.replace(case, dca=dataclasses.replace(case.dca, root_fillet=rmax * 1.001)))
    suggested = float(str(e.value).split("largest root fillet that fits this tooth is ")[1].split()[0])
    assert e.value.key == "dca.root_fillet" and rmax - 1e-4 < suggested <= rmax
    fs_tooth(dataclasses.replace(case, dca=dataclasses.replace(case.dca, root_fillet=suggested)))
    with pytest.raises(CaseError, match="dca.root_fillet"):
        fs_tooth(_with("dca", root_fillet=0.3 * case.gear.m))      # the schema default is too big here
    with pytest.raises(CaseError, match="smaller than the concave arc radius"):
        fs_tooth(_with("dca", root_fillet=0.7))


@pytest.mark.parametrize("key,scale", [("tip_round", 0.5), ("tip_round", 0.8), ("root_fillet", 1.001),
                                       ("root_fillet", 0.7)])
def test_loader_and_mesher_refuse_alike(case, key, scale):
    """One rule set for the tooth's edges: a round or fillet the loader refuses (case file), the mesher
    refuses too (case built in code, past the loader), with the same key and rule. The fillet's scale
    is of the largest fillet tangent to the tooth-space axis (ToothBlank.max_fillet_axis, found by a
    bisection on that tangency, not by the rule); the others are mm."""
    import dataclasses

    value = scale * ToothBlank.from_case(case).max_fillet_axis() if scale > 1 else scale
    with pytest.raises(CaseError) as by_loader:
        _with("dca", **{key: value})
    with pytest.raises(CaseError) as by_mesher:
        fs_tooth(dataclasses.replace(case, dca=dataclasses.replace(case.dca, **{key: value})))
    assert by_loader.value.key == by_mesher.value.key == "dca." + key
    assert by_loader.value.rule.split("; ")[0] == by_mesher.value.rule.split("; ")[0]


def test_overlapping_teeth_are_caught():
    with pytest.raises(CaseError, match="dca.sp"):
        _with("dca", sp=0.75)


# ---------------------------------------------------------------- CS ring
def test_cs_fixture_ring(case):
    ts = fixture_tooth_space(case)
    cs = CSRing.from_tooth_space(ts, case)
    assert set(cs.groups) == {"cs_tips", "cs_fillets", "cs_flanks", "cs_bottoms"}
    ring = [lp.piece for lp in cs.ring()]
    check_closed(ring, 1e-9, "cs")
    inner = _richardson(ring)
    assert abs((math.pi * cs.outer_radius**2 - inner) - cs.area()) / cs.area() < 1e-9


def test_cs_geometric_classification_matches_labels(case):
    ts = fixture_tooth_space(case)
    from meshing.cs_geometry import _group_of_label, classify

    assert classify(ts.pieces, 0.02) == [_group_of_label(x) for x in ts.labels]


def test_bad_cs_chains_are_caught(case):
    ts = fixture_tooth_space(case)
    with pytest.raises(ValueError, match="−π/zc to \\+π/zc"):
        CSRing.from_tooth_space(ts.pieces[1:], case)
    # a chain that folds back on itself (cusp)
    p = list(ts.pieces)
    p[3] = Line(p[3].p1, p[3].p0)
    with pytest.raises(ValueError, match="do not meet|turns by"):
        CSRing.from_tooth_space(p, case)
    with pytest.raises(CaseError, match="mesh.cs_outer_radius"):
        CSRing.from_tooth_space(ts, _with("mesh", cs_outer_radius=26.5))


def test_cs_tooth_spaces_that_overlap_are_caught(case):
    """A tooth space scaled wider than one pitch crosses its neighbours."""
    ts = fixture_tooth_space(case, gap=0.05, depth=0.4)
    from conjugate.geometry.plane import rot

    half = math.pi / case.gear.zc
    a = 1.6   # stretch the angles of every point by 1.6 about the axis, then clip to the pitch ends

    def stretch(xy):
        r, th = math.hypot(*xy), math.atan2(xy[0], xy[1])
        th = th * a
        return (r * math.sin(th), r * math.cos(th))

    pts = [stretch(p.p0) for p in ts.pieces] + [stretch(ts.pieces[-1].p1)]
    pts[0] = tuple(rot(-half, (0.0, math.hypot(*pts[0]))))
    pts[-1] = tuple(rot(half, (0.0, math.hypot(*pts[0]))))
    chain = [Line(pts[i], pts[i + 1]) for i in range(len(pts) - 1)]
    with pytest.raises(ValueError):
        CSRing.from_tooth_space(chain, case)


# ---------------------------------------------------------------- assembly interference
def test_assembly_poses_match_precise_kinematics(case):
    """Tooth k at φ2 = 0 vs the precise Motion at the same φ1 turned back by its φ2 (1e-12)."""
    beta, p = assembly_poses(case, case.gear.zf)
    kin = Kinematics.from_case(case, "precise")
    for k in (0, 3, 17, 40, 79, 121, 159):
        phi1 = math.atan2(p[k, 0], p[k, 1])
        mo = kin(np.array([phi1]))
        pS = rotate(mo.phi2, mo.p)[0]   # S2 → S: undo the WG rotation (polar angle γ + φ2 = φ1)
        assert np.allclose(pS, p[k], atol=1e-11, rtol=0), k
        d = (beta[k] - (mo.beta[0] + mo.phi2[0]) + math.pi) % (2 * math.pi) - math.pi
        assert abs(d) < 1e-12, k
    assert np.allclose(p[0], [0.0, case.a], atol=1e-12) and abs(beta[0]) < 1e-15


def test_interference_clear_and_caught(case):
    fs = fs_tooth(case)
    ok = CSRing.from_tooth_space(fixture_tooth_space(case), case)
    assert overlap(case, fs, ok).max_depth_mm < -0.005
    # tooth 0 sits at (0, a), β = 0: a fixture closer than the FS flank by 10 µm overlaps by ~10 µm there
    tight = CSRing.from_tooth_space(fixture_tooth_space(case, gap=-0.01), case)
    with pytest.raises(InterferenceError, match="intersects the FS at assembly") as e:
        prepare(case, fixture_tooth_space(case, gap=-0.01))
    assert "mesh.interference_tol_um" in str(e.value)
    ov = overlap(case, fs, tight)
    assert ov.max_depth_mm >= 0.0099       # at least tooth 0's 10 µm (other teeth may go deeper)


def test_distance_to_piece_exact():
    arc = Arc((0.0, 0.0), 1.0, 0.0, math.pi / 2)
    xy = np.array([[2.0, 0.0], [0.0, 0.5], [-1.0, 0.0], [math.sqrt(0.5) * 3, math.sqrt(0.5) * 3]])
    assert np.allclose(distance_to_piece(arc, xy), [1.0, 0.5, math.sqrt(2.0), 2.0], atol=1e-15)


# ---------------------------------------------------------------- sizes and keys
def test_sizes_levels_and_overrides(case):
    L = fs_tooth(case).root_fillet.length
    s = {lv: sizes_for(case, L, lv) for lv in ("coarse", "default", "fine")}
    assert s["coarse"].h_flank > s["default"].h_flank > s["fine"].h_flank
    assert s["coarse"].h_fillet > s["default"].h_fillet > s["fine"].h_fillet
    assert s["fine"].h_fillet < 1e-3             # ≈ 1 µm or less: the root-stress convergence needs it
    assert all(x.h_rim <= case.gear.t / 4 for x in s.values())
    o = sizes_for(_with("mesh", h_flank=0.01, h_rim=1.0, sag_um=0.2), L)
    assert o.h_flank == 0.01 and o.h_rim == case.gear.t / 4 and o.sag == pytest.approx(2e-4)


@pytest.mark.parametrize("key,value", [("level", "ultra"), ("engagement_deg", 0.0), ("h_flank", -1.0),
                                       ("cs_outer_radius", 0.0), ("max_aspect", 1.0), ("bogus", 1)])
def test_mesh_keys_validated(key, value):
    with pytest.raises(CaseError, match=f"mesh.{key}"):
        _with("mesh", **{key: value})


def test_cli_reports_missing_profile(tmp_path, capsys):
    from meshing.__main__ import main

    assert main([str(CASE), "--out", str(tmp_path), "--method", "precise"]) == 2
    err = capsys.readouterr().err
    assert "no CS profile" in err and "make profile" in err


# ---------------------------------------------------------------- boundary-exact depths
def test_cs_depth_is_exact_on_the_outline_and_the_half_pitch_line(case):
    """The FS tip on the minor axis of a gear with zf a multiple of 4 and zc = zf + 2 (dca160: 160/162)
    lies exactly on a CS half-pitch line (tooth zf/4 at polar angle 90° = 81·π/162): there the depth is
    the signed distance to the CS tip circle, negative (in the air), not the clearance counted as
    interference (a point-in-polygon test puts the polygon's edge, the half-pitch line, outside the air:
    97 µm of false interference). Points exactly on the outline have depth 0 to round-off; points off it
    agree with shapely's distance to a dense polyline of three pitches, signed by containment."""
    from meshing.interference import assembled, cs_depth

    fs = fs_tooth(case)
    ts = fixture_tooth_space(case)
    cs = CSRing.from_tooth_space(ts, case)
    zf, zc = case.gear.zf, case.gear.zc
    assert zf % 4 == 0 and zc == zf + 2
    r_tip_cs = ts.pieces[-1].radius                      # the fixture's CS tip circle (concentric)
    tip = assembled(case, zf, np.array([[0.0, fs.r_tip - fs.r_m]]))[zf // 4, 0]
    assert abs(math.atan2(tip[0], tip[1]) - (zc // 4 * 2 + 1) * math.pi / zc) < 1e-12   # on the half-pitch line
    _, _, _, d = cs_depth(tip[None], cs)
    assert d[0] < 0 and abs(d[0] + (r_tip_cs - math.hypot(*tip))) < 1e-12
    # the whole check on the assembled gear: the minor-axis tooth is clear by the same amount
    ov = overlap(case, fs, cs)
    assert ov.max_depth_mm < 0
    # on the half-pitch line: below, on and above the CS tip circle
    half = math.pi / zc
    for r, want in ((r_tip_cs - 0.01, -0.01), (r_tip_cs, 0.0), (r_tip_cs + 0.01, 0.01)):
        _, _, _, d = cs_depth(np.array([[r * math.sin(half), r * math.cos(half)]]), cs)
        assert abs(d[0] - want) < 1e-12, (r, d[0], want)
    # points exactly on pieces (arc interiors and ends, the line) of the three pitches
    on = []
    for k in (-1, 0, 1):
        for pc in ts.pieces:
            for s_ in (0.0, 0.37 * pc.length, pc.length):
                on.append(rotate(-k * 2 * half, pc.point(np.array(s_))))
    _, _, _, d = cs_depth(np.array(on), cs)
    assert np.abs(d).max() < 1e-12
    # off the outline: against shapely (dense polyline, its chord sag < 1e-9 mm), sign by containment
    rng = np.random.default_rng(3)
    pitch3 = np.concatenate([rotate(-k * 2 * half, sample_chain(ts.pieces, 2e-5)) for k in (1, 0, -1)])
    line = shapely.LineString(pitch3)
    air = shapely.Polygon(np.vstack([[0.0, 0.0], sample_chain(ts.pieces, 2e-5)]))
    base = sample_chain(ts.pieces, 0.01)
    pts = base[rng.integers(0, len(base), 400)] + rng.normal(0.0, 0.02, (400, 2))
    _, _, _, d = cs_depth(pts, cs)
    dist = shapely.distance(shapely.points(pts), line)
    inside_air = shapely.contains_xy(air, pts[:, 0], pts[:, 1])
    sel = (dist > 1e-6) & (np.abs(np.arctan2(pts[:, 0], pts[:, 1])) < half - 1e-9)
    assert np.abs(np.abs(d[sel]) - dist[sel]).max() < 1e-8
    assert np.array_equal(d[sel] < 0, inside_air[sel])



def test_cs_depth_of_one_pitch_needs_a_mirror_symmetric_chain(case):
    """cs_depth measures one pitch only when the chain is its own mirror image (then a nearer outline
    point across a half-pitch line has its mirror in the point's own sector). The profile stage's chain
    (here the fixture's) is; the same chain turned by a fifth of the half pitch is not, and its depths
    — from the chain and its two neighbours — agree with shapely's distance to the dense ring of three
    pitches, signed by containment in their air, including points beside the half-pitch lines, where
    the chain alone (the symmetric shortcut) is wrong by up to the turn."""
    import dataclasses

    from meshing.chain import rotate_piece, signed_distance_to_chain
    from meshing.interference import cs_depth

    ts = fixture_tooth_space(case)
    cs = CSRing.from_tooth_space(ts, case)
    assert cs.mirror_symmetric
    half = math.pi / case.gear.zc
    eps = 0.2 * half
    turned = tuple(rotate_piece(p, eps) for p in cs.pieces)            # polar angles −π/zc + ε … π/zc + ε
    bent = dataclasses.replace(cs, pieces=turned)
    assert not bent.mirror_symmetric
    # points beside both half-pitch lines of space 0, from the CS tip circle out to the bottom
    rng = np.random.default_rng(5)
    r_lo, r_hi = bent.radii()
    th = rng.choice([-1.0, 1.0], 600) * half + rng.uniform(-0.4 * half, 0.4 * half, 600)
    r = rng.uniform(r_lo - 0.05, r_hi, 600)
    pts = np.stack([r * np.sin(th), r * np.cos(th)], -1)
    _, loc, _, d = cs_depth(pts, bent)
    dense = [rotate(-k * 2 * half, sample_chain(turned, 2e-5)) for k in (1, 0, -1)]
    line = shapely.LineString(np.concatenate(dense))
    air = shapely.union_all([shapely.Polygon(np.vstack([[0.0, 0.0], c])) for c in dense])
    dist = shapely.distance(shapely.points(loc), line)
    sel = dist > 1e-6
    assert sel.sum() > 500
    assert np.abs(np.abs(d[sel]) - dist[sel]).max() < 1e-8
    assert np.array_equal(d[sel] < 0, shapely.contains_xy(air, loc[sel, 0], loc[sel, 1]))
    # the shortcut on this chain would be wrong: it is what the symmetry check guards
    _, sd1 = signed_distance_to_chain(turned, loc, free="right")
    assert np.abs(-sd1[sel] - d[sel]).max() > 1e-3

def test_default_cs_outer_radius_follows_the_gear(case):
    """mesh.cs_outer_radius = 0 takes the default that follows the gear: 1.25·r_p (or the tooth-space
    bottom + 4·t if larger), so a gear twice the size gets twice the radius, and the CS ring built
    with it passes its own rule (outer radius ≥ bottom + 4·t)."""
    import dataclasses

    from meshing.cs_geometry import OUTER_PITCH_RATIO, default_outer_radius, outer_radius
    from pipeline.studies.scaling import scaled

    r = default_outer_radius(case)
    assert r == pytest.approx(OUTER_PITCH_RATIO * case.gear.r_p)
    assert default_outer_radius(scaled(case, 2.0)) == pytest.approx(2 * r, rel=1e-12)
    auto = dataclasses.replace(case, mesh=dataclasses.replace(case.mesh, cs_outer_radius=0.0))
    assert outer_radius(auto) == r and outer_radius(case) == case.mesh.cs_outer_radius
    cs = CSRing.from_tooth_space(fixture_tooth_space(auto), auto)
    assert cs.outer_radius == r
    thick = dataclasses.replace(auto, gear=dataclasses.replace(auto.gear, t=2.0))
    from conjugate.geometry.dca import DCAFlank

    bottom = thick.neutral.major_radius + DCAFlank.from_case(thick).y_tip + thick.cs_profile.c_tip
    assert default_outer_radius(thick) == pytest.approx(bottom + 8.0)


def test_short_cs_piece_is_refused_before_gmsh(case):
    """A tooth-space piece shorter than MIN_PIECE_M·m is refused by the ring's checks with its name and
    length (the profile stage never builds one; gmsh would mesh it with degenerate triangles)."""
    from conjugate.profile.toothspace import MIN_PIECE_M
    from meshing.build import prepare

    ts = fixture_tooth_space(case)
    p = list(ts.pieces)
    arc = p[-1]                                         # the tip arc: cut it to 0.5·MIN_PIECE_M·m
    th = 0.5 * MIN_PIECE_M * case.gear.m / arc.radius
    from conjugate.geometry.curves import Arc as _Arc

    short = _Arc(arc.center, arc.radius, arc.theta1 + math.copysign(th, arc.theta0 - arc.theta1), arc.theta1)
    long_ = _Arc(p[-2].center, p[-2].radius, p[-2].theta0, p[-2].theta1)   # unchanged neighbour
    bad = type(ts)(pieces=tuple(p[:-2]) + (long_, short), labels=ts.labels)
    with pytest.raises(ValueError, match=r"piece \d+ \(tip\) is .* shorter than 0.001·m"):
        prepare(case, bad)
