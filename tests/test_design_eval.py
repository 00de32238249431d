"""The in-memory design evaluation against the pipeline's own stages and brute force.

``pipeline/optimise/evaluate.py`` runs the conjugate and profile stages' functions and computes the backlash
over the engagement sector; these tests show it gives the stages' numbers (zones, fit, backlash
statistics) on the case's rounded tooth, with and without ``cs_profile.offset``, that the sector's
backlash map is the stage's, and that the new quantities (continuous minimum gap, tip clearance, root
land, tip thickness) agree with independent computations (dense sampling, shapely distances,
``meshing.fs_geometry``).
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from conjugate.backlash.cycle import fs_tooth_pieces, statistics, tooth_poses
from conjugate.backlash.sector import (SectorGap, engaged_backlash, lattice_step_deg, quarter_check,
                                       two_space_pieces)
from conjugate.profile.build import build_profile
from pipeline.optimise.evaluate import EvalSettings, evaluate
from conjugate.geometry.distance import Chain, chain_gap
from conjugate.motion.tabulated import TabulatedEllipse, precise_kinematics
from conjugate.motion.kinematics import Ellipse
from conjugate.geometry.manufacture import ToothBlank

@pytest.fixture(scope="module")
def case160(case160_sharp):
    """The spec's sharp tooth: these tests pair the case with ``solutions`` (conftest)."""
    return case160_sharp



@pytest.fixture(scope="module")
def precise_design(case160, solutions):
    """dca160's precise design as the profile stage builds it: points, fit, tooth space."""
    p = solutions["precise"].points()
    q = np.column_stack([p["x2"], p["y2"]])
    fr, ts = build_profile(case160, "precise", q)
    return q, fr, ts


def test_tabulated_arc_length(case160):
    """Hermite table of s(φ1) against the closed form: ≤ 1e-10 mm (the cover test's tolerance is
    1e-9 mm, zone bounds 1e-8°); the closed form beyond ±90°."""
    e = Ellipse.inextensible(case160.r_m, case160.a)
    t = TabulatedEllipse.inextensible(case160.r_m, case160.a)
    x = np.concatenate([np.random.default_rng(1).uniform(-np.pi / 2, np.pi / 2, 20000), [-np.pi / 2, 0, np.pi / 2]])
    err = np.abs(t.arc_length(x) - e.arc_length(x)).max()
    assert err < 1e-10, err
    assert t.arc_length(np.array([2.0]))[0] == e.arc_length(np.array([2.0]))[0]


@pytest.fixture(scope="module")
def rounded_stages():
    """dca160's own rounded tooth (tip round 0.03 mm, root fillet 0.02 mm) through the conjugate, profile
    and backlash stages' functions (``solver.solve``, ``cs_profile.fit_input`` + ``build_profile``,
    ``backlash_stage.run_design``), without and with a CS flank offset of 0.005·m. The backlash map at
    1° WG steps (lattice 0.1125° for 160/162) keeps the stage cheap; the comparison needs only the
    same lattice on both sides."""
    from casefile import load_case
    from conjugate.stages.backlash import run_design
    from conjugate.profile.build import fit_input
    from conjugate.envelope.solver import solve

    base = load_case(Path(__file__).resolve().parent.parent / "cases" / "dca160.toml")
    base = dataclasses.replace(base, backlash=dataclasses.replace(base.backlash, step_deg=1.0))
    assert base.dca.tip_round > 0 and base.dca.root_fillet > 0
    res = solve(base, "precise")
    zones = [tuple(z.phi1_deg) for z in res.zones if z.flank == "right"]
    out = {}
    for delta in (0.0, 0.005 * base.gear.m):
        case = dataclasses.replace(base, cs_profile=dataclasses.replace(base.cs_profile, offset=delta))
        fr, ts = build_profile(case, "precise", *fit_input(res))
        _, quarters, _ = run_design(case, ts, zones)
        out[delta] = (case, zones, fr, quarters["axis0_plus"])
    return out


@pytest.mark.parametrize("which", ["no offset", "offset"])
def test_evaluation_equals_the_stages_on_the_rounded_tooth(rounded_stages, which):
    """The optimiser's evaluation of the rounded tooth at the case's grids gives the stages' zones
    (1e-9°), fit radii and parameters (1e-9 mm: the same fit, continuous clearance, keep-out paths and
    offset), and engaged backlash statistics at the stage's lattice (1e-6 µm; the sector's tabulated arc
    length moves a pose by ≤ 1e-11 mm, measured 3e-9 µm) with the stage's pair counts (each φ met
    gcd(zc, 360/step) times by the stage's tooth × WG grid)."""
    delta = sorted(rounded_stages)[0 if which == "no offset" else 1]
    case, zones, fr, ref = rounded_stages[delta]
    cj, bl = case.conjugate, case.backlash
    st = EvalSettings(n_flank=cj.n_flank, n_wg=cj.n_wg, zone_tol_deg=cj.zone_tol_deg,
                      backlash_spacing_deg=lattice_step_deg(case.gear.zf, case.gear.zc, bl.step_deg),
                      root_fillet_max=case.dca.root_fillet, min_root_land=0.0, tip_round=case.dca.tip_round)
    ev = evaluate(case, st)
    assert ev.ok, ev.error
    assert ev.mfg["root_fillet_mm"] == case.dca.root_fillet     # the stage's tooth is the one evaluated
    assert len(ev.zones_phi1_deg) == len(zones) == 2
    assert np.abs(np.array(ev.zones_phi1_deg) - np.array(zones)).max() <= 1e-9
    assert abs(ev.fit["rho_concave_mm"] - fr.fit.rho_c) <= 1e-9
    assert abs(ev.fit["rho_convex_mm"] - fr.fit.rho_v) <= 1e-9
    assert np.abs(np.array(ev.fit["vector"]) - fr.fit.vector()).max() <= 1e-9
    assert abs(ev.fit["deviation_max_um"] - fr.max_um) <= 1e-6
    for k in ("mean_um", "max_um", "min_um", "std_um"):
        assert abs(ev.backlash[k] - ref[k]) <= 1e-6, (k, ev.backlash[k], ref[k])
    times = math.gcd(case.gear.zc, int(round(360.0 / bl.step_deg)))
    assert ev.backlash["n_pairs"] * times == ref["n_pairs"]
    assert ev.backlash["n_contact"] * times == ref["n_contact"]
    if delta > 0:   # the offset fit is the fit without offset moved by delta along its normal
        _, _, fr0, _ = rounded_stages[0.0]
        assert np.abs(np.array(ev.fit["vector"]) - fr0.fit.offset(delta).vector()).max() <= 1e-12


@pytest.fixture(scope="module")
def sector(case160, solutions, precise_design):
    _, _, ts = precise_design
    kin = precise_kinematics(case160)
    fs = Chain.from_pieces(fs_tooth_pieces(solutions["precise"].flank), "left")
    cs = Chain.from_pieces(ts.pieces, "right")
    return SectorGap(fs, cs, kin), ts


def test_sector_gap_is_the_stage_map(case160, sector):
    """g(φ1) at the φ1 of random (tooth, WG angle) pairs of the stage's grid equals the stage's
    pair gap (tooth_poses + chain_gap) to 2e-8 µm: the map is one function of φ1. (The tabulated arc
    length differs from the closed form by ≤ 1e-11 mm, which moves the pose by as much.)"""
    sg, _ = sector
    ell = Ellipse.inextensible(case160.r_m, case160.a)
    rng = np.random.default_rng(5)
    k = rng.integers(0, 160, 400)
    phi2 = np.radians(rng.integers(0, 1440, 400) * 0.25)
    ps = tooth_poses(ell, 160, 162, k, phi2)
    g_stage = chain_gap(sg.fs, sg.cs, ps.beta, ps.p).gap
    # the same pose from φ1 alone: fold φ1 into (−90°, 90°] as the tooth's position relative to its space
    rel = (ps.phi1 + np.pi / 2) % np.pi - np.pi / 2
    sel = np.abs(rel) < np.radians(89.0)        # away from the minor axis, where the space index flips
    same = np.isclose((ps.phi1 - rel) / np.pi % 2, 0) | np.isclose((ps.phi1 - rel) / np.pi % 2, 2)
    use = sel & same                              # first major axis: the pose is Kinematics(φ1) itself
    assert use.sum() > 100
    g = sg.gap(rel[use])
    assert np.abs(g - g_stage[use]).max() * 1e3 < 2e-8


def test_engaged_statistics_equal_stage(case160, solutions, precise_design):
    """Statistics over the uniform φ grid of the stage's lattice spacing (0.028125° for dca160) equal
    the backlash stage's (run_design: 230 400 pairs) to 2e-8 µm (the tabulated arc length, see
    above), and the counts match."""
    from conjugate.stages.backlash import run_design

    _, _, ts = precise_design
    zones = [tuple(z.phi1_deg) for z in solutions["precise"].zones if z.flank == "right"]
    bm, quarters, _ = run_design(case160, ts, zones)
    ref = quarters["axis0_plus"]
    step = lattice_step_deg(160, 162, case160.backlash.step_deg)
    assert step == pytest.approx(0.028125, abs=1e-15)
    kin = precise_kinematics(case160)
    sg = SectorGap(Chain.from_pieces(fs_tooth_pieces(solutions["precise"].flank), "left"),
                   Chain.from_pieces(ts.pieces, "right"), kin)
    b = engaged_backlash(sg, zones, step)
    st = statistics(b, case160.backlash.contact_tol_um, case160.backlash.interference_tol_um)
    # the stage meets each φ gcd(zc, n) = 18 times
    assert st["n_pairs"] * 18 == ref["n_pairs"]
    for k in ("mean_um", "max_um", "min_um", "std_um"):
        assert abs(st[k] - ref[k]) < 2e-8, (k, st[k], ref[k])
    assert st["n_contact"] * 18 == ref["n_contact"]


def test_quarter_check_against_dense_sampling(case160, solutions, precise_design):
    """Cycle minimum and minor-axis tip clearance of quarter_check against a dense scan (0.002°)
    of g: the refined minimum is never above the scan's (by more than 1e-9 µm) and within 1e-3 µm of
    it; the chain of one CS space gives the same g as two spaces below 60° (1e-9 µm), which is why
    quarter_check switches to two spaces only above it."""
    _, _, ts = precise_design
    kin = precise_kinematics(case160)
    fs = Chain.from_pieces(ToothBlank.from_case(case160).pieces_with_root(0.02), "left")
    one = SectorGap(fs, Chain.from_pieces(ts.pieces, "right"), kin)
    two = SectorGap(fs, Chain.from_pieces(two_space_pieces(ts.pieces, 162), "right"), kin)
    qc = quarter_check(one, two, 0.25)
    x = np.radians(np.arange(0.0, 90.0 + 1e-9, 0.002))
    g = two.gap(x) * 1e3
    assert qc.min_um <= g.min() + 1e-9
    assert qc.min_um >= g.min() - 1e-3
    w = x >= np.radians(80.0)
    assert qc.tip_clearance_um <= g[w].min() + 1e-9
    assert qc.tip_clearance_um >= g[w].min() - 1e-3
    lo = x <= np.radians(60.0)
    assert np.abs(one.gap(x[lo][::10]) - two.gap(x[lo][::10])).max() * 1e3 < 1e-9


def test_tip_clearance_against_shapely(case160, precise_design):
    """Gap near the minor axis against shapely's distance between the sampled FS tooth and the sampled
    CS chain of two spaces (0.2 µm samples: chord error < 1e-3 µm), at φ1 = 80°, 85°, 90°."""
    shapely = pytest.importorskip("shapely")
    from shapely.geometry import LineString

    from conjugate.geometry.curves import sample_chain
    from conjugate.motion.kinematics import rotate

    _, _, ts = precise_design
    kin = precise_kinematics(case160)
    pieces = ToothBlank.from_case(case160).pieces_with_root(0.02)
    two_p = two_space_pieces(ts.pieces, 162)
    sg = SectorGap(Chain.from_pieces(pieces, "left"), Chain.from_pieces(two_p, "right"), kin)
    cs_line = LineString(sample_chain(two_p, 2e-4))
    p1 = sample_chain(pieces, 2e-4)
    for deg in (80.0, 85.0, 90.0):
        mo = kin(np.radians([deg]))
        fs_line = LineString(rotate(mo.beta[0], p1) + mo.p[0])
        d = fs_line.distance(cs_line) * 1e3
        g = sg.gap(np.radians([deg]))[0] * 1e3
        assert g > 50 and abs(g - d) < 2e-3, (deg, g, d)
    del shapely


@pytest.mark.parametrize("rf", [0.005, 0.012, 0.02, 0.026])
def test_root_land_matches_meshing(case160, rf):
    """Root land, tip thickness and the tip flat of conjugate.geometry.manufacture against the FS ring that
    meshing.fs_geometry builds (1e-12 mm); the largest fillet (its centre on the tooth-space axis, by
    root finding) leaves no root land by the fillet's own construction (circle intersections), 1e-9 mm."""
    from meshing.fs_geometry import fs_tooth

    tb = ToothBlank.from_case(case160)
    c = dataclasses.replace(case160, dca=dataclasses.replace(case160.dca, root_fillet=rf, tip_round=0.0))
    ft = fs_tooth(c)
    assert abs(tb.root_land(rf) - 2 * ft.r_root * (math.pi / 160 - ft.root_half_angle)) < 1e-12
    assert abs(tb.tip_thickness() - 2 * ft.r_tip * ft.tip_half_angle) < 1e-12
    assert abs(tb.root_land(tb.max_fillet_axis())) < 1e-9
    c = dataclasses.replace(case160, dca=dataclasses.replace(case160.dca, tip_round=0.03))
    assert abs(tb.tip_round(0.03)[3] - 2 * fs_tooth(c).r_tip * fs_tooth(c).tip_half_angle) < 1e-9
    land = tb.root_land(rf)
    r = tb.max_fillet(land)
    assert abs(r - rf) < 1e-8 and tb.root_land(r) >= land


def test_fs_chain_with_root_is_g1_and_closed_to_the_root(case160):
    """The FS chain with fillets and root land: consecutive pieces meet (1e-12 mm), it ends on the
    tooth-space axes at ±π/zf, and only the tip corners are kinks."""
    tb = ToothBlank.from_case(case160)
    ps = tb.pieces_with_root(0.02)
    gaps = [np.hypot(*np.subtract(a.p1, b.p0)) for a, b in zip(ps[:-1], ps[1:])]
    assert max(gaps) < 1e-12
    for p, sgn in ((ps[0].p0, -1), (ps[-1].p1, 1)):
        ang = math.atan2(p[0], p[1] + case160.r_m)
        assert abs(ang - sgn * math.pi / 160) < 1e-12
    ch = Chain.from_pieces(ps, "left")
    assert len(ch.verts) == 4   # both chain ends and the two tip corners


def test_evaluate_reports_a_bad_design(case160):
    """A design that breaks a geometric rule is reported (step, message naming the key), not raised."""
    bad = dataclasses.replace(case160, dca=dataclasses.replace(case160.dca, rho_a=0.1))
    ev = evaluate(bad)
    assert not ev.ok and ev.failed_step == "geometry" and "dca.rho_a" in ev.error


def test_evaluate_dca160(case160, solutions):
    """One evaluation of dca160 at the optimiser's settings with the sharp tooth (tip_round 0, the
    tooth of ``solutions``): the zones of the solver (1e-6°), the coverage from them, a feasible
    backlash (≥ −1 nm), the 0.027 mm largest root fillet."""
    ev = evaluate(case160, EvalSettings(tip_round=0.0))
    assert ev.ok
    ref = [z.phi1_deg for z in solutions["precise"].zones if z.flank == "right"]
    assert np.abs(np.array(ev.zones_phi1_deg) - np.array(ref)).max() < 1e-6
    phi = [z.phi_deg for z in solutions["precise"].zones if z.flank == "right"]
    assert ev.coverage == pytest.approx(4 * sum(b - a for a, b in phi) / 360, abs=1e-8)
    assert ev.min_gap_um > -1e-3
    assert ev.mfg["root_fillet_max_fit_mm"] == pytest.approx(0.026875, abs=1e-6)
    assert ev.mfg["root_fillet_mm"] == 0.0    # no fillet leaves the default 0.1·m root land


def test_evaluation_is_the_written_design(case160):
    """The search evaluates the tooth it writes: the settings' tip round and the fillet the rule chose,
    whatever the case's own tip_round and root_fillet say — dca160 with its 0.02 mm fillet evaluates
    as dca160 with fillet 0 (the rule's choice, the default root land) and the settings' round, to the
    bit, and differs from its own stage's tooth (the round in its zones)."""
    import dataclasses

    st = EvalSettings(tip_round=0.03)
    a = evaluate(case160, st).to_dict()
    designed = dataclasses.replace(case160, dca=dataclasses.replace(case160.dca, tip_round=0.03, root_fillet=0.0))
    b = evaluate(designed, st).to_dict()
    assert a["ok"] and a["zones_phi1_deg"] == b["zones_phi1_deg"] and a["min_gap_um"] == b["min_gap_um"]
    sharp = evaluate(case160, EvalSettings(tip_round=0.0)).to_dict()
    assert abs(sharp["zones_phi1_deg"][0][0] - a["zones_phi1_deg"][0][0]) > 0.05
