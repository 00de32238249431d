"""The pipeline from Python: run stages on a case and get their summaries back.

>>> from casefile import load_case, with_overrides
>>> from pipeline import api
>>> case = with_overrides(load_case("cases/dca160.toml"), {"conjugate.methods": ["precise"]})
>>> r = api.run(case, stages=["backlash"], out="results")       # conjugate, profile, backlash
>>> r.summaries["backlash"]["precise"]["backlash_um"]["std"]       # doctest: +SKIP

Each stage runs exactly as ``make`` runs it (the same ``main`` of the same module, see
:mod:`pipeline.run.stages`) and writes the same files under ``out/<case name>/<method>/``; the summary
of a stage is the JSON it writes (``conjugate.json``, ``cs_profile.json``, ``backlash.json``,
``mesh/quality.json``, ``fea/summary.json``), read back. Naming a stage runs every stage before it.
A bad case (a case object too: it is checked again, as the stages will read it) raises
:class:`casefile.CaseError`, and an unknown stage name ``ValueError``, before anything is written; a
stage that fails raises :class:`pipeline.run.stages.StageFailed` with the end of its output, and a run
that fails before any stage wrote a result leaves no directory behind.
"""
from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from casefile import Case, load_case, load_case_dict
from casefile.output import write_text
from casefile.write import case_to_raw, to_toml

from pipeline.run import stages as stage_mod
@dataclass(frozen=True)
class RunResult:
    """What :func:`run` did: the case, where its results are, and per stage its wall time (s) and
    its summary per method (``summaries[stage][method]``, the stage's JSON as a dict)."""

    case: Case
    root: Path                                    # out/<case name>
    seconds: dict[str, float] = field(default_factory=dict)
    summaries: dict[str, dict[str, dict]] = field(default_factory=dict)


def summary_file(st: stage_mod.Stage) -> str:
    """The JSON a stage writes last (per method, relative to ``<case>/<method>/``)."""
    return next(o for o in st.outputs if o.endswith(".json"))


def run(case_or_path: Case | str | Path, stages=None, out: str | Path = "results",
        quiet: bool = True) -> RunResult:
    """Run ``stages`` (default all: conjugate, profile, backlash, mesh, fea) on a case.

    Parameters
    ----------
    case_or_path : a resolved :class:`casefile.Case` (e.g. from ``casefile.with_overrides``) or the
        path of a case file. A case object is written, every default resolved, to
        ``out/<name>/case.toml`` and the stages read that file.
    stages : stage names; every stage up to the last one named runs (the later ones need the
        earlier ones' files).
    out : results root (the ``--out`` of the stage command lines).
    quiet : capture the stages' progress output (it is attached to a failure).
    """
    out = Path(out)
    selected = stage_mod.select(stages)           # ValueError for an unknown stage, before anything
    if isinstance(case_or_path, Case):
        # the file the stages read is this case: check it as they will (CaseError before any write)
        case = load_case_dict(case_to_raw(case_or_path), source=f"api.run case '{case_or_path.name}'")
        path = out / case.name / "case.toml"
    else:
        path = Path(case_or_path)
        case = load_case(path)                    # CaseError here, before any stage
    root = out / case.name
    fresh = not root.exists()
    if isinstance(case_or_path, Case):
        text = to_toml(case)
        if not (path.is_file() and path.read_text() == text):
            write_text(path, text)
    seconds, summaries = {}, {}
    try:
        for st in selected:
            seconds[st.name] = stage_mod.run_stage(st, path, out, quiet)
            summaries[st.name] = {m: json.loads((root / m / summary_file(st)).read_text())
                                  for m in case.conjugate.methods}
    except Exception:
        if fresh:
            _remove_if_only_case_file(root)
        raise
    return RunResult(case=case, root=root, seconds=seconds, summaries=summaries)


def _remove_if_only_case_file(root: Path) -> None:
    """Remove ``root`` (made by this run) if it holds nothing but its ``case.toml`` and empty folders."""
    if root.is_dir() and all(p.is_dir() or p == root / "case.toml" for p in root.rglob("*")):
        shutil.rmtree(root)
