"""CS tooth space (conjugate/profile/toothspace.py): exact G1 chain, clearances, JSON round trip."""
import math

import numpy as np
import pytest

from casefile import load_case
from conjugate.profile.arcfit import FlankFit
from conjugate.geometry.curves import Arc
from conjugate.geometry.dca import DCAFlank
from conjugate.profile.toothspace import CSToothSpace, _tip_end_margin, _tip_end_margins

CASE = load_case("cases/dca160.toml")
# a flank like the fitted ones (results of the precise design, rounded)
FIT = FlankFit(0.2907, 25.7960, -1.3703, 0.0467, 0.7474, 0.3913)
FIT_REACH = FlankFit(0.2907, 25.7960, -1.3703, 0.0467, 0.7474, 1.2)   # convex arc reaching the c_tip circle


@pytest.mark.parametrize("fit", [FIT, FIT_REACH])
def test_chain_is_exactly_g1_and_spans_one_pitch(fit):
    ts = CSToothSpace.from_case(CASE, fit, "precise")
    gap, kink = ts.g1_defect()
    assert gap < 1e-12 and kink < 1e-9
    a0 = math.atan2(ts.pieces[0].p0[0], ts.pieces[0].p0[1])
    a1 = math.atan2(ts.pieces[-1].p1[0], ts.pieces[-1].p1[1])
    assert abs(a0 + math.pi / CASE.gear.zc) < 1e-9 and abs(a1 - math.pi / CASE.gear.zc) < 1e-9
    # mirror symmetric
    s = ts.sample(0.002)
    assert np.allclose(s["x2"], -s["x2"][::-1], atol=1e-12) and np.allclose(s["y2"], s["y2"][::-1], atol=1e-12)


def test_clearances():
    fl = DCAFlank.from_case(CASE)
    ts = CSToothSpace.from_case(CASE, FIT_REACH)
    assert abs(ts.r_bottom - (CASE.a + fl.y_tip) - CASE.cs_profile.c_tip) < 1e-12
    assert abs(ts.r_tip - (CASE.a + fl.y_root) - CASE.cs_profile.c_tip) < 1e-12
    assert "right_tip" in ts.names
    # short convex arc that cannot reach the c_tip circle: fully rounded tip, more clearance
    ts2 = CSToothSpace.from_case(CASE, FIT)
    assert ts2.r_tip > CASE.a + fl.y_root + CASE.cs_profile.c_tip
    assert "right_tip" not in ts2.names


def test_fillets_tangent_with_given_radius():
    """Each fillet has the case's radius and is tangent to its circle (its centre at r_bottom − ρ from
    the gear centre, inside the bottom circle; at r_tip + ρ, outside the tip circle) and to its flank
    arc (centre distance = the radii's difference or sum); the chain's G1 test covers the joins."""
    ts = CSToothSpace.from_case(CASE, FIT_REACH)
    rho = CASE.cs_profile.fillet
    for name, circle, flank in (("right_bottom_fillet", ts.r_bottom - rho, "right_concave"),
                                ("right_tip_fillet", ts.r_tip + rho, "right_convex")):
        pc = ts.pieces[ts.names.index(name)]
        assert isinstance(pc, Arc) and abs(pc.radius - rho) < 1e-15
        assert abs(math.hypot(*pc.center) - circle) < 1e-12, name
        fa = ts.pieces[ts.names.index(flank)]
        dc = math.dist(pc.center, fa.center)
        assert min(abs(dc - abs(fa.radius - rho)), abs(dc - (fa.radius + rho))) < 1e-12, name


def test_json_round_trip(tmp_path):
    import json
    ts = CSToothSpace.from_case(CASE, FIT_REACH, "precise")
    p = tmp_path / "cs_profile.json"
    p.write_text(json.dumps({"tooth_space": ts.to_json()}))
    back = CSToothSpace.from_json(p)
    assert back == ts and back.pieces == ts.pieces
    d = ts.to_json()
    i = next(i for i, pc in enumerate(d["pieces"]) if pc["type"] == "arc" and "concave" in pc["name"])
    d["pieces"][i]["radius"] += 1e-9
    with pytest.raises(ValueError):
        CSToothSpace.from_dict(d)


def test_bad_fillet_rejected():
    with pytest.raises(ValueError, match="fillet"):
        CSToothSpace(FIT, 162, 26.02, 25.35, 0.5)


# ---------------------------------------------------------------------------- case keys of this stage
@pytest.mark.parametrize("section,key,value,rule", [
    ("cs_profile", "fit", "spline", "'clearance'"),
    ("cs_profile", "c_tip", -0.01, "> 0"),
    ("cs_profile", "fillet", 0.0, "> 0"),
    ("backlash", "step_deg", 0.0, "(0, 10]"),
    ("backlash", "contact_tol_um", -1.0, "> 0"),
    ("backlash", "interference_tol_um", 0.5, "[0, 0.1]"),
])
def test_stage_case_keys_validated(section, key, value, rule):
    import tomllib

    from casefile import CaseError, load_case_dict

    raw = tomllib.loads(open("cases/dca160.toml").read())
    raw.setdefault(section, {})[key] = value
    with pytest.raises(CaseError) as ei:
        load_case_dict(raw, source="bad.toml")
    assert ei.value.key == f"{section}.{key}" and rule in str(ei.value)


def test_resolved_defaults():
    assert CASE.cs_profile.c_tip == pytest.approx(0.05 * CASE.gear.m)
    assert CASE.cs_profile.fit == "clearance" and CASE.backlash.step_deg == 0.25


def test_dxf_round_trip(tmp_path):
    """The DXF holds every piece as a true ARC / LINE whose end points are the pieces' (1e-9 mm)."""
    import ezdxf

    from conjugate.backlash.cycle import fs_tooth_pieces
    from conjugate.stages.dxf import write_dxf

    ts = CSToothSpace.from_case(CASE, FIT_REACH, "precise")
    path = write_dxf(CASE, ts, tmp_path / "p.dxf")
    msp = ezdxf.readfile(path).modelspace()
    ends = {"CS_TOOTH_SPACE": [], "FS_TOOTH": []}
    for e in msp:
        a, b = (e.start_point, e.end_point) if e.dxftype() == "ARC" else (e.dxf.start, e.dxf.end)
        ends[e.dxf.layer].append(sorted([(round(a.x, 9), round(a.y, 9)), (round(b.x, 9), round(b.y, 9))]))
    want_cs = [sorted([tuple(np.round(pc.p0, 9)), tuple(np.round(pc.p1, 9))]) for pc in ts.pieces]
    fs = fs_tooth_pieces(DCAFlank.from_case(CASE))
    want_fs = [sorted([(round(pc.p0[0], 9), round(pc.p0[1] + CASE.a, 9)), (round(pc.p1[0], 9), round(pc.p1[1] + CASE.a, 9))])
               for pc in fs]
    for got, want in ((ends["CS_TOOTH_SPACE"], want_cs), (ends["FS_TOOTH"], want_fs)):
        assert len(got) == len(want)
        for w in want:
            assert any(np.allclose(np.array(g, float), np.array(w, float), atol=2e-9) for g in got)


@pytest.mark.parametrize("fit", [FIT, FIT_REACH])
def test_vectorised_tip_margins_equal_the_scalar_construction(fit):
    """The tip-circle scan's vectorised margins (two-circle intersection) against the scalar one
    (conjugate.geometry.plane.fillet_between, a different construction) on the scan's own 4000 radii: the
    same existence (−inf where no fillet fits), the same sign, values to 1e-12 rad."""
    f = CASE.cs_profile.fillet
    R = float(np.linalg.norm(fit.Cv)) - fit.rho_v + np.linspace(0.0, 2 * fit.rho_v, 4001)[1:]
    a = np.array([_tip_end_margin(fit, CASE.gear.zc, r, f) for r in R])
    b = _tip_end_margins(fit, CASE.gear.zc, R, f)
    fin = np.isfinite(a)
    assert np.array_equal(fin, np.isfinite(b)) and fin.any() and (~fin).any()
    assert np.array_equal(a > 0, b > 0) and (a > 0).any()
    assert np.abs(a[fin] - b[fin]).max() < 1e-12


# ---------------------------------------------------------------- tip rules, shortest piece, refusals
def _check_chain(ts, case=CASE):
    """G1, one pitch, every piece at least MIN_PIECE_M·m, tip clearance at least c_tip."""
    from conjugate.profile.toothspace import MIN_PIECE_M

    gap, kink = ts.g1_defect()
    assert gap < 1e-12 and kink < 1e-9, (ts.tip_rule, gap, kink)
    a1 = math.atan2(ts.pieces[-1].p1[0], ts.pieces[-1].p1[1])
    assert abs(a1 - math.pi / case.gear.zc) < 1e-9
    assert min(p.length for p in ts.pieces) >= MIN_PIECE_M * case.gear.m
    fl = DCAFlank.from_case(case)
    assert ts.r_tip >= case.a + fl.y_root + case.cs_profile.c_tip - 1e-12


def _rho_where(f, lo: float, hi: float) -> float:
    """The convex radius in [lo, hi] where f(ρv) changes sign (bisection)."""
    import dataclasses

    flo = f(dataclasses.replace(FIT, rho_v=lo))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if (f(dataclasses.replace(FIT, rho_v=mid)) > 0) == (flo > 0):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def test_tip_rules_and_their_transitions_leave_no_short_piece():
    """The four tip rules on dca160's gear as the convex radius grows: tangent (the convex circle stays
    outside the c_tip circle, its innermost point inside the tooth: no tip fillet), fully rounded, c_tip;
    and next to each transition, where the rule's fillet or tip arc would be shorter than
    MIN_PIECE_M·m (the old construction left 1e-7…3e-17 mm pieces there), the raised tip circle: every
    chain G1, one pitch, no piece below the limit."""
    import dataclasses

    from conjugate.profile.toothspace import MIN_PIECE_M, innermost_point

    fl = DCAFlank.from_case(CASE)
    zc, f, mp = CASE.gear.zc, CASE.cs_profile.fillet, MIN_PIECE_M * CASE.gear.m
    r_nom = CASE.a + fl.y_root + CASE.cs_profile.c_tip
    for rv, rule in ((0.2, "tangent"), (0.3913, "fully_rounded"), (1.2, "c_tip")):
        ts = CSToothSpace.from_case(CASE, dataclasses.replace(FIT, rho_v=rv))
        assert ts.tip_rule == rule, (rv, ts.tip_rule)
        _check_chain(ts)
    ts = CSToothSpace.from_case(CASE, dataclasses.replace(FIT, rho_v=0.2))
    assert "right_tip_fillet" not in ts.names and abs(ts.r_tip - np.hypot(*innermost_point(ts.fit))) < 1e-12
    # tangent ↔ fully rounded: the innermost point on the tooth middle
    mid = math.pi / 2 - math.pi / zc
    rv_t = _rho_where(lambda ft: math.atan2(*innermost_point(ft)[::-1]) - mid, 0.2, 0.3)
    # fully rounded ↔ c_tip: the fillet to the c_tip circle ends on the middle
    rv_c = _rho_where(lambda ft: _tip_end_margin(ft, zc, r_nom, f), 0.8, 1.2)
    seen = set()
    for rv in (rv_t * (1 - 1e-7), rv_t * (1 + 1e-7), rv_c * (1 - 1e-7), rv_c * (1 + 1e-7)):
        ts = CSToothSpace.from_case(CASE, dataclasses.replace(FIT, rho_v=rv))
        _check_chain(ts)
        seen.add(ts.tip_rule)
    assert "raised" in seen, seen
    assert all(p.length >= mp for p in ts.pieces)


def test_tooth_space_refusals_name_the_key_and_a_value_that_works():
    """"no CS tip circle fits" has three causes; each refusal names its [cs_profile] key, and the value
    it suggests builds (it is rounded towards working): a fillet too large for the fitted radii, a c_tip
    whose tip and bottom circles leave no tooth, an offset that thins the tooth away."""
    import dataclasses

    from casefile import CaseError

    def with_cs(**kw):
        return dataclasses.replace(CASE, cs_profile=dataclasses.replace(CASE.cs_profile, **kw))

    for kw, key in (({"fillet": 0.38}, "fillet"), ({"fillet": 0.5}, "fillet"), ({"c_tip": 0.3}, "c_tip"),
                    ({"offset": 0.2}, "offset")):
        case = with_cs(**kw)
        fit = FIT.offset(kw["offset"]) if "offset" in kw else FIT
        with pytest.raises(CaseError) as e:
            CSToothSpace.from_case(case, fit)
        assert e.value.key == f"cs_profile.{key}", (kw, str(e.value))
        v = float(str(e.value).rstrip(" mm").split()[-1])
        assert v < kw[key]
        ok = with_cs(**{**kw, key: v})
        CSToothSpace.from_case(ok, FIT.offset(v) if key == "offset" else fit)   # the suggestion builds
