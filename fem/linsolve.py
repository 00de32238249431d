"""Linear solves of the Newton saddle systems with reuse of a sparse factorisation.

The bulk is linear: between Newton iterations only the contact block of the tangent changes, and
between Uzawa updates nothing changes. So a factorisation of one tangent is kept and used as the
preconditioner of GMRES on the current tangent; it is refreshed only when GMRES needs more than
``max_krylov`` iterations (or fails). SuperLU runs in symmetric mode (minimum degree on AᵀA+A, no
off-diagonal pivoting), ~15× faster than its default partial pivoting for these matrices; the
multiplier block of the *preconditioner* is regularised by −δI (quasi-definite), the Krylov
iteration works on the exact saddle matrix.
"""
from __future__ import annotations

import time

import numpy as np
from scipy import sparse
from scipy.sparse import linalg as spla


class ReusedFactorSolver:
    """Solve A x = b for a sequence of nearby matrices A (sparse, square)."""

    def __init__(self, n_mult: int = 0, rtol: float = 1e-11, max_krylov: int = 10):
        self.n_mult, self.rtol, self.max_krylov = n_mult, rtol, max_krylov
        self.lu = None
        self.stats = {"factorizations": 0, "factor_time_s": 0.0, "krylov_iterations": 0,
                      "solves": 0, "solve_time_s": 0.0}

    def factor(self, A: sparse.spmatrix) -> None:
        t0 = time.perf_counter()
        A = A.tocsc()
        if self.n_mult:
            n = A.shape[0]
            d = np.zeros(n)
            scale = float(np.abs(A.diagonal()[: n - self.n_mult]).max())
            d[n - self.n_mult:] = -1e-10 * scale
            A = (A + sparse.diags(d)).tocsc()
        self.lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                            options={"SymmetricMode": True})
        self.stats["factorizations"] += 1
        self.stats["factor_time_s"] += time.perf_counter() - t0

    def solve(self, A: sparse.spmatrix, b: np.ndarray) -> np.ndarray:
        t0 = time.perf_counter()
        self.stats["solves"] += 1
        A = A.tocsr()
        nb = np.linalg.norm(b)
        if nb == 0:
            return np.zeros_like(b)
        for attempt in range(2):
            if self.lu is None:
                self.factor(A)
            x = self.lu.solve(b)
            for k in range(3):  # at most: direct, one GMRES cycle, one more after a refresh
                r = b - A @ x
                if np.linalg.norm(r) <= self.rtol * nb:
                    self.stats["solve_time_s"] += time.perf_counter() - t0
                    return x
                if k == 2:
                    break
                x = self._gmres_step(A, r, x, nb)
                if x is None:
                    break
            self.lu = None  # refresh the factorisation on the current matrix
        self.stats["solve_time_s"] += time.perf_counter() - t0
        raise RuntimeError("linear solve did not converge with a fresh factorisation")

    def _gmres_step(self, A, r, x, nb):
        M = spla.LinearOperator(A.shape, matvec=self.lu.solve, dtype=float)
        it = [0]

        def cb(_):
            it[0] += 1

        dx, info = spla.gmres(A, r, M=M, rtol=min(0.5, self.rtol * nb / np.linalg.norm(r)), atol=0.0,
                              restart=self.max_krylov, maxiter=1, callback=cb, callback_type="pr_norm")
        self.stats["krylov_iterations"] += it[0]
        if not np.all(np.isfinite(dx)):
            return None
        return x + dx
