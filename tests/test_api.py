"""The Python API (pipeline.api, casefile.with_overrides) and the example script that uses it."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from casefile import CaseError, load_case, with_overrides

ROOT = Path(__file__).resolve().parent.parent


def test_example_script_runs(tmp_path):
    """examples/w0_from_python.py as a user runs it; its w0* = 1 row is dca160's precise design, whose
    zones with the tip round in every stage are [3.0290, 10.9253] ∪ [16.0814, 44.6763] (README)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, str(ROOT / "examples" / "w0_from_python.py"), str(tmp_path)],
                       capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert lines[1].split()[:3] == ["1.000", "[3.029,", "10.925]"], p.stdout
    assert lines[2].startswith(" 1.005"), p.stdout
    for name in ("example_w0_1", "example_w0_1p005"):
        d = tmp_path / name
        assert (d / "case.toml").is_file()
        assert {f.name for f in (d / "precise").iterdir()} >= {"conjugate.json", "cs_profile.json", "backlash.json"}
        assert not (d / "approximate").exists()     # conjugate.methods = ["precise"]


def test_run_returns_the_stage_summaries(tmp_path):
    from pipeline import api

    case = with_overrides(load_case(ROOT / "cases" / "dca160.toml"), {"conjugate.methods": ["precise"]})
    r = api.run(case, stages=["conjugate"], out=tmp_path)
    assert list(r.seconds) == ["conjugate"] and r.root == tmp_path / "dca160"
    zones = [z["phi1_deg"] for z in r.summaries["conjugate"]["precise"]["zones"] if z["flank"] == "right"]
    assert zones[0] == pytest.approx([3.0290, 10.9253], abs=1e-4)
    # the case file written for the stages is the case itself
    assert load_case(r.root / "case.toml").gear == case.gear


def test_run_refuses_a_bad_case_before_any_stage(tmp_path):
    from pipeline import api

    bad = tmp_path / "bad.toml"
    bad.write_text((ROOT / "cases" / "dca160.toml").read_text().replace("zc = 162", "zc = 161"))
    with pytest.raises(CaseError, match="'gear.zc' = 161"):
        api.run(bad, out=tmp_path / "res")
    assert not (tmp_path / "res").exists()


def test_a_failing_stage_raises_with_its_message(tmp_path):
    from pipeline import api
    from pipeline.run.stages import StageFailed

    case = with_overrides(load_case(ROOT / "cases" / "dca160.toml"),
                          {"dca.rho_a": 1e6, "conjugate.methods": ["precise"]})
    with pytest.raises(StageFailed, match="no usable conjugate") as ei:
        api.run(case, stages=["profile"], out=tmp_path)
    assert ei.value.stage == "conjugate" and ei.value.code == 2
    assert not (tmp_path / "dca160").exists()       # nothing was written: nothing is left behind


def test_a_stage_run_after_a_failed_one_names_the_stage_to_run(tmp_path):
    """The conjugate stage fails (no usable conjugate); the profile stage run next says to run the
    conjugate stage, instead of a FileNotFoundError."""
    from pipeline.run import stages
    from casefile.write import to_toml

    case = with_overrides(load_case(ROOT / "cases" / "dca160.toml"),
                          {"dca.rho_a": 1e6, "conjugate.methods": ["precise"]})
    path = tmp_path / "case.toml"
    path.write_text(to_toml(case))
    conj, prof = stages.select(["profile"])
    with pytest.raises(stages.StageFailed, match="no usable conjugate"):
        stages.run_stage(conj, path, tmp_path / "res")
    with pytest.raises(stages.StageNotReady) as ei:
        stages.run_stage(prof, path, tmp_path / "res")
    assert ei.value.run == ["conjugate"] and "conjugate.json is missing" in str(ei.value)


def test_a_refused_run_leaves_nothing_behind(tmp_path):
    """A case object that breaks a rule (built with dataclasses.replace, so never checked), or an
    unknown stage, is refused before anything is written: no out/<name>/case.toml, and an earlier
    run's case.toml is left as it was."""
    import dataclasses

    from pipeline import api

    good = load_case(ROOT / "cases" / "dca160.toml")
    bad = dataclasses.replace(good, gear=dataclasses.replace(good.gear, zc=161))
    with pytest.raises(CaseError, match="'gear.zc' = 161"):
        api.run(bad, stages=["conjugate"], out=tmp_path / "res")
    assert not (tmp_path / "res").exists()
    with pytest.raises(ValueError, match="unknown stage"):
        api.run(good, stages=["conjugat"], out=tmp_path / "res")
    assert not (tmp_path / "res").exists()
    earlier = tmp_path / "res" / "dca160" / "case.toml"
    earlier.parent.mkdir(parents=True)
    earlier.write_text("# an earlier run's case\n")
    with pytest.raises(CaseError):
        api.run(bad, out=tmp_path / "res")
    assert earlier.read_text() == "# an earlier run's case\n"


def test_a_case_file_kept_anywhere_runs_from_python(tmp_path):
    """api.run on a path outside the repository: the results go to out/<its name>/ (no case.toml
    is written for a file: the stages read the file itself)."""
    from pipeline import api

    src = (ROOT / "cases" / "dca160.toml").read_text().replace('name = "dca160"', 'name = "far_gear"')
    gear = tmp_path / "elsewhere" / "gear.toml"
    gear.parent.mkdir()
    gear.write_text(src + '\n[conjugate]\nmethods = ["precise"]\n')
    r = api.run(gear, stages=["conjugate"], out=tmp_path / "res")
    assert r.root == tmp_path / "res" / "far_gear" and (r.root / "precise" / "conjugate.json").is_file()
    assert not (r.root / "case.toml").exists()


def test_summary_without_results_says_what_to_run(tmp_path, capsys):
    """pipeline.report.summary (the end of make case=…) run before the comparison exists: exit 2, naming it."""
    from pipeline.report.summary import main

    assert main([str(ROOT / "cases" / "dca160.toml"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "comparison.json is missing: the 'compare' stage writes it" in err and "(make case=dca160)" in err, err
