"""Frictionless contact by an augmented Lagrangian, integrated on the slave surface by quadrature.

A :class:`ContactPair` is a slave :class:`~fem.surface.Surface` against a master that is either an
analytic rigid curve (:mod:`fem.rigid`) or another deformable P2 surface. At each slave Gauss point
q (weight w_q = Gauss weight × facet length × thickness, mm²) in the *deformed* configuration:

    g_q = (x_s − x_m)·n_m            signed normal gap (mm), > 0 open
    p_q = max(0, λ_q − ε_q g_q)       contact pressure (MPa), λ_q the multiplier, ε_q the penalty

with energy Σ w_q ⟨λ_q − ε_q g_q⟩² / (2 ε_q). Its gradient is −Gᵀ(w p) and its tangent
Gᵀ diag(w ε χ) G − Σ w p ∂²g, G the gap Jacobian (rows: points; columns: DOFs). The Uzawa update
λ ← p between Newton solves drives the penetration to zero at a finite penalty.

Deformable masters: the foot point is the closest point on the quadratic deformed master facet
(Newton in the facet parameter ξ), candidates from a KD-tree of deformed facet midpoints
(proximity search, no fixed pairing). The tangent uses the first variation of the gap exactly; the
second-variation terms of a deformable master (normal rotation, sliding of ξ) are of relative size
p/(ε·L) ~ 1e-5 here and are left out. For rigid masters the curvature term c·t⊗t is included.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import sparse
from scipy.spatial import cKDTree

from .surface import Surface, p2_line_shape, p2_line_shape_ds


@dataclass
class ContactState:
    """Evaluation of one pair at one displacement: per point arrays (nf, nq)."""

    g: np.ndarray
    p: np.ndarray
    found: np.ndarray
    normal: np.ndarray        # (2, nf, nq) master normal
    x: np.ndarray             # (2, nf, nq) deformed slave points
    master_facet: np.ndarray  # (nf, nq) index into the master surface (−1: rigid or none)
    G: sparse.csr_matrix      # (npts, ndof) gap Jacobian
    Gt: sparse.csr_matrix | None  # tangential rows (rigid curvature term)
    c: np.ndarray | None


@dataclass
class ContactPair:
    """Slave surface against a rigid analytic or a deformable master.

    Parameters
    ----------
    name : label used in reports
    slave : the slave surface
    master : a rigid master (object with ``gap``) or a :class:`Surface`
    thickness : out-of-plane thickness (mm)
    ndof : number of global DOFs
    eps : (nf, nq) or scalar penalty (MPa/mm)
    nq : Gauss points per slave facet
    search_radius : deformable masters: largest |x_s − x_m| considered (mm)
    min_opposition : deformable masters: require n_s·n_m < −min_opposition
    """

    name: str
    slave: Surface
    master: object
    thickness: float
    ndof: int
    eps: np.ndarray | float
    nq: int = 4
    search_radius: float = 0.05
    min_opposition: float = 0.2
    enabled: bool = True
    lam: np.ndarray = field(default=None)
    candidate: np.ndarray = field(default=None)

    def __post_init__(self):
        s, N, w, Xq = self.slave.quadrature(self.nq)
        self.s, self.N, self.Xq = s, N, Xq
        self.w = w * self.thickness
        shape = w.shape
        self.eps = np.broadcast_to(np.asarray(self.eps, float), shape).copy()
        if self.lam is None:
            self.lam = np.zeros(shape)
        if self.candidate is None:
            self.candidate = np.ones(shape, dtype=bool)
        nf = len(self.slave)
        # slave DOF pattern per point: (npts, 6) dofs and shape values
        d = self.slave.dofs  # (2, 3, nf)
        self._sdofs = np.broadcast_to(d.transpose(2, 1, 0)[:, None, :, :], (nf, self.nq, 3, 2)).reshape(-1, 6)
        self._sN = np.broadcast_to(N.T[None, :, :, None], (nf, self.nq, 3, 2)).reshape(-1, 6)
        self.deformable = isinstance(self.master, Surface)

    @property
    def rigid(self) -> bool:
        return not self.deformable

    # ------------------------------------------------------------------ geometry
    def slave_points(self, u: np.ndarray) -> np.ndarray:
        """(2, nf, nq) deformed slave Gauss points (mm)."""
        xs = self.slave.deformed_nodes(u)  # (2, 3, nf)
        return np.einsum("cif,iq->cfq", xs, self.N)

    def _rows(self, nrm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Slave part of the Jacobian rows for per-point vectors nrm (2, npts)."""
        vals = (self._sN.reshape(-1, 3, 2) * nrm.T[:, None, :]).reshape(-1, 6)
        return self._sdofs, vals

    def evaluate(self, u: np.ndarray) -> ContactState:
        x = self.slave_points(u)
        shape = x.shape[1:]
        npts = x[0].size
        xf = x.reshape(2, -1)
        mfac = -np.ones(npts, dtype=np.int64)
        Gt = cval = None
        if self.rigid:
            g, n, c = self.master.gap(xf)
            found = np.ones(npts, dtype=bool)
            cols, vals = self._rows(n)
            rows = np.repeat(np.arange(npts), 6)
            G = sparse.csr_matrix((vals.ravel(), (rows, cols.ravel())), shape=(npts, self.ndof))
            t = np.stack([-n[1], n[0]])
            tc, tv = self._rows(t)
            Gt = sparse.csr_matrix((tv.ravel(), (rows, tc.ravel())), shape=(npts, self.ndof))
            cval = np.asarray(c) * np.ones(npts)
        else:
            g, n, found, mfac, xi = self._project(u, xf)
            cols, vals = self._rows(n)
            M = self.master
            Nm = p2_line_shape(xi)  # (3, npts)
            mf = np.where(found, mfac, 0)
            mdofs = M.dofs[:, :, mf].transpose(2, 1, 0).reshape(-1, 6)  # (npts, 6): node-major, comp
            mvals = -(Nm.T[:, :, None] * n.T[:, None, :]).reshape(-1, 6)
            allc = np.hstack([cols, mdofs])
            allv = np.hstack([vals, mvals]) * found[:, None]
            rows = np.repeat(np.arange(npts), 12)
            G = sparse.csr_matrix((allv.ravel(), (rows, allc.ravel())), shape=(npts, self.ndof))
        g = np.where(found, g, np.inf).reshape(shape)
        ok = found.reshape(shape) & self.candidate & self.enabled
        p = np.where(ok, np.maximum(0.0, self.lam - self.eps * np.where(ok, g, 0.0)), 0.0)
        return ContactState(g=g, p=p, found=found.reshape(shape), normal=n.reshape(2, *shape), x=x,
                            master_facet=mfac.reshape(shape), G=G, Gt=Gt, c=cval)

    def _project(self, u: np.ndarray, xf: np.ndarray, k: int = 4):
        """Closest points of slave points xf (2, n) on the deformed master facets."""
        M = self.master
        xm = M.deformed_nodes(u)  # (2, 3, nfm)
        mid = xm[:, 2, :]
        Lmax = float(np.max(np.linalg.norm(xm[:, 1] - xm[:, 0], axis=0)))
        tree = cKDTree(mid.T)
        k = min(k, mid.shape[1])
        dist, idx = tree.query(xf.T, k=k, distance_upper_bound=self.search_radius + Lmax)
        if k == 1:
            dist, idx = dist[:, None], idx[:, None]
        npts = xf.shape[1]
        valid = np.isfinite(dist)
        idc = np.where(valid, idx, 0)
        P = xm[:, :, idc]  # (2, 3, npts, k)
        xs = xf[:, :, None]
        xi = np.full(idc.shape, 0.5)
        d2N = np.array([4.0, 4.0, -8.0])
        for _ in range(8):
            N = p2_line_shape(xi)
            dN = p2_line_shape_ds(xi)
            xm_ = np.einsum("cipk,ipk->cpk", P, N)
            t_ = np.einsum("cipk,ipk->cpk", P, dN)
            tt = np.einsum("cipk,i->cpk", P, d2N)
            r = xm_ - xs
            f = np.sum(r * t_, axis=0)
            df = np.sum(t_ * t_, axis=0) + np.sum(r * tt, axis=0)
            xi = np.clip(xi - f / df, 0.0, 1.0)
        N = p2_line_shape(xi)
        dN = p2_line_shape_ds(xi)
        xm_ = np.einsum("cipk,ipk->cpk", P, N)
        t_ = np.einsum("cipk,ipk->cpk", P, dN)
        t_ = t_ / np.linalg.norm(t_, axis=0)
        sg = M.sign[idc]
        nm = np.stack([t_[1], -t_[0]]) * sg
        r = xs - xm_
        d = np.linalg.norm(r, axis=0)
        # slave normal (reference, rotated little): opposition test
        ns = np.repeat(self.slave.normal[:, :, None], self.nq, axis=2).reshape(2, -1)
        opp = np.sum(ns[:, :, None] * nm, axis=0) < -self.min_opposition
        ok = valid & opp & (d <= self.search_radius)
        dd = np.where(ok, d, np.inf)
        j = np.argmin(dd, axis=1)
        ar = np.arange(npts)
        found = np.isfinite(dd[ar, j])
        n = nm[:, ar, j]
        g = np.sum(r[:, ar, j] * n, axis=0)
        return g, n, found, np.where(found, idc[ar, j], -1), xi[ar, j]

    # ------------------------------------------------------------------ algebra
    def forces_and_tangent(self, st: ContactState) -> tuple[np.ndarray, sparse.csr_matrix]:
        """Contact force on the DOFs Gᵀ(w p) (N) and the tangent (N/mm)."""
        wp = (self.w * st.p).ravel()
        f = st.G.T @ wp
        act = (st.p > 0).ravel()
        D = sparse.diags((self.w * self.eps).ravel() * act)
        Kc = st.G.T @ D @ st.G
        if st.Gt is not None:
            Kc = Kc - st.Gt.T @ sparse.diags(wp * st.c) @ st.Gt
        return f, Kc.tocsr()

    def uzawa(self, st: ContactState) -> None:
        """λ ← p at every point (multipliers of the next Newton solve)."""
        self.lam = st.p.copy()

    def penetration(self, st: ContactState) -> float:
        """Largest penetration max(−g) over points that carry pressure or are candidates (mm)."""
        ok = st.found & self.candidate & self.enabled
        if not ok.any():
            return 0.0
        return float(max(0.0, -np.min(np.where(ok, st.g, np.inf))))

    def force_vector(self, st: ContactState) -> np.ndarray:
        """(2,) resultant contact force on the slave (N)."""
        return np.array([np.sum(self.w * st.p * st.normal[0]), np.sum(self.w * st.p * st.normal[1])])

    def torque(self, st: ContactState) -> float:
        """Moment about the origin of the contact forces on the slave (N·mm)."""
        fx, fy = self.w * st.p * st.normal[0], self.w * st.p * st.normal[1]
        return float(np.sum(st.x[0] * fy - st.x[1] * fx))
