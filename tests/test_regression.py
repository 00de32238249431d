"""Regression: a coarse-mesh dca160 run reproduces the golden metrics within the stated policy.

``make test`` reruns the coarse case through every stage, the contact FEA of both designs included
(about 3 min on the two cores, the designs in parallel), and compares every metric of the golden
file: geometry, backlash, mesh statistics and the stress summaries. ``FEM_SKIP_FEA_REGRESSION=1``
stops after the mesh stage (a quick local run; CI never sets it).
"""
import json
import os

import pytest

from pipeline.report.metrics import FEA_KEYS
from pipeline.qa.regress import GOLDEN, differences, run_coarse, tolerance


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


def test_coarse_dca160_matches_golden(tmp_path):
    """Every stage of the coarse case, both designs, against the golden metrics."""
    golden = _golden()
    with_fea = os.environ.get("FEM_SKIP_FEA_REGRESSION") != "1"
    assert all(k in golden["precise"] for k in FEA_KEYS), "golden file lacks FEA metrics: make regress-update"
    if not with_fea:
        golden = {d: {k: v for k, v in m.items() if k not in FEA_KEYS} for d, m in golden.items()}
    new = run_coarse(tmp_path, with_fea=with_fea)
    diff = differences(golden, new)
    assert not diff, "\n".join(diff)
    if with_fea:  # the solver's stated bounds (not implied by a small residual), both designs
        for d in ("precise", "approximate"):
            assert new[d]["max_penetration_um"] <= 0.05
            (f,) = (tmp_path / "results").glob(f"*/{d}/fea/summary.json")
            for step in ("assembly", "load"):   # the flanks' pressure-error bound, fea.pressure_rtol
                assert json.loads(f.read_text())["steps"][step]["metrics"]["flank_pressure_error"] <= 0.01
        _a_state_that_does_not_converge_ends_in_failed_json(tmp_path)
    else:   # the stages before the FEA were compared: say that the FEA part was not
        pytest.skip("FEA part of the regression skipped (FEM_SKIP_FEA_REGRESSION=1); the conjugate, profile, "
                    "backlash and mesh metrics matched the golden file")


def _a_state_that_does_not_converge_ends_in_failed_json(tmp_path):
    """The same coarse case allowed 2 Newton iterations and no cut-back (the nonlinear assembly
    needs 7–10 on its first increment): the FEA CLI exits 3, ``failed.json`` holds the residual
    history, and the summary of the converged run above is removed (no summary that looks like a
    result). Run on the regression's mesh, so it costs one FEA setup."""
    import subprocess
    import sys

    import tomli_w

    from pipeline.qa.regress import ROOT, coarse_case_raw

    raw = coarse_case_raw()
    raw.setdefault("advanced", {}).setdefault("fea", {}).update({"newton_max_iter": 2, "max_cutbacks": 0})
    case_file = tmp_path / "dca160_coarse_2it.toml"
    case_file.write_text(tomli_w.dumps(raw))
    fea = next((tmp_path / "results").glob("*/precise/fea"))
    assert (fea / "summary.json").is_file()
    p = subprocess.run([sys.executable, "-m", "fem", str(case_file), "--out", str(tmp_path / "results"),
                        "--method", "precise", "--no-pictures"], cwd=ROOT, capture_output=True, text=True,
                       env={**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"})
    assert p.returncode == 3, p.stdout[-2000:] + p.stderr[-2000:]
    failed = json.loads((fea / "failed.json").read_text())
    assert failed["step"] == "assembly" and failed["history"] and failed["history"][-1]["residuals"]
    assert not (fea / "summary.json").exists()

