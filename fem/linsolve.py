"""Linear solves of the Newton saddle systems with reuse of a sparse factorisation.

The bulk is linear: between Newton iterations only the contact block of the tangent changes, and
between Uzawa updates nothing changes. So a factorisation of one tangent is kept and used as the
preconditioner of GMRES on the current tangent; it is refreshed only when GMRES needs more than
``max_krylov`` iterations (or fails). SuperLU runs in symmetric mode (minimum degree on AᵀA+A, no
off-diagonal pivoting), much faster than its default partial pivoting for these matrices; MKL
PARDISO's Cholesky (METIS nested-dissection ordering) is faster again (:mod:`fem.factor`). The ordering and symbolic analysis are
kept between factorisations (:class:`AnalysedPattern`): a tangent whose pattern lies inside the
pattern already analysed (the union of the patterns met so far) is only refactorised numerically. With
multiplier rows (saddle point) the stiffness block is stabilised and the constraints are solved by
a small bordered system (see :meth:`factor`).
"""
from __future__ import annotations

import time
from typing import Callable

import numpy as np
from scipy import sparse
from scipy.sparse import linalg as spla

from .factor import Cholesky, upper_csr


class UpperPart:
    """A symmetric matrix given by its upper triangle ``U`` (CSR, diagonal included) whose pattern
    is the same object ``pattern`` on every call (e.g. the tangent of the geometrically nonlinear
    bodies, :meth:`fem.total_lagrangian.TotalLagrangian.tangent_upper`): its positions in an
    analysed layout are looked up once per pattern and analysis, its values scattered per call.
    Its rows and columns lie in the leading ``U.shape[0]`` unknowns of the system."""

    def __init__(self, U: sparse.csr_matrix, pattern: object):
        self.U, self.pattern = U, pattern
        self._diag = U.diagonal()

    @property
    def n(self) -> int:
        return self.U.shape[0]

    def matvec(self, v: np.ndarray) -> np.ndarray:
        """(U + Uᵀ − diag U) v on the leading n entries of v (zero beyond)."""
        n = self.n
        x = v[:n]
        y = np.zeros_like(v)
        y[:n] = self.U @ x + self.U.T @ x - self._diag * x
        return y


class AnalysedPattern:
    """One :class:`~fem.factor.Cholesky` analysed on a pattern that grows to the union of the
    patterns of the matrices factorised through it.

    The contact couplings of a penalty tangent come and go with the active set; re-ordering the
    whole matrix for each of them cost 2.7 s of 6.3 s per factorisation on the coarse dca160 mesh.
    A matrix whose upper-triangle pattern is contained in the analysed one is scattered into that
    layout (explicit zeros where it has no entry) and factorised numerically only; a matrix with a
    new entry triggers one analysis of the union (with the caller's ``hint`` pattern of couplings
    that may come later, so that the next ones need none). The factor is exact in both cases: the
    zeros only add (harmless) fill. An analysis whose union adds few entries (≤ ``KEEP_ORDERING`` of
    the pattern: the couplings of master facets a slave point slides onto) keeps the last
    fill-reducing ordering and redoes only the symbolic factorisation, unless that fills more than
    ``FILL_GROWTH`` beyond the last ordering's factor.

    The matrix may be given as a constant ``base`` (the stiffness: its layout positions are found
    once per base object) plus a small ``delta`` (the contact tangent: only its few entries are
    looked up per factorisation).
    """

    KEEP_ORDERING = 0.01   # a union that adds at most this share of entries keeps the fill-reducing ordering
    FILL_GROWTH = 0.05     # ... unless the factor then has this much more fill than at the last ordering

    def __init__(self, which: str | None = None):
        self.chol = Cholesky(which)
        self.name = self.chol.name
        self._fresh_fill = 0
        self.log: list[dict] = []  # one record per analysis: entries added, ordering kept, factor nonzeros, time
        self._keys = None          # sorted int64 keys row·n + col of the analysed pattern
        self._base = None          # [source matrix, its upper CSR, positions in the layout]
        self._extra = None         # (pattern, keys it was found in, positions) of an UpperPart

    @staticmethod
    def _key(U: sparse.csr_matrix) -> np.ndarray:
        rows = np.repeat(np.arange(U.shape[0], dtype=np.int64), np.diff(U.indptr))
        return rows * U.shape[0] + U.indices

    def _positions(self, U: sparse.csr_matrix) -> np.ndarray | None:
        """Positions of U's entries in the analysed layout; None if one is not in it."""
        if self._keys is None:
            return None
        key = self._key(U)
        if key.size == 0:
            return np.zeros(0, dtype=np.int64)
        p = np.minimum(np.searchsorted(self._keys, key), self._keys.size - 1)
        return p if np.array_equal(self._keys[p], key) else None

    def _extra_positions(self, extra: UpperPart | None, n: int):
        """Positions of ``extra``'s entries in the analysed layout (kept per pattern and analysis;
        None if one is not in it), and its upper CSR padded to n."""
        if extra is None:
            return None, np.zeros(0, dtype=np.int64)
        E = extra.U
        if E.shape[0] != n:
            E = sparse.csr_matrix((E.data, E.indices, np.concatenate([E.indptr, np.full(n - E.shape[0], E.indptr[-1])])),
                                  shape=(n, n))
        c = self._extra
        if c is not None and c[0] is extra.pattern and c[1] is self._keys:
            return E, c[2]
        pos = self._positions(E)
        if pos is not None:
            self._extra = (extra.pattern, self._keys, pos)
        return E, pos

    def factor(self, A: sparse.spmatrix, delta: sparse.spmatrix | None = None,
               hint: Callable[[], sparse.spmatrix] | None = None, extra: UpperPart | None = None) -> Cholesky:
        """Numeric factorisation of A + delta + extra (symmetric; upper triangles are read);
        returns the factor. ``hint()``: a pattern (values ignored) added to the union when an
        analysis is due; ``extra``: a fixed-pattern part given by its upper triangle."""
        if self._base is None or self._base[0] is not A:
            if self._keys is not None and A.shape[0] != self.chol.n:
                self._keys = None
            U = upper_csr(A)
            self._base = [A, U, self._positions(U)]
        U, pos = self._base[1], self._base[2]
        dU = upper_csr(delta) if delta is not None and delta.nnz else None
        dpos = self._positions(dU) if dU is not None else np.zeros(0, dtype=np.int64)
        eU, epos = self._extra_positions(extra, U.shape[0])
        if pos is None or dpos is None or epos is None:  # a new entry: analyse the union of the old and new patterns
            parts = ([U] + ([dU] if dU is not None else []) + ([eU] if eU is not None else [])
                     + ([hint()] if hint is not None else []))
            P = sum(sparse.csr_matrix((np.ones(M.nnz), M.indices, M.indptr), shape=U.shape)
                    for M in (sparse.csr_matrix(M) for M in parts))
            if self._keys is not None:
                r, c = np.divmod(self._keys, U.shape[0])
                P = P + sparse.csr_matrix((np.ones(r.size), (r, c)), shape=U.shape)
            P = upper_csr(P)
            added = P.nnz - (self._keys.size if self._keys is not None else 0)
            keep = self._keys is not None and added <= self.KEEP_ORDERING * self._keys.size
            t0 = time.perf_counter()
            self.chol.analyse(P, keep_ordering=keep)
            self.log.append({"entries_added": int(added), "ordering_kept": bool(keep and self.chol.name == "pardiso"),
                             "factor_nnz": self.chol.factor_nnz, "seconds": round(time.perf_counter() - t0, 3)})
            if keep and self.chol.factor_nnz > (1 + self.FILL_GROWTH) * self._fresh_fill:
                t0 = time.perf_counter()
                self.chol.analyse(P)          # the kept ordering fills too much: order afresh
                self.log.append({"entries_added": 0, "ordering_kept": False, "factor_nnz": self.chol.factor_nnz,
                                 "seconds": round(time.perf_counter() - t0, 3)})
                keep = False
            if not keep:
                self._fresh_fill = self.chol.factor_nnz
            self._keys = self._key(P)
            pos = self._base[2] = self._positions(U)
            dpos = self._positions(dU) if dU is not None else dpos
            eU, epos = self._extra_positions(extra, U.shape[0])
        data = np.zeros(self._keys.size)
        data[pos] = U.data
        if dU is not None:
            data[dpos] += dU.data
        if eU is not None:
            data[epos] += eU.data
        self.chol.factor(data)
        return self.chol

    def free(self) -> None:
        self.chol.free()
        self._keys, self._base, self._extra = None, None, None


class ReusedFactorSolver:
    """Solve A x = b for a sequence of nearby matrices A (sparse, square), each given as a constant
    base plus a small delta (``solve(A, b, delta)``)."""

    def __init__(self, n_border: int = 0, n_mult: int = 0, rtol: float = 1e-9, max_krylov: int = 10,
                 accept: float = 1e-6,
                 backend: str | None = None):
        self.n_border, self.n_mult = n_border, n_mult
        self.rtol, self.max_krylov, self.accept = rtol, max_krylov, accept
        self.lu = None
        self.backend = backend
        self.pattern = AnalysedPattern(backend)
        self.refresh_next = False
        self.pattern_hint = None   # callable → pattern of couplings that may come (saddle indices)
        self.row_kinds = None      # "ux" / "uy" / "rot" per multiplier row (see _springs)
        self.spring_scale = 0.0    # lower bound of the stabilising springs (N/mm; see _split_base)
        self._split = None         # [base A, A11 + springs, B, D, S, k] of the base last split
        self.stats = {"factorizations": 0, "factor_time_s": 0.0, "analyses": 0, "orderings_kept": 0,
                      "analysis_time_s": 0.0, "factor_nnz": 0, "krylov_iterations": 0,
                      "solves": 0, "solve_time_s": 0.0, "inexact_solves": 0}

    def _split_base(self, A: sparse.csr_matrix) -> list:
        """The blocks of a base matrix (once per base object): A11 with its stabilising springs,
        the border rows B, the dense border block D and the spring selector S."""
        if self._split is not None and self._split[0] is A:
            return self._split
        nk = A.shape[0] - self.n_border
        A11 = A[:nk, :nk]
        if not self.n_border:
            self._split = [A, A11.tocsr(), None, None, None, 0.0]
            return self._split
        B = A[nk:, :nk]
        D = np.asarray(A[nk:, nk:].todense())
        springs = self._springs(B[self.n_border - self.n_mult:]) if self.n_mult else np.zeros(0, int)
        # the springs' size: the base's largest diagonal, or ``spring_scale`` if larger (a base
        # without the nonlinear bodies' tangent, which comes as the fixed-pattern part, may be ~0)
        k = max(float(np.abs(A11.diagonal()).max()), self.spring_scale)
        S = sparse.csr_matrix((np.ones(len(springs)), (np.arange(len(springs)), springs)),
                              shape=(len(springs), nk))
        self._split = [A, (A11 + k * (S.T @ S)).tocsr(), B.tocsr(), D, S, k]
        return self._split

    def factor(self, A: sparse.spmatrix, delta: sparse.spmatrix | None = None,
               extra: UpperPart | None = None) -> None:
        """Factorise A + delta + extra = [[A11, Bᵀ], [B, D]] through its sparse block A11 only
        (``extra`` lies inside A11).

        The border (last ``n_border`` rows/columns) holds the few dense unknowns: rigid-ring
        rotations (a ring DOF couples to every node of its boundary, which wrecks a fill-reducing
        ordering) and the multipliers of the mean-motion
        rows (zero diagonal). A11 may be singular (rigid modes held only by those rows), so three
        stabilising springs k per (ux, uy, rot) row triple make A11_reg = A11 + Sᵀ k S positive
        definite; it is factorised once (:class:`fem.factor.Cholesky`: PARDISO with METIS
        nested dissection, or SuperLU with minimum degree). With B' = [B; −S],
        D' = diag(D, I/k) and Y = [y; z] (z = k S x the spring forces), the exact solution is

            (D' − B' A11_reg⁻¹ B'ᵀ) Y = [r2; 0] − B' A11_reg⁻¹ r1,   x = A11_reg⁻¹ (r1 − B'ᵀ Y):

        one triangular solve per right-hand side plus one per border column per factorisation.
        The blocks of the constant base A are split once; those of the small delta per call.
        """
        t0 = time.perf_counter()
        A = A.tocsr() if not sparse.isspmatrix_csr(A) else A
        n = A.shape[0]
        nk = n - self.n_border
        self.nk = nk
        _, A11, B, D, S, k = self._split_base(A)
        d11 = dB = dD = None
        if delta is not None and delta.nnz:
            delta = delta.tocsr()
            d11 = delta[:nk, :nk]
            if self.n_border:
                dB, dD = delta[nk:, :nk], np.asarray(delta[nk:, nk:].todense())
        hint_fn = self.pattern_hint
        hint = (lambda: sparse.csr_matrix(hint_fn())[:nk, :nk]) if hint_fn is not None else None
        self._free()
        if extra is not None and extra.n > nk:
            raise ValueError(f"the fixed-pattern part ({extra.n} rows) reaches into the border (sparse block {nk})")
        self.lu = self.pattern.factor(A11, d11, hint, extra)
        if self.n_border:
            if dB is not None:
                B, D = (B + dB).tocsr(), D + dD
            Bp = sparse.vstack([B, -S]).tocsr()
            Z = self.lu.solve(np.asarray(Bp.T.todense()))
            Dp = np.zeros((Bp.shape[0], Bp.shape[0]))
            nb = self.n_border
            Dp[:nb, :nb] = D
            Dp[nb:, nb:] = np.eye(S.shape[0]) / k
            self.B, self.Z = Bp, Z
            H = Dp - np.asarray(Bp @ Z)
            g = 1.0 / np.sqrt(np.maximum(np.abs(np.diag(H)), 1e-300))  # equilibrate (mixed units)
            self.Hg, self.Hs = g, H * g[:, None] * g[None, :]
        self.stats["factorizations"] += 1
        self.stats["factor_time_s"] += time.perf_counter() - t0
        self.stats["analyses"] = self.pattern.chol.stats["analyses"]
        self.stats["analysis_time_s"] = self.pattern.chol.stats["analysis_time_s"]
        self.stats["orderings_kept"] = self.pattern.chol.stats["orderings_kept"]
        self.stats["factor_nnz"] = self.pattern.chol.factor_nnz
        self.stats["analysis_log"] = self.pattern.log

    def _free(self) -> None:
        """Forget the numeric factor (the next solve refactorises); the analysis is kept."""
        self.lu = None

    def release(self) -> None:
        """Free the factor and the analysis (memory)."""
        self.lu = None
        self.pattern.free()

    def _springs(self, C: sparse.csr_matrix) -> np.ndarray:
        """Stabilising DOFs of the mean-motion rows, by the rows' kinds (``row_kinds``: "ux", "uy"
        or "rot" per row, consecutive rows of one curve; default: (ux, uy, rot) triples). For a
        triple: the x-DOF of largest |rot coefficient| (largest |Y|), the y-DOF of largest |rot
        coefficient| (largest |X|) and the x-DOF of smallest |rot coefficient|, which together
        restrain the curve's three rigid modes; for a lone rotation row (the translations held
        otherwise, e.g. by a tie): its DOF of largest |coefficient|."""
        m = C.shape[0]
        kinds = list(self.row_kinds) if self.row_kinds is not None else ["ux", "uy", "rot"] * (m // 3)
        if len(kinds) != m:
            raise ValueError("constraint rows must come in (ux, uy, rot) triples per curve")
        out, i = [], 0
        while i < m:
            if kinds[i:i + 3] == ["ux", "uy", "rot"]:
                ux, uy, rot = C[i], C[i + 1], C[i + 2]
                rc = dict(zip(rot.indices.tolist(), np.abs(rot.data).tolist()))
                xs = ux.indices[np.abs(ux.data) > 0]
                ys = uy.indices[np.abs(uy.data) > 0]
                rx = np.array([rc.get(j, 0.0) for j in xs])
                ry = np.array([rc.get(j, 0.0) for j in ys])
                out += [xs[np.argmax(rx)], ys[np.argmax(ry)], xs[np.argmin(rx)]]
                i += 3
            elif kinds[i] == "rot":
                out.append(C[i].indices[np.argmax(np.abs(C[i].data))])
                i += 1
            else:
                raise ValueError(f"constraint rows: a translation row ({kinds[i]}) without its curve's triple")
        return np.asarray(out)

    def _apply(self, b: np.ndarray) -> np.ndarray:
        if not self.n_border:
            return self.lu.solve(b)
        r1, r2 = b[: self.nk], b[self.nk:]
        w = self.lu.solve(r1)
        rhs = -(self.B @ w)
        rhs[: self.n_border] += r2
        Y = self.Hg * np.linalg.solve(self.Hs, self.Hg * rhs)
        x = w - self.Z @ Y
        return np.concatenate([x, Y[: self.n_border]])

    def solve(self, A: sparse.spmatrix, b: np.ndarray, delta: sparse.spmatrix | None = None,
              extra: UpperPart | None = None) -> np.ndarray:
        """x with (A + delta + extra) x = b to ``rtol``: the kept factorisation, refined by GMRES,
        or a fresh one. A: the constant base (one object over many calls), delta: its small
        change, extra: a fixed-pattern symmetric part (its values may change between calls)."""
        t0 = time.perf_counter()
        self.stats["solves"] += 1
        A = A.tocsr() if not sparse.isspmatrix_csr(A) else A
        if delta is not None and delta.nnz:
            delta = delta.tocsr()
        else:
            delta = None
        if delta is None and extra is None:
            Aop = spla.aslinearoperator(A)
        else:
            def mv(v):
                y = A @ v
                if delta is not None:
                    y += delta @ v
                if extra is not None:
                    y += extra.matvec(v)
                return y
            Aop = spla.LinearOperator(A.shape, matvec=mv, dtype=float)
        nb = np.linalg.norm(b)
        if nb == 0:
            return np.zeros_like(b)
        if self.refresh_next:
            self._free()
        self.refresh_next = False
        for attempt in range(2):
            fresh = self.lu is None
            if fresh:
                self.factor(A, delta, extra)
            x = self._apply(b)
            for k in range(3):  # at most: direct, two GMRES cycles; then a refresh
                r = b - Aop.matvec(x)
                rn = np.linalg.norm(r)
                # a factorisation of this very matrix cannot be improved by another one: accept
                # its (refined) solution down to the round-off floor ``accept``
                if rn <= self.rtol * nb or ((attempt == 1 or fresh) and rn <= self.accept * nb):
                    self.stats["inexact_solves"] += int(rn > self.rtol * nb)
                    self.stats["solve_time_s"] += time.perf_counter() - t0
                    return x
                if k == 2:
                    break
                x = self._gmres_step(Aop, r, x, nb)
                if x is None:
                    break
            if fresh:
                break
            self._free()  # refresh the factorisation on the current matrix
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
