"""Shared fixtures: the reference case and its conjugate solutions (computed once per session)."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")
ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def case160():
    from casefile import load_case

    return load_case(ROOT / "cases" / "dca160.toml")


@pytest.fixture(scope="session")
def solutions(case160):
    """Conjugate results of dca160 for both methods."""
    from conjugate.solver import solve

    return {m: solve(case160, m) for m in ("precise", "approximate")}
