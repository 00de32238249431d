"""The pipeline from Python: run stages on a case and get their summaries back.

>>> from casefile import load_case, with_overrides
>>> from pipeline import api
>>> case = with_overrides(load_case("cases/dca160.toml"), {"conjugate.methods": ["precise"]})
>>> r = api.run(case, stages=["backlash"], out="results")       # conjugate, profile, backlash
>>> r.summaries["backlash"]["precise"]["backlash_um"]["std"]       # doctest: +SKIP

Each stage runs exactly as ``make`` runs it (the same ``main`` of the same module, see
:mod:`pipeline.stages`) and writes the same files under ``out/<case name>/<method>/``; the summary
of a stage is the JSON it writes (``conjugate.json``, ``cs_profile.json``, ``backlash.json``,
``mesh/quality.json``, ``fea/summary.json``), read back. Naming a stage runs every stage before it.
A bad case raises :class:`casefile.CaseError` before anything runs; a stage that fails raises
:class:`pipeline.stages.StageFailed` with the end of its output.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from casefile import Case, load_case
from casefile.output import write_text
from casefile.write import to_toml

from . import stages as stage_mod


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
    if isinstance(case_or_path, Case):
        case = case_or_path
        path = out / case.name / "case.toml"
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text(path, to_toml(case))
    else:
        path = Path(case_or_path)
        case = load_case(path)                    # CaseError here, before any stage
    selected = stage_mod.select(stages)
    seconds, summaries = {}, {}
    for st in selected:
        seconds[st.name] = stage_mod.run_stage(st, path, out, quiet)
        summaries[st.name] = {m: json.loads((out / case.name / m / summary_file(st)).read_text())
                              for m in case.conjugate.methods}
    return RunResult(case=case, root=out / case.name, seconds=seconds, summaries=summaries)
