"""The comparison's answers to the paper's three claims (pipeline/report/compare.py, pipeline/report/metrics.py),
on hand-made summaries with known answers."""
import math

from pipeline.report.compare import claims
from pipeline.report.metrics import main_teeth, main_teeth_metrics


def _detail(forces, peaks, root):
    pairs = {str(k): {"force_N": f, "peak_pressure_MPa": p} for k, f, p in zip(range(len(forces)), forces, peaks)}
    return {"contact_pairs": {"pairs": pairs},
            "body_stresses": {"recovery": {"reported": "spr"},
                              "spr": {"root_fillet_max_principal_per_loaded_tooth_MPa":
                                      {str(k): r for k, r in enumerate(root)}}}}


def test_main_teeth_carry_80_percent():
    pairs = {"3": {"force_N": 50.0}, "4": {"force_N": 30.0}, "5": {"force_N": 15.0}, "6": {"force_N": 5.0}}
    assert main_teeth(pairs) == ["3", "4"]                 # 50 + 30 = 80 %: the share is reached
    pairs["4"]["force_N"] = 29.0
    assert main_teeth(pairs) == ["3", "4", "5"]            # 79/99 < 80 %: one more pair


def test_main_teeth_metrics():
    m = main_teeth_metrics(_detail([40.0, 40.0, 20.0], [1000.0, 2000.0, 500.0], [300.0, 320.0, 100.0]))
    assert m["main_teeth_n"] == 2
    assert m["main_root_s1_mean_mpa"] == 310.0
    assert math.isclose(m["main_peak_pressure_cv"], 500.0 / 1500.0)


def test_claim_verdicts():
    a = {"load_fs_body_vm_max_mpa": 500.0, "main_root_s1_mean_mpa": 320.0, "main_peak_pressure_cv": 0.4,
         "loaded_pairs": 5}
    p = {"load_fs_body_vm_max_mpa": 300.0, "main_root_s1_mean_mpa": 308.0, "main_peak_pressure_cv": 0.2,
         "loaded_pairs": 7}
    c = claims({"approximate": a, "precise": p})
    assert [x["verdict"] for x in c] == ["agrees", "agrees", "agrees"]
    p2 = dict(p, load_fs_body_vm_max_mpa=450.0, main_root_s1_mean_mpa=330.0, main_peak_pressure_cv=0.5)
    c2 = claims({"approximate": a, "precise": p2})
    assert [x["verdict"] for x in c2] == ["direction only", "disagrees", "disagrees"]
    assert claims({"approximate": {}, "precise": p})[0]["verdict"] == "not computed"
    assert c[2]["loaded_pairs"] == {"approximate": 5, "precise": 7}
