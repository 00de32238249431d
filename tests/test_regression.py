"""Regression: a coarse-mesh dca160 run reproduces the golden metrics within the stated policy."""
import json

import pytest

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


@pytest.mark.slow
def test_coarse_dca160_matches_golden(tmp_path):
    assert GOLDEN.is_file(), "run `make regress-update` to create the golden file"
    golden = json.loads(GOLDEN.read_text())["designs"]
    new = run_coarse(tmp_path)
    diff = differences(golden, new)
    assert not diff, "\n".join(diff)
