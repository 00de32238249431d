"""Sparse direct factorisations behind one small interface: ``factorize(A).solve(b)``.

Two backends, chosen once per process (``backend()``):

- ``pardiso``: Intel MKL PARDISO through pypardiso, symmetric positive definite mode (Cholesky,
  upper triangle, minimum-degree ordering, one MKL thread unless MKL_NUM_THREADS says otherwise).
  Measured on the dca160 default mesh (834 k unknowns, one thread): factorisation 3.4 s, one
  solve 0.13 s (0.09 s per right-hand side in blocks of 20); METIS ordering was slower here
  (5.3 s). If the matrix is not positive definite (e.g. with the optional curvature tangent),
  the symmetric indefinite mode (Bunch–Kaufman with pivot perturbation) is used instead; the
  caller's Krylov refinement removes the perturbation's error.
- ``superlu``: scipy's SuperLU in symmetric mode (minimum degree on AᵀA + A, no off-diagonal
  pivoting): 12.7 s and 0.33 s on the same matrix. Used where MKL has no wheel (not x86-64) or
  when ``FEM_FACTOR=superlu`` is set (the tests run the linear-solver checks on both).

Both are backward stable to the same level on our matrices (measured relative residual 2.2e-6 vs
2.5e-6 for a random right-hand side on the default gear tangent: the conditioning, not the
backend, sets it).
"""
from __future__ import annotations

import os

import numpy as np
from scipy import sparse
from scipy.sparse import linalg as spla

_BACKEND: str | None = None


def backend() -> str:
    """The backend of this process: ``FEM_FACTOR`` if set (pardiso|superlu), else pardiso if
    pypardiso imports and finds MKL, else superlu."""
    global _BACKEND
    if _BACKEND is None:
        want = os.environ.get("FEM_FACTOR", "auto").lower()
        if want not in ("auto", "pardiso", "superlu"):
            raise ValueError(f"FEM_FACTOR = {want!r}: must be auto, pardiso or superlu")
        if want in ("auto", "pardiso"):
            try:
                import pypardiso  # noqa: F401

                pypardiso.PyPardisoSolver()  # finds mkl_rt or raises ImportError
                _BACKEND = "pardiso"
            except ImportError:
                if want == "pardiso":
                    raise
                _BACKEND = "superlu"
        else:
            _BACKEND = "superlu"
    return _BACKEND


class SuperLUFactor:
    """SuperLU of a square sparse matrix (symmetric mode)."""

    name = "superlu"

    def __init__(self, A: sparse.spmatrix):
        self._lu = spla.splu(sparse.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                             options={"SymmetricMode": True})

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self._lu.solve(b)

    def free(self) -> None:
        self._lu = None


class PardisoFactor:
    """MKL PARDISO Cholesky (or LDLᵀ) of a symmetric sparse matrix; only its upper triangle is used."""

    name = "pardiso"

    def __init__(self, A: sparse.spmatrix):
        import pypardiso
        from pypardiso.pardiso_wrapper import PyPardisoError

        M = sparse.triu(sparse.csr_matrix(A), format="csr")
        M.sum_duplicates()
        M.sort_indices()
        if np.any(np.diff(M.indptr) == 0):
            raise RuntimeError("matrix has an empty row: singular")
        self._M = M
        last = None
        for mtype in (2, -2):  # SPD first; symmetric indefinite if a pivot is not positive
            s = pypardiso.PyPardisoSolver(mtype=mtype)
            s.set_iparm(1, 1)   # user-supplied iparm
            s.set_iparm(2, 0)   # minimum degree ordering (faster than METIS on these meshes)
            s.set_iparm(10, 8)  # pivot perturbation 1e-8 (indefinite mode only)
            s.set_iparm(11, 0 if mtype == 2 else 1)   # scaling (indefinite mode only)
            s.set_iparm(13, 0 if mtype == 2 else 1)   # weighted matching (indefinite mode only)
            try:
                s.set_phase(12)
                s._call_pardiso(M, np.zeros((M.shape[0], 1)))
                self._s, self.mtype = s, mtype
                return
            except PyPardisoError as exc:
                last = exc
                s.free_memory(everything=True)
        raise RuntimeError(f"PARDISO factorisation failed: {last}")

    def solve(self, b: np.ndarray) -> np.ndarray:
        # pypardiso's public solve() hashes the whole matrix on every call to decide whether to
        # refactorise; phase 33 (solve with the stored factor) is called directly instead
        # (pypardiso is pinned in requirements.lock)
        self._s.set_phase(33)
        return self._s._call_pardiso(self._M, np.asfortranarray(b, dtype=float))

    def free(self) -> None:
        if getattr(self, "_s", None) is not None:
            self._s.free_memory(everything=True)
            self._s = None

    def __del__(self):
        try:
            self.free()
        except Exception:
            pass


def factorize(A: sparse.spmatrix, which: str | None = None):
    """Factorise a symmetric sparse matrix with ``which`` (default: :func:`backend`)."""
    which = which or backend()
    return PardisoFactor(A) if which == "pardiso" else SuperLUFactor(A)
