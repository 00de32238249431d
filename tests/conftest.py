"""Shared fixtures: the reference case and its conjugate solutions (computed once per session)."""
from __future__ import annotations

import os
from pathlib import Path

# one BLAS thread, before numpy loads: results are then bit-reproducible (the fit's SLSQP and the
# sparse solvers sum in a thread-dependent order otherwise); the Makefile sets the same
for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import pytest  # noqa: E402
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
