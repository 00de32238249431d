"""The stage graph (pipeline/stages.py) and the Makefile rules generated from it."""
import shutil
import subprocess
from pathlib import Path

import pytest

from pipeline import stages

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
    assert "conjugate/solver.py" in conj and "casefile/load.py" in conj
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
    assert order == ["conjugate", "conjugate.cs_profile", "conjugate.backlash_stage", "meshing", "fem",
                     "pipeline.compare", "pipeline.summary"], p.stdout


def test_case_geometry_does_not_import_the_case_loader():
    """The loader checks a case with the tooth and cam geometry (conjugate.dca, .manufacture,
    .neutral); those modules import nothing of casefile, so the dependency runs one way."""
    for m in ("conjugate.dca", "conjugate.manufacture", "conjugate.neutral", "conjugate.plane"):
        assert not any(f.startswith("casefile/") for f in stages.sources(m)), m


def test_imports_flow_one_way():
    """Data flow case → conjugate → meshing → fem → pipeline: no module imports a later package,
    except the case checks, which use the tooth and cam geometry (imports no casefile module, above)."""
    order = {p: i for i, p in enumerate(stages.PACKAGES)}
    allowed = {("casefile", "conjugate.dca"), ("casefile", "conjugate.manufacture"),
               ("casefile", "conjugate.neutral")}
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
