"""Regression: a coarse-mesh dca160 run reproduces the golden metrics within the stated policy.

``make test`` reruns the coarse case up to the mesh stage and compares every metric of those
stages; the FEA stress summaries of the same golden file are compared when ``FEM_GEAR_TEST=1``
(the coarse gear FEA takes ~15 min on two cores: too slow for every CI run, see README).
"""
import json
import os

import pytest

from pipeline.metrics import FEA_KEYS
from pipeline.regress import GOLDEN, differences, run_coarse, tolerance


def test_tolerance_policy_flags_real_changes():
    g = {"precise": {"design": "precise", "load_fs_vm_max_mpa": 100.0, "loaded_pairs": 7,
                     "zone1_end_deg": 10.9253, "backlash_mean_um": 0.072}}
    same = json.loads(json.dumps(g))
    same["precise"]["load_fs_vm_max_mpa"] = 100.2           # 0.2 % < 0.5 %
    assert differences(g, same) == []
    moved = json.loads(json.dumps(g))
    moved["precise"]["load_fs_vm_max_mpa"] = 101.0          # 1 % > 0.5 %
    moved["precise"]["loaded_pairs"] = 8                    # counts are exact
    moved["precise"]["zone1_end_deg"] = 10.9254            # 1e-5 relative > 1e-6
    assert len(differences(g, moved)) == 3
    assert tolerance("loaded_pairs") == ("exact", 0.0)


def _golden():
    assert GOLDEN.is_file(), "run `make regress-update` to create the golden file"
    return json.loads(GOLDEN.read_text())["designs"]


def test_coarse_dca160_geometry_stages_match_golden(tmp_path):
    golden = {d: {k: v for k, v in m.items() if k not in FEA_KEYS} for d, m in _golden().items()}
    new = run_coarse(tmp_path, with_fea=False)
    diff = differences(golden, new)
    assert not diff, "\n".join(diff)


@pytest.mark.slow
@pytest.mark.skipif(os.environ.get("FEM_GEAR_TEST") != "1", reason="coarse gear FEA ~15 min; FEM_GEAR_TEST=1")
def test_coarse_dca160_stress_summary_matches_golden(tmp_path):
    golden = _golden()
    assert any(k in golden["precise"] for k in FEA_KEYS)
    diff = differences(golden, run_coarse(tmp_path, with_fea=True))
    assert not diff, "\n".join(diff)
