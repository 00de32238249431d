"""What every stage's command line shares: ``CASE --out ROOT`` and a clean exit on a bad case."""
from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

from .load import load_case
from .schema import Case, CaseError


def stage_parser(prog: str, description: str = "") -> argparse.ArgumentParser:
    """An argument parser with the positional case file and ``--out`` (default ``results``)."""
    ap = argparse.ArgumentParser(prog=prog, description=description)
    ap.add_argument("case", help="case file (TOML)")
    ap.add_argument("--out", default="results", help="results root (default: results)")
    return ap


@contextlib.contextmanager
def exit_on_case_error():
    """Inside: a :class:`CaseError` prints its message and exits with status 2."""
    try:
        yield
    except CaseError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


def case_or_exit(path: str) -> Case:
    """Load and validate a case; on a bad case print its message and exit with status 2."""
    with exit_on_case_error():
        return load_case(path)


def missing_input(path: str | Path, stage: str) -> str:
    """Why a stage cannot read ``path``: the ``stage`` that writes it has not run, or failed."""
    return f"{path} is missing: the '{stage}' stage writes it and has not run, or failed, for this case"


class StageInputMissing(FileNotFoundError):
    """A stage's input, written by an earlier stage, is missing (that stage failed or never ran)."""

    def __init__(self, path: Path, stage: str, case: Case | None = None):
        self.path, self.stage = Path(path), stage
        make = f"make {stage} case={case.name if case is not None else 'NAME'}"
        super().__init__(f"{missing_input(path, stage)}; run it first ({make}; from Python: "
                         f"pipeline.api.run(case, stages=['{stage}']))")


def stage_input(path: str | Path, stage: str, case: Case | None = None) -> Path:
    """``path`` if it exists; else :class:`StageInputMissing` naming ``stage``, the stage that writes it.

    A stage's command line reads its inputs through this (``cs = stage_input(d / "cs_profile.json",
    "profile", case)``), so that running a stage after a failed or missing one says which stage to
    run instead of a ``FileNotFoundError``."""
    p = Path(path)
    if not p.is_file():
        raise StageInputMissing(p, stage, case)
    return p
