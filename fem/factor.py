"""Sparse symmetric factorisations that keep their symbolic analysis: ``Cholesky``.

The contact solver factorises many matrices with one sparsity pattern (the stiffness plus the
contact couplings of a step), so the ordering and symbolic factorisation are done once per pattern
(:meth:`Cholesky.analyse`) and only the numeric factorisation is repeated (:meth:`Cholesky.factor`).

Two backends, chosen once per process (:func:`backend`):

- ``pardiso``: Intel MKL PARDISO called directly through ctypes (pypardiso only locates the MKL
  runtime): symmetric positive definite mode (Cholesky, upper triangle), METIS nested-dissection
  ordering (``iparm[1] = 2``; phase 11 once per pattern, or with the last analysis's permutation
  kept), numeric factorisation (phase 22), solves (phase 33) with the 1-based
  index arrays kept between calls. If a numeric factorisation finds a non-positive pivot the
  symmetric indefinite mode (Bunch-Kaufman, pivot perturbation 1e-8) is analysed and used instead.
- ``superlu``: scipy's SuperLU in symmetric mode (minimum degree on AᵀA + A, no off-diagonal
  pivoting); it has no separate symbolic phase, so :meth:`factor` does everything. Used where MKL
  has no wheel (not x86-64) or when ``FEM_FACTOR=superlu`` is set (the tests run both).
"""
from __future__ import annotations

import ctypes
import os
import time

import numpy as np
from scipy import sparse
from scipy.sparse import linalg as spla

_BACKEND: str | None = None
_MKL = None


def backend() -> str:
    """The backend of this process: ``FEM_FACTOR`` if set (pardiso|superlu), else pardiso if MKL's
    runtime is found, else superlu."""
    global _BACKEND
    if _BACKEND is None:
        want = os.environ.get("FEM_FACTOR", "auto").lower()
        if want not in ("auto", "pardiso", "superlu"):
            raise ValueError(f"FEM_FACTOR = {want!r}: must be auto, pardiso or superlu")
        if want in ("auto", "pardiso"):
            try:
                _mkl()
                _BACKEND = "pardiso"
            except ImportError:
                if want == "pardiso":
                    raise
                _BACKEND = "superlu"
        else:
            _BACKEND = "superlu"
    return _BACKEND


def _mkl():
    """MKL's ``pardiso`` entry point (ctypes), located by pypardiso's search of the environment."""
    global _MKL
    if _MKL is None:
        import pypardiso

        f = pypardiso.PyPardisoSolver().libmkl.pardiso   # raises ImportError without mkl_rt
        P = ctypes.POINTER
        f.argtypes = [P(ctypes.c_int64), P(ctypes.c_int32), P(ctypes.c_int32), P(ctypes.c_int32),
                      P(ctypes.c_int32), P(ctypes.c_int32), ctypes.c_void_p, P(ctypes.c_int32),
                      P(ctypes.c_int32), P(ctypes.c_int32), P(ctypes.c_int32), P(ctypes.c_int32),
                      P(ctypes.c_int32), ctypes.c_void_p, ctypes.c_void_p, P(ctypes.c_int32)]
        f.restype = None
        _MKL = f
    return _MKL


_PARDISO_ERRORS = {-1: "input inconsistent", -2: "not enough memory", -3: "reordering problem",
                   -4: "zero pivot, numerical factorisation or iterative refinement problem",
                   -5: "unclassified (internal) error", -6: "reordering failed", -7: "diagonal matrix is singular",
                   -8: "32-bit integer overflow", -9: "not enough memory for OOC", -10: "error opening OOC files",
                   -11: "read/write error with OOC files"}


class PardisoError(RuntimeError):
    def __init__(self, code: int, phase: int):
        self.code, self.phase = code, phase
        super().__init__(f"PARDISO phase {phase} failed with error {code}: {_PARDISO_ERRORS.get(code, '?')}")


def upper_csr(A: sparse.spmatrix) -> sparse.csr_matrix:
    """The upper triangle (diagonal included) of a square sparse matrix as canonical CSR.

    A row mask on the canonical CSR arrays (no COO round trip: ``scipy.sparse.triu`` spent 0.35 s
    per call on the coarse dca160 tangent, 615 k rows)."""
    M = sparse.csr_matrix(A)
    if not M.has_canonical_format:
        M = M.copy()
        M.sum_duplicates()
    n = M.shape[0]
    rows = np.repeat(np.arange(n, dtype=M.indices.dtype), np.diff(M.indptr))
    keep = M.indices >= rows
    indptr = np.zeros(n + 1, dtype=M.indptr.dtype)
    np.cumsum(np.bincount(rows[keep], minlength=n), out=indptr[1:])
    U = sparse.csr_matrix((M.data[keep], M.indices[keep], indptr), shape=M.shape)
    U.has_canonical_format = True
    return U


class Cholesky:
    """Factorisation of symmetric matrices sharing one sparsity pattern.

    Usage: ``c = Cholesky(); c.analyse(U)`` with U the upper-triangular CSR pattern (its values are
    ignored), then ``c.factor(data)`` for every matrix whose upper triangle has the values ``data``
    in U's layout, and ``c.solve(b)`` with b of shape (n,) or (n, k).
    """

    def __init__(self, which: str | None = None):
        self.name = which or backend()
        self.n = 0
        self.stats = {"analyses": 0, "orderings_kept": 0, "analysis_time_s": 0.0, "factorizations": 0,
                      "factor_time_s": 0.0, "solves": 0, "solve_rhs": 0, "solve_time_s": 0.0}
        self._pt = None
        self._perm = None      # PARDISO's fill-reducing permutation of the last ordered analysis
        self.factor_nnz = 0    # nonzeros of the factor (PARDISO; 0 elsewhere)
        self._lu = None
        self.mtype = 2

    # ------------------------------------------------------------------ pattern
    def analyse(self, U: sparse.csr_matrix, keep_ordering: bool = False) -> None:
        """Ordering and symbolic factorisation of the pattern of U (upper triangle, canonical CSR).

        ``keep_ordering``: reuse the fill-reducing permutation of the last analysis of a matrix of
        this size (PARDISO: ``iparm[4] = 1``), so that only the symbolic factorisation runs: for a
        pattern that grew by a few contact couplings the METIS ordering, most of an analysis's
        time, is then skipped at the price of slightly more fill (``factor_nnz`` reports it)."""
        t0 = time.perf_counter()
        keep = keep_ordering and self._perm is not None and self._perm.size == U.shape[0]
        self.free()
        if U.shape[0] != U.shape[1]:
            raise ValueError("matrix must be square")
        if np.any(np.diff(U.indptr) == 0):
            raise RuntimeError("matrix has an empty row: singular")
        self.n = U.shape[0]
        self._indptr, self._indices = U.indptr, U.indices
        self._data = np.zeros(U.nnz)
        if self.name == "pardiso":
            self._ia = (U.indptr + 1).astype(np.int32)
            self._ja = (U.indices + 1).astype(np.int32)
            self._analyse_pardiso(2, keep)
        self.stats["analyses"] += 1
        self.stats["orderings_kept"] += int(keep and self.name == "pardiso")
        self.stats["analysis_time_s"] += time.perf_counter() - t0

    def _analyse_pardiso(self, mtype: int, keep: bool = False) -> None:
        self.mtype = mtype
        self._pt = np.zeros(64, dtype=np.int64)
        ip = np.zeros(64, dtype=np.int32)
        ip[0] = 1      # user-supplied iparm
        ip[1] = 2      # METIS nested dissection (against minimum degree on the gear meshes: a faster
        #                numeric phase, a slower analysis; the measurement is in CHANGELOG.md)
        ip[17] = -1    # report the factor's nonzeros
        if keep:
            ip[4] = 1  # the permutation in perm (the last analysis's)
        else:
            ip[4] = 2  # return the computed permutation in perm
            self._perm = np.zeros(self.n, dtype=np.int32)
        if mtype == -2:
            ip[9] = 8  # pivot perturbation 1e-8
            ip[10] = 1  # scaling
            ip[12] = 1  # weighted matching
        self._iparm = ip
        self._call(11, np.zeros((self.n, 1)), 1)
        self.factor_nnz = int(ip[17])

    def _call(self, phase: int, b: np.ndarray, nrhs: int) -> np.ndarray:
        x = np.zeros_like(b)
        err = ctypes.c_int32(0)
        i32 = ctypes.c_int32
        P = ctypes.POINTER
        _mkl()(self._pt.ctypes.data_as(P(ctypes.c_int64)), ctypes.byref(i32(1)), ctypes.byref(i32(1)),
               ctypes.byref(i32(self.mtype)), ctypes.byref(i32(phase)), ctypes.byref(i32(self.n)),
               self._data.ctypes.data, self._ia.ctypes.data_as(P(i32)), self._ja.ctypes.data_as(P(i32)),
               self._perm.ctypes.data_as(P(i32)), ctypes.byref(i32(nrhs)),
               self._iparm.ctypes.data_as(P(i32)), ctypes.byref(i32(0)), b.ctypes.data, x.ctypes.data,
               ctypes.byref(err))
        if err.value != 0:
            raise PardisoError(err.value, phase)
        return x

    # ------------------------------------------------------------------ values
    def factor(self, data: np.ndarray) -> None:
        """Numeric factorisation of the matrix with upper-triangle values ``data`` (U's layout)."""
        t0 = time.perf_counter()
        if self.n == 0:
            raise RuntimeError("Cholesky.factor before analyse")
        self._data = np.ascontiguousarray(data, dtype=float)
        if self.name == "pardiso":
            try:
                self._call(22, np.zeros((self.n, 1)), 1)
            except PardisoError as exc:
                if self.mtype != 2 or exc.code != -4:
                    raise
                self._release()
                self._analyse_pardiso(-2)      # not positive definite: LDLᵀ with pivot perturbation
                self.stats["analyses"] += 1
                self._call(22, np.zeros((self.n, 1)), 1)
        else:
            U = sparse.csr_matrix((self._data, self._indices, self._indptr), shape=(self.n, self.n))
            A = (U + sparse.triu(U, k=1).T).tocsc()
            self._lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                 options={"SymmetricMode": True})
        self.stats["factorizations"] += 1
        self.stats["factor_time_s"] += time.perf_counter() - t0

    def solve(self, b: np.ndarray) -> np.ndarray:
        """A⁻¹b for b of shape (n,) or (n, k)."""
        t0 = time.perf_counter()
        b = np.asarray(b, dtype=float)
        one = b.ndim == 1
        B = b[:, None] if one else b
        if self.name == "pardiso":
            X = self._call(33, np.asfortranarray(B), B.shape[1])
        else:
            X = self._lu.solve(np.asarray(B))
        self.stats["solves"] += 1
        self.stats["solve_rhs"] += B.shape[1]
        self.stats["solve_time_s"] += time.perf_counter() - t0
        return np.ascontiguousarray(X[:, 0] if one else X)

    # ------------------------------------------------------------------ memory
    def _release(self) -> None:
        if self._pt is not None and self.name == "pardiso":
            try:
                self._call(-1, np.zeros((1, 1)), 1)
            except PardisoError:
                pass
        self._pt = None

    def free(self) -> None:
        """Release the factor and the analysis."""
        self._release()
        self._lu = None

    def __del__(self):
        try:
            self.free()
        except Exception:
            pass


def factorize(A: sparse.spmatrix, which: str | None = None) -> Cholesky:
    """Analyse and factorise one symmetric sparse matrix (a convenience for one-off solves)."""
    U = upper_csr(A)
    c = Cholesky(which)
    c.analyse(U)
    c.factor(U.data)
    return c
