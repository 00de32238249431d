"""What every stage's command line shares: ``CASE --out ROOT`` and a clean exit on a bad case."""
from __future__ import annotations

import argparse
import sys

from .load import load_case
from .schema import Case, CaseError


def stage_parser(prog: str, description: str = "") -> argparse.ArgumentParser:
    """An argument parser with the positional case file and ``--out`` (default ``results``)."""
    ap = argparse.ArgumentParser(prog=prog, description=description)
    ap.add_argument("case", help="case file (TOML)")
    ap.add_argument("--out", default="results", help="results root (default: results)")
    return ap


def case_or_exit(path: str) -> Case:
    """Load and validate a case; on a bad case print its message and exit with status 2."""
    try:
        return load_case(path)
    except CaseError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
