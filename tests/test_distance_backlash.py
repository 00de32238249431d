"""Exact chain distance (conjugate/geometry/distance.py) and the backlash cycle (conjugate/backlash/cycle.py)."""
import dataclasses
import math

import numpy as np
import pytest
from shapely.geometry import LineString

from casefile import load_case
from conjugate.profile.arcfit import fit_flank
from conjugate.backlash.cycle import (arc_length, backlash_map, engaged_mask, fs_tooth_pieces,
                                statistics, tooth_poses)
from conjugate.geometry.curves import Line, sample_chain
from conjugate.geometry.dca import DCAFlank
from conjugate.geometry.distance import Chain, chain_gap
from conjugate.motion.kinematics import Ellipse, Kinematics, rotate
from conjugate.envelope.solver import solve
from conjugate.profile.toothspace import CSToothSpace

_C = load_case("cases/dca160.toml")
CASE = dataclasses.replace(_C, dca=dataclasses.replace(_C.dca, tip_round=0.0))   # the spec's sharp tooth
FL = DCAFlank.from_case(CASE)
ELL = Ellipse.inextensible(CASE.r_m, CASE.a)
FS = Chain.from_pieces(fs_tooth_pieces(FL), "left")


@pytest.fixture(scope="module")
def precise():
    res = solve(CASE, "precise")
    p = res.points()
    q = np.column_stack([p["x2"], p["y2"]])
    from conjugate.profile.build import build_profile

    fr, ts = build_profile(CASE, "precise", q)     # as the pipeline does (clearance + tip-corner trace)
    zones = [z.phi1_deg for z in res.zones if z.flank == "right"]
    return p, q, fr, ts, zones


def test_against_shapely_brute_force(precise):
    """Random poses near contact: |gap| equals the dense-polyline distance (shapely) when the
    curves do not cross, to the chord error (ds = 0.2 µm: < 2e-7 mm); crossing ⇔ gap < 0."""
    *_, ts, _ = precise
    cs = Chain.from_pieces(ts.pieces, "right")
    kin = Kinematics.from_case(CASE, "precise")
    rng = np.random.default_rng(3)
    x = np.radians(rng.uniform(-50, 50, 40))
    mo = kin(x)
    beta = mo.beta + rng.normal(0, 2e-4, 40)          # perturb: clearance and interference both occur
    p = mo.p + rng.normal(0, 2e-4, (40, 2))
    g = chain_gap(FS, cs, beta, p).gap
    csl = LineString(sample_chain(ts.pieces, 2e-4))
    fsp = sample_chain(fs_tooth_pieces(FL), 2e-4)
    n_neg = 0
    for i in range(40):
        fl2 = LineString(rotate(beta[i], fsp) + p[i])
        if fl2.intersects(csl):
            n_neg += 1
            assert g[i] < 1e-7
        else:
            assert g[i] > 0 and abs(g[i] - fl2.distance(csl)) < 2e-7
    assert 0 < n_neg < 40


def test_two_circles_analytic():
    """A disc of radius 1 inside a circular hole of radius 2: gap = 2 − (|Δc| + 1), exactly."""
    from conjugate.geometry.curves import Arc
    hole = (Arc((0.0, 0.0), 2.0, math.pi, 0.0), Arc((0.0, 0.0), 2.0, 0.0, -math.pi))   # clockwise: free inside
    disc = (Arc((0.0, 0.0), 1.0, -math.pi / 2, math.pi / 2), Arc((0.0, 0.0), 1.0, math.pi / 2, 1.5 * math.pi))
    A, B = Chain.from_pieces(disc, "right"), Chain.from_pieces(hole, "right")
    d = np.array([0.0, 0.3, 0.999, 1.0 + 1e-7, 1.2])
    g = chain_gap(A, B, np.zeros(5), np.stack([d, np.zeros(5)], -1)).gap
    assert np.allclose(g, 1.0 - d, atol=1e-14)


def test_placement_reproduces_single_tooth_and_is_periodic():
    kin = Kinematics.from_case(CASE, "precise")
    x = np.radians(np.linspace(-80, 80, 33))
    mo = kin(x)
    ps = tooth_poses(ELL, 160, 162, np.zeros_like(x, dtype=int), mo.phi2)
    assert np.allclose(ps.phi1, x, atol=1e-13) and np.allclose(ps.beta, mo.beta, atol=1e-13)
    assert np.allclose(ps.p, mo.p, atol=1e-12) and np.all(ps.space == 0)
    # tooth k at φ2 == tooth 0 at φ2 + 2πk/zc, relative to its own space (away from the
    # half-pitch tie where the nearest space switches)
    for k in (1, 7, 40):
        a = tooth_poses(ELL, 160, 162, np.full(5, k), np.radians([0.5, 3, 11, 20, 35.0]))
        b = tooth_poses(ELL, 160, 162, np.zeros(5, int), np.radians([0.5, 3, 11, 20, 35.0]) + 2 * np.pi * k / 162)
        assert np.allclose(a.beta, b.beta, atol=1e-12) and np.allclose(a.p, b.p, atol=1e-11)
    # arc length beyond ±90° and its inverse
    phi1 = np.radians(np.linspace(-400, 400, 81))
    assert np.allclose(ELL.phi_of_arc_length(arc_length(ELL, phi1)), phi1, atol=1e-13)


def test_exact_conjugate_polyline_gives_zero_backlash(precise):
    """CS = the conjugate points themselves joined by straight segments (no fit), closed by the
    bottom circle's level: in both zones |backlash| ≤ the polyline's chord sag
    h_max²/(8·ρ_min) (h_max: largest point spacing, ρ_min = 0.2 mm: smallest curvature radius
    of the conjugate profile), about 4e-3 µm here; measured ≈ 7e-4 µm."""
    p, q, fr, ts, zones = precise
    Rb = ts.r_bottom
    right = [Line(tuple(a), tuple(b)) for a, b in zip(q[:-1], q[1:])]
    left = [Line((-b[0], b[1]), (-a[0], a[1])) for a, b in zip(q[:-1], q[1:])][::-1]
    top = (Line((-q[0, 0], q[0, 1]), (-q[0, 0], Rb)), Line((-q[0, 0], Rb), (q[0, 0], Rb)),
           Line((q[0, 0], Rb), tuple(q[0])))
    cs = Chain.from_pieces(tuple(left) + top + tuple(right), "right")
    kin = Kinematics.from_case(CASE, "precise")
    x = np.radians(np.concatenate([np.linspace(lo + 0.05, hi - 0.05, 15) for lo, hi in zones]))
    mo = kin(x)
    g = chain_gap(FS, cs, mo.beta, mo.p).gap * 1e3
    h = np.linalg.norm(np.diff(q, axis=0), axis=1).max()
    sag_um = h**2 / (8 * 0.2) * 1e3
    assert np.abs(g).max() <= sag_um, (np.abs(g).max(), sag_um)


def test_fitted_backlash_bounded_by_fit_residual_and_symmetric(precise):
    """Engaged pairs: |backlash| ≤ max fit deviation (+1e-3 µm); the four quarter-cycles
    (both sides × both major axes) give the same statistics (1e-9 µm)."""
    *_, fr, ts, zones = precise
    cs = Chain.from_pieces(ts.pieces, "right")
    bm = backlash_map(FS, cs, ELL, 160, 162, 1.0)
    stats = [statistics(bm.backlash_um[engaged_mask(bm.phi1_deg, zones, sd, ax)], 0.1)
             for ax in (0, 1) for sd in (1, -1)]
    for s in stats[1:]:
        for k in ("n_pairs", "n_contact", "n_interference"):
            assert s[k] == stats[0][k]
        for k in ("mean_um", "max_um", "min_um", "std_um"):
            assert abs(s[k] - stats[0][k]) < 1e-9
    assert stats[0]["max_um"] <= fr.max_um + 1e-3
    assert stats[0]["min_um"] >= -fr.max_um - 1e-3


def test_clearance_fit_keeps_clear_of_conjugate_points_and_tip_corner(precise):
    """The clearance fit cuts neither a conjugate point nor the FS tip-corner trace (which
    bounds the swept region beyond zone II's tip end); without the corner constraint the fitted
    convex arc cuts that trace (this is what the constraint is for)."""
    from conjugate.profile.build import build_profile, keep_out_points

    p, q, *_ = precise
    ko = keep_out_points(CASE, "precise", q)
    assert len(ko) > 100
    fr, _ = build_profile(CASE, "precise", q)
    assert fr.deviation_um.min() > -1e-6 and fr.fit.deviation(ko).min() * 1e3 > -1e-6
    plain = fit_flank(q, "clearance")
    assert plain.fit.deviation(ko).min() * 1e3 < -0.05


def test_precise_design_has_no_interference_under_its_own_kinematics(precise):
    """Engaged pairs of the precise design: overlap, if any, below 1 nm (the spacing of the
    constraint points), i.e. the design is interference-free to the resolution of its input."""
    p, q, fr, ts, zones = precise
    cs = Chain.from_pieces(ts.pieces, "right")
    kin = Kinematics.from_case(CASE, "precise")
    x = np.radians(np.concatenate([np.linspace(lo, hi, 400) for lo, hi in zones]))
    mo = kin(x)
    g = chain_gap(FS, cs, mo.beta, mo.p).gap * 1e3
    assert g.min() > -1e-3 and g.max() <= fr.max_um + 1e-3
