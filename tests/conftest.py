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


def pytest_collection_modifyitems(session, config, items):
    """The coarse FEA regression (≈ 3 min, the longest test) first: with two pytest-xdist workers
    (``make test``) the other worker runs the rest meanwhile, instead of it starting last."""
    items.sort(key=lambda it: 0 if it.nodeid.startswith("tests/test_regression.py::test_coarse") else 1)


@pytest.fixture(scope="session")
def case160():
    from casefile import load_case

    return load_case(ROOT / "cases" / "dca160.toml")


@pytest.fixture(scope="session")
def case160_sharp():
    """dca160 with the spec's sharp tooth (``dca.tip_round = 0``): the tooth of spec/dca_profile.md
    and of the paper's zone table; the conjugate tests that compare with them use it (modules
    override ``case160`` with it)."""
    import dataclasses

    from casefile import load_case

    c = load_case(ROOT / "cases" / "dca160.toml")
    return dataclasses.replace(c, dca=dataclasses.replace(c.dca, tip_round=0.0))


@pytest.fixture(scope="session")
def solutions(case160_sharp):
    """Conjugate results of dca160's sharp tooth (``case160_sharp``) for both methods."""
    from conjugate.envelope.solver import solve

    return {m: solve(case160_sharp, m) for m in ("precise", "approximate")}
