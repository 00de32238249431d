"""CS tooth space (conjugate/toothspace.py): exact G1 chain, clearances, JSON round trip."""
import math

import numpy as np
import pytest

from casefile import load_case
from conjugate.arcfit import FlankFit
from conjugate.curves import Arc
from conjugate.dca import DCAFlank
from conjugate.toothspace import CSToothSpace, _tip_end_margin, _tip_end_margins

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
    ts = CSToothSpace.from_case(CASE, FIT_REACH)
    for name in ("right_bottom_fillet", "right_tip_fillet"):
        pc = ts.pieces[ts.names.index(name)]
        assert isinstance(pc, Arc) and abs(pc.radius - CASE.cs_profile.fillet) < 1e-15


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

    from conjugate.backlash import fs_tooth_pieces
    from conjugate.dxf import write_dxf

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
    (conjugate.plane.fillet_between, a different construction) on the scan's own 4000 radii: the
    same existence (−inf where no fillet fits), the same sign, values to 1e-12 rad."""
    f = CASE.cs_profile.fillet
    R = float(np.linalg.norm(fit.Cv)) - fit.rho_v + np.linspace(0.0, 2 * fit.rho_v, 4001)[1:]
    a = np.array([_tip_end_margin(fit, CASE.gear.zc, r, f) for r in R])
    b = _tip_end_margins(fit, CASE.gear.zc, R, f)
    fin = np.isfinite(a)
    assert np.array_equal(fin, np.isfinite(b)) and fin.any() and (~fin).any()
    assert np.array_equal(a > 0, b > 0) and (a > 0).any()
    assert np.abs(a[fin] - b[fin]).max() < 1e-12
