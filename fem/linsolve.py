"""Linear solves of the Newton saddle systems with reuse of a sparse factorisation.

The bulk is linear: between Newton iterations only the contact block of the tangent changes, and
between Uzawa updates nothing changes. So a factorisation of one tangent is kept and used as the
preconditioner of GMRES on the current tangent; it is refreshed only when GMRES needs more than
``max_krylov`` iterations (or fails). SuperLU runs in symmetric mode (minimum degree on AᵀA+A, no
off-diagonal pivoting), ~15× faster than its default partial pivoting for these matrices. With
multiplier rows (saddle point), the multipliers are ordered last (see :meth:`factor`).
"""
from __future__ import annotations

import time

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph
from scipy.sparse import linalg as spla


class ReusedFactorSolver:
    """Solve A x = b for a sequence of nearby matrices A (sparse, square)."""

    def __init__(self, n_mult: int = 0, rtol: float = 1e-9, max_krylov: int = 10, accept: float = 1e-6):
        self.n_mult, self.rtol, self.max_krylov, self.accept = n_mult, rtol, max_krylov, accept
        self.lu = None
        self.stats = {"factorizations": 0, "factor_time_s": 0.0, "krylov_iterations": 0,
                      "solves": 0, "solve_time_s": 0.0, "inexact_solves": 0}

    def factor(self, A: sparse.spmatrix) -> None:
        """Factorise A. With multiplier rows, their pivots are placed last: a symmetric permutation
        (reverse Cuthill–McKee of the stiffness block, then the multipliers) factorised in the
        given order, so every multiplier pivot is a Schur complement −C K⁻¹ Cᵀ, never a zero."""
        t0 = time.perf_counter()
        A = A.tocsc()
        if self.n_mult:
            n = A.shape[0]
            nk = n - self.n_mult
            Kb = A[:nk, :nk].tocsr()
            perm = csgraph.reverse_cuthill_mckee(Kb, symmetric_mode=True)
            self.perm = np.concatenate([perm, np.arange(nk, n)])
            Ap = A[self.perm][:, self.perm].tocsc()
            self.lu = spla.splu(Ap, permc_spec="NATURAL", diag_pivot_thresh=0.0,
                                options={"SymmetricMode": True})
        else:
            self.perm = None
            self.lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                options={"SymmetricMode": True})
        self.stats["factorizations"] += 1
        self.stats["factor_time_s"] += time.perf_counter() - t0

    def _apply(self, b: np.ndarray) -> np.ndarray:
        if self.perm is None:
            return self.lu.solve(b)
        x = np.empty_like(b)
        x[self.perm] = self.lu.solve(b[self.perm])
        return x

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
            x = self._apply(b)
            for k in range(3):  # at most: direct, two GMRES cycles; then a refresh
                r = b - A @ x
                rn = np.linalg.norm(r)
                if rn <= self.rtol * nb or (attempt == 1 and rn <= self.accept * nb):
                    self.stats["inexact_solves"] += int(rn > self.rtol * nb)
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
        M = spla.LinearOperator(A.shape, matvec=self._apply, dtype=float)
        it = [0]

        def cb(_):
            it[0] += 1

        dx, info = spla.gmres(A, r, M=M, rtol=min(0.5, self.rtol * nb / np.linalg.norm(r)), atol=0.0,
                              restart=self.max_krylov, maxiter=1, callback=cb, callback_type="pr_norm")
        self.stats["krylov_iterations"] += it[0]
        if not np.all(np.isfinite(dx)):
            return None
        return x + dx
