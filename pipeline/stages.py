"""The stages of the pipeline, in order, and how to run them in-process.

Each stage is the same command line the Makefile runs (``python -m <module>
CASE --out ROOT``); running them through :func:`run_stages` in a worker process
gives a study variant exactly the code path of ``make case=…``.
"""
from __future__ import annotations

import contextlib
import importlib
import io
import time
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Stage:
    """A pipeline stage: its name, the module whose ``main(argv)`` runs it, what it writes."""

    name: str
    module: str
    outputs: tuple[str, ...]      # per method, relative to results/<case>/<method>/


STAGES: tuple[Stage, ...] = (
    Stage("conjugate", "conjugate", ("conjugate.json", "cs_conjugate.csv", "fs_flank.csv")),
    Stage("profile", "conjugate.cs_profile", ("cs_profile.json", "cs_profile.csv")),
    Stage("backlash", "conjugate.backlash_stage", ("backlash.json",)),
    Stage("mesh", "meshing", ("mesh/model.msh", "mesh/quality.json")),
    Stage("fea", "fem", ("fea/summary.json",)),
)
NAMES = tuple(s.name for s in STAGES)


class StageFailed(RuntimeError):
    """A stage returned a non-zero status; carries its captured output."""

    def __init__(self, stage: str, code: int, output: str):
        self.stage, self.code, self.output = stage, code, output
        tail = "\n".join(output.strip().splitlines()[-15:])
        super().__init__(f"stage '{stage}' failed with status {code}:\n{tail}")


def select(names: list[str] | tuple[str, ...] | None) -> tuple[Stage, ...]:
    """The stages named (in pipeline order); every stage up to the last one named is included."""
    if not names:
        return STAGES
    unknown = [n for n in names if n not in NAMES]
    if unknown:
        raise ValueError(f"unknown stage(s) {unknown}; known: {', '.join(NAMES)}")
    last = max(NAMES.index(n) for n in names)
    return STAGES[: last + 1]


def run_stage(st: Stage, case_path: str | Path, out_root: str | Path, quiet: bool = True) -> float:
    """Run one stage on a case file; returns its wall time (s); raises :class:`StageFailed`."""
    main = importlib.import_module(st.module + ".__main__" if st.module in ("conjugate", "meshing", "fem")
                                   else st.module).main
    buf = io.StringIO()
    t0 = time.perf_counter()
    with (contextlib.redirect_stdout(buf) if quiet else contextlib.nullcontext()), \
            (contextlib.redirect_stderr(buf) if quiet else contextlib.nullcontext()):
        try:
            code = main([str(case_path), "--out", str(out_root)])
        except SystemExit as exc:  # argparse or a CLI that exits
            code = exc.code if isinstance(exc.code, int) else 1
        except Exception as exc:
            raise StageFailed(st.name, 1, buf.getvalue() + f"\n{type(exc).__name__}: {exc}") from exc
    if code:
        raise StageFailed(st.name, code, buf.getvalue())
    return time.perf_counter() - t0


def run_stages(case_path: str | Path, out_root: str | Path, stages=None, quiet: bool = True) -> dict:
    """Run the stages in order on one case file; returns per-stage wall times (s).

    Output of each stage is captured (and attached to :class:`StageFailed` on failure).
    """
    return {st.name: run_stage(st, case_path, out_root, quiet) for st in select(stages)}


def outputs_present(results: Path, case_name: str, methods, stages=None) -> bool:
    """Whether every output of the selected stages exists for every method."""
    return all((Path(results) / case_name / m / f).is_file()
               for st in select(stages) for m in methods for f in st.outputs)
