"""Kinematic constraints: u = T q + u_D(t), and linear rows C u = 0 held by Lagrange multipliers.

- prescribed DOFs (value × load factor), rigid rings (DOFs slaved to one rotation θ about the
  origin, small rotation: u = θ·(−Y, X)) and ties (u_s = c·u_m, e.g. an antipodal pair of a body
  whose solution has the 180° symmetry u(−X) = −u(X)) are eliminated through the sparse map T;
- a few dense linear functionals (mean rigid rotation / translation of a curve) are rows of C,
  enforced exactly by multipliers in the Newton saddle system.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import sparse


@dataclass
class DofMap:
    """u = T q + t·u_D; rows C u = 0; ``extra`` names the non-nodal columns of q (e.g. θ_cs)."""

    T: sparse.csr_matrix
    u_D: np.ndarray
    C: sparse.csr_matrix
    row_names: list[str]
    extra: dict[str, int]
    tied: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # DOFs of ties (both ends)

    @property
    def nq(self) -> int:
        return self.T.shape[1]

    def Cq(self) -> sparse.csr_matrix:
        return (self.C @ self.T).tocsr()


@dataclass
class ConstraintBuilder:
    """Collects prescribed DOFs, rigid rings and mean-motion rows, then builds a :class:`DofMap`."""

    ndof: int
    _fixed: dict = field(default_factory=dict)
    _ring: list = field(default_factory=list)
    _rows: list = field(default_factory=list)
    _ties: list = field(default_factory=list)

    def prescribe(self, dofs: np.ndarray, values: np.ndarray | float = 0.0) -> None:
        """u[dofs] = t·values (mm)."""
        dofs = np.asarray(dofs).ravel()
        vals = np.broadcast_to(np.asarray(values, float), dofs.shape)
        self._fixed.update(zip(dofs.tolist(), vals.tolist()))

    def rigid_ring(self, name: str, dofs: np.ndarray, X: np.ndarray) -> None:
        """Slave the (2, n) DOFs at reference points X (2, n) to a ring rotation θ named ``name``."""
        self._ring.append((name, np.asarray(dofs), np.asarray(X, float)))

    def tie(self, slave: np.ndarray, master: np.ndarray, coef: float = -1.0) -> None:
        """u[slave] = coef·u[master], DOF by DOF (the masters must stay free DOFs; a DOF is the
        slave of one tie at most)."""
        s, m = np.asarray(slave, dtype=np.int64).ravel(), np.asarray(master, dtype=np.int64).ravel()
        if s.shape != m.shape:
            raise ValueError("tie: slave and master DOF arrays differ in size")
        self._ties.append((s, m, np.full(s.size, float(coef))))

    def row(self, name: str, dofs: np.ndarray, coefs: np.ndarray) -> None:
        """Linear constraint Σ coefs·u[dofs] = 0 (duplicate DOFs are summed)."""
        self._rows.append((name, np.asarray(dofs).ravel(), np.asarray(coefs, float).ravel()))

    def build(self) -> DofMap:
        N = self.ndof
        kind = np.zeros(N, dtype=np.int8)  # 0 free, 1 prescribed, 2 ring, 3 tied
        uD = np.zeros(N)
        if self._fixed:
            fd = np.fromiter(self._fixed.keys(), dtype=np.int64)
            kind[fd] = 1
            uD[fd] = np.fromiter(self._fixed.values(), dtype=float)
        ring_rows, ring_cols, ring_vals = [], [], []
        extra = {}
        for _, dofs, _ in self._ring:
            kind[dofs.ravel()] = 2
        if self._ties:
            ts = np.concatenate([t[0] for t in self._ties])
            tm = np.concatenate([t[1] for t in self._ties])
            tc = np.concatenate([t[2] for t in self._ties])
            if np.unique(ts).size != ts.size:
                raise ValueError("a DOF is the slave of two ties")
            if np.any(kind[ts] != 0):
                raise ValueError("a tie's slave DOF is prescribed or on a rigid ring")
            kind[ts] = 3
            if np.any(kind[tm] != 0):
                raise ValueError("a tie's master DOF must be free (not prescribed, ring or tied)")
        free = np.flatnonzero(kind == 0)
        ncol = free.size
        for name, dofs, X in self._ring:
            extra[name] = ncol
            ring_rows += [dofs[0], dofs[1]]
            ring_vals += [-X[1], X[0]]
            ring_cols += [np.full(dofs.shape[1], ncol)] * 2
            ncol += 1
        if self._ties:
            col_of = np.full(N, -1, dtype=np.int64)
            col_of[free] = np.arange(free.size)
            ring_rows.append(ts)
            ring_cols.append(col_of[tm])
            ring_vals.append(tc)
        rows = np.concatenate([free] + [np.asarray(r).ravel() for r in ring_rows])
        cols = np.concatenate([np.arange(free.size)] + [np.asarray(c).ravel() for c in ring_cols])
        vals = np.concatenate([np.ones(free.size)] + [np.asarray(v).ravel() for v in ring_vals])
        T = sparse.csr_matrix((vals, (rows, cols)), shape=(N, ncol))
        if self._rows:
            r = np.concatenate([np.full(d.size, i) for i, (_, d, _) in enumerate(self._rows)])
            c = np.concatenate([d for _, d, _ in self._rows])
            v = np.concatenate([k for _, _, k in self._rows])
            C = sparse.csr_matrix((v, (r, c)), shape=(len(self._rows), N))
        else:
            C = sparse.csr_matrix((0, N))
        tied = np.unique(np.concatenate([ts, tm])) if self._ties else np.zeros(0, dtype=np.int64)
        return DofMap(T, uD, C, [n for n, _, _ in self._rows], extra, tied)


def mean_motion_rows(builder: ConstraintBuilder, surface, prefix: str, translation: bool = True,
                     rotation: bool = True) -> None:
    """Hold the mean translation (∫u ds = 0) and/or mean rotation (∫X×u ds = 0) of a curve."""
    rows = surface.curve_integral_rows()
    if translation:
        builder.row(f"{prefix}.ux", *rows["ux"])
        builder.row(f"{prefix}.uy", *rows["uy"])
    if rotation:
        builder.row(f"{prefix}.rot", *rows["rot"])
