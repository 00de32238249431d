"""The stage graph (pipeline/run/stages.py) and the Makefile rules generated from it."""
import shutil
import subprocess
from pathlib import Path

import pytest

from pipeline.run import stages
ROOT = Path(__file__).resolve().parent.parent


def test_each_stage_depends_on_what_its_command_imports():
    """Every stage lists its own entry module; the import scan follows lazy imports too
    (conjugate/__main__.py imports the solver inside main). The FEA reads the mesh stage's files
    (teeth.json carries the tip points), not its code: it depends on meshing through the mesh stamp."""
    fea = stages.sources("fem")
    assert "fem/__main__.py" in fea and "fem/gear_model.py" in fea
    assert not any(f.startswith("meshing/") for f in fea)
    assert any(f.startswith("meshing/") for f in stages.sources("meshing"))
    conj = stages.sources("conjugate")
    assert "conjugate/envelope/solver.py" in conj and "casefile/load.py" in conj
    assert not any(f.startswith(("meshing/", "fem/")) for f in conj)
    for st in stages.STAGES:
        entry = st.module.replace(".", "/")
        assert any(f in (entry + ".py", entry + "/__main__.py") for f in stages.sources(st.module)), st.name


def test_generated_rules_follow_the_graph():
    mk = stages.makefile()
    for st in stages.STAGES:
        assert f"$(RES)/{st.name}.stamp: " + " ".join(f"$(RES)/{n}.stamp" for n in st.needs) in mk
    assert "$(RES)/fea.stamp: $(RES)/mesh.stamp " in mk
    # the FEA runs the case's own designs, one process each
    assert "$(PY) -m casefile methods $(CASEFILE)" in mk and "--method $$m &" in mk


@pytest.mark.skipif(shutil.which("make") is None, reason="no make")
def test_make_dry_run_runs_the_stages_in_order(tmp_path):
    """``make -n`` (nothing runs; make only regenerates .stages.mk) lists the stage commands in order."""
    p = subprocess.run(["make", "-n", "-C", str(ROOT), "case=dca160", f"RES={tmp_path}/dca160"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    order = [line.split(" -m ")[1].split()[0] for line in p.stdout.splitlines()
             if " -m " in line and "--out results" in line]
    assert order == ["conjugate", "conjugate.stages.profile", "conjugate.stages.backlash", "meshing", "fem",
                     "pipeline.report.compare", "pipeline.report.summary"], p.stdout


@pytest.mark.skipif(shutil.which("make") is None, reason="no make")
def test_the_generated_stage_rules_are_current():
    """What pipeline/run/stages.py's docstring and the rules' header promise: the Makefile's .stages.mk
    is what ``python -m pipeline.run.stages makefile`` prints now (make regenerates it before reading
    it), and its own prerequisites cover every source file of every stage, so that editing any of
    them (a new subpackage included) regenerates the rules."""
    import fnmatch
    import re

    p = subprocess.run(["make", "-n", "-C", str(ROOT), "show"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert (ROOT / ".stages.mk").read_text() == stages.makefile()
    mk = (ROOT / "Makefile").read_text()
    (deps,) = re.findall(r"^\$\(STAGES_MK\): \$\(wildcard ([^)]*)\)", mk, re.M)
    patterns = deps.split()
    every = {f for st in (*stages.STAGES, stages.COMPARE) for f in stages.sources(st.module)}
    every |= set(stages.sources("pipeline.run.stages"))
    uncovered = sorted(f for f in every if not any(fnmatch.fnmatch(f, pat) and f.count("/") == pat.count("/")
                                                   for pat in patterns))
    assert not uncovered, f"sources the .stages.mk rule does not depend on: {uncovered}"


def test_case_geometry_does_not_import_the_case_loader():
    """The loader checks a case with the tooth and cam geometry (conjugate.geometry.dca, .manufacture,
    .neutral); those modules import nothing of casefile, so the dependency runs one way."""
    for m in ("conjugate.geometry.dca", "conjugate.geometry.manufacture", "conjugate.geometry.neutral", "conjugate.geometry.plane"):
        assert not any(f.startswith("casefile/") for f in stages.sources(m)), m


def test_imports_flow_one_way():
    """Data flow case → conjugate → meshing → fem → pipeline: no module imports a later package,
    except the case checks, which use the tooth and cam geometry (imports no casefile module, above)."""
    order = {p: i for i, p in enumerate(stages.PACKAGES)}
    allowed = {("casefile", "conjugate.geometry.dca"), ("casefile", "conjugate.geometry.manufacture"),
               ("casefile", "conjugate.geometry.neutral")}
    upward = []
    for f in sorted(ROOT.glob("*/*.py")):
        pkg = f.parts[-2]
        if pkg not in order:
            continue
        name = pkg if f.stem == "__init__" else f"{pkg}.{f.stem}"
        for m in stages._imports(f, name):
            if order[m.split(".")[0]] > order[pkg] and (pkg, m) not in allowed:
                upward.append(f"{f.relative_to(ROOT)} -> {m}")
    assert not upward, upward


def test_an_isolated_stage_writes_what_the_in_process_one_writes(tmp_path):
    """``run_stage(..., isolated=True)`` (the study's FEA runs so) runs the stage's command line in
    a child process: the same output files with the same numbers as the in-process run; a failing
    child raises StageFailed with the child's own message."""
    import json

    case = ROOT / "cases" / "dca160.toml"
    st = stages.select(["conjugate"])[0]
    stages.run_stage(st, case, tmp_path / "inproc")
    stages.run_stage(st, case, tmp_path / "child", isolated=True)
    for m in ("precise", "approximate"):
        a = json.loads((tmp_path / "inproc" / "dca160" / m / "conjugate.json").read_text())
        b = json.loads((tmp_path / "child" / "dca160" / m / "conjugate.json").read_text())
        assert a.get("zones") == b.get("zones") and a.get("zones") is not None
    bad = tmp_path / "bad.toml"
    bad.write_text(case.read_text().replace("\nzf = 160", "\nzf = -3", 1))
    with pytest.raises(stages.StageFailed) as exc:
        stages.run_stage(st, bad, tmp_path / "bad", isolated=True)
    assert "zf" in str(exc.value) and not (tmp_path / "bad" / "dca160").exists()


def _case_file(tmp_path, **overrides):
    from casefile import load_case, with_overrides
    from casefile.write import to_toml

    c = with_overrides(load_case(ROOT / "cases" / "dca160.toml"), {"conjugate.methods": ["precise"], **overrides})
    p = tmp_path / f"case{len(list(tmp_path.glob('case*.toml')))}.toml"
    p.write_text(to_toml(c))
    return p, c


def _fake_outputs(out, case, stage, case_hash):
    """The files a stage writes, its JSON carrying ``case_hash`` (nothing computed)."""
    import json

    st = next(s for s in stages.STAGES if s.name == stage)
    for m in case.conjugate.methods:
        for f in st.outputs:
            p = out / case.name / m / f
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text(json.dumps({"provenance": {"case_hash": case_hash}}) if f.endswith(".json") else "x")


def test_a_stage_whose_input_is_missing_names_the_stages_to_run(tmp_path):
    """Instead of a FileNotFoundError from inside the stage: which stages to run, in order."""
    from casefile import case_hash

    path, case = _case_file(tmp_path)
    out = tmp_path / "res"
    by = {s.name: s for s in stages.STAGES}
    with pytest.raises(stages.StageNotReady) as ei:
        stages.run_stage(by["backlash"], path, out)
    assert ei.value.run == ["conjugate", "profile"] and ei.value.stage == "backlash"
    msg = str(ei.value)
    assert "cs_profile.json is missing: the 'profile' stage writes it" in msg, msg
    assert "run 'conjugate', then 'profile' first (make profile case=NAME runs them" in msg, msg
    assert isinstance(ei.value, stages.StageFailed)            # callers that catch StageFailed see it
    _fake_outputs(out, case, "conjugate", case_hash(case))
    with pytest.raises(stages.StageNotReady) as ei:
        stages.run_stage(by["backlash"], path, out)
    assert ei.value.run == ["profile"] and ei.value.path.name == "cs_profile.json"
    with pytest.raises(stages.StageNotReady) as ei:         # the FEA: mesh, after profile
        stages.run_stage(by["fea"], path, out, isolated=True)
    assert ei.value.run == ["profile", "mesh"]


def test_a_stage_after_one_that_failed_for_a_changed_case_is_refused(tmp_path):
    """Inputs written for another case (the earlier stage failed, or was not rerun, after the case
    changed) are not read: the message says so and names the stage to run again."""
    from casefile import case_hash

    path, case = _case_file(tmp_path)
    out = tmp_path / "res"
    _fake_outputs(out, case, "conjugate", "0123456789abcdef")
    with pytest.raises(stages.StageNotReady) as ei:
        stages.run_stage(stages.select(["profile"])[-1], path, out)
    assert ei.value.run == ["conjugate"]
    assert f"written for another case (case hash 0123456789abcdef; this case's is {case_hash(case)})" in str(ei.value)


@pytest.mark.skipif(shutil.which("make") is None, reason="no make")
def test_make_runs_a_case_file_kept_anywhere(tmp_path):
    """``make case=/any/path/gear.toml``: the stages read that file, the stamps and results go to
    results/<the file's name>/; a path that is no case stops make with the loader's message."""
    src = (ROOT / "cases" / "dca160.toml").read_text().replace('name = "dca160"', 'name = "elsewhere_gear"')
    gear = tmp_path / "gear.toml"
    gear.write_text(src)
    p = subprocess.run(["make", "-n", "-C", str(ROOT), f"case={gear}"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert f"-m conjugate {gear} --out results" in p.stdout
    assert "touch results/elsewhere_gear/conjugate.stamp" in p.stdout
    assert f"-m pipeline.report.summary {gear} --out results" in p.stdout
    p = subprocess.run(["make", "-n", "-C", str(ROOT), f"case={tmp_path}/none.toml"], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode != 0 and f"case file '{tmp_path}/none.toml': does not exist" in p.stderr, p.stderr
