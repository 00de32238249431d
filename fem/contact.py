"""Frictionless contact by an augmented Lagrangian, integrated on the slave surface by quadrature.

A :class:`ContactPair` is a slave :class:`~fem.surface.Surface` against a master that is either an
analytic rigid curve (:mod:`fem.rigid`) or another deformable P2 surface. Mortar-like
segment-to-segment integration: at each slave Gauss point q (weight w_q = Gauss weight × |dX/ds| ×
thickness, mm²) the signed normal gap in the *deformed* configuration is

    g_q = (x_s − x_m)·n_m            (mm), > 0 open,

and the constraints are the weighted gaps of the slave vertices j, with piecewise-linear
multiplier shapes φ_j (P1 multipliers against the P2 displacement trace):

    G_j = Σ_q w_q φ_j(q) g_q,  D_j = Σ_q w_q φ_j(q),  ĝ_j = G_j / D_j
    P_j = max(0, Λ_j − ε ĝ_j)        nodal pressure (MPa), Λ_j the multiplier, ε the penalty

with the sums over the points that have a master point in reach (a point with none drops out of
its nodes' gap and weight; a node with no such point is open), and energy
Σ_j D_j ⟨Λ_j − ε ĝ_j⟩² / (2ε). The contact traction is the interpolated pressure
p(s) = Σ_j P_j φ_j(s) (continuous, ≥ 0, no lumping to nodes; zero where no master is found), the
force −Σ_q w_q p_q ∂g_q/∂u, the tangent Σ_j (ε/D_j) ∂G_jᵀ∂G_j (the first variation only, see
below). Pointwise penalties at every Gauss point
over-constrain the P2 trace (measured: ±13 % saw-tooth pressure in the shrink-fit test on
non-matching meshes; P2 multipliers still ±4 %; P1 multipliers: see tests/test_fem_contact.py). The Uzawa update Λ ← P between Newton solves drives the
penetration to zero at a finite penalty.

Deformable masters: the foot point is the closest point on the quadratic deformed master facet
(Newton in the facet parameter ξ), candidates from a KD-tree of deformed facet midpoints
(proximity search, no fixed pairing). The tangent uses the first variation of the gap exactly and
leaves out the second-variation terms −Σ_q w_q p_q ∂²g_q (normal rotation and sliding of ξ on a
deformable master; the curvature term −w·p·c·t⊗t of a rigid one), so it is not the consistent
tangent: those terms are of relative size p·κ/ε ~ 1e-7 against the penalty term at convergence,
and in the first iterations of an increment, where the penetration (and so p) is still large, the
curvature term makes the tangent of a thin ring indefinite (the linearised ring "buckles" under
the trial pressure) and Newton cycles.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import sparse
from scipy.spatial import cKDTree

from .surface import Surface, p2_line_shape


@dataclass
class ContactState:
    """Evaluation of one pair at one displacement: per point arrays (nf, nq)."""

    g: np.ndarray             # (nf, nq) pointwise gap (inf where no master found)
    p: np.ndarray             # (nf, nq) interpolated pressure at the points (MPa)
    found: np.ndarray
    gn: np.ndarray            # (nn,) nodal weighted gap ĝ (mm)
    pn: np.ndarray            # (nn,) nodal pressure P (MPa)
    node_ok: np.ndarray       # (nn,) node active candidate (found, candidate, enabled)
    normal: np.ndarray        # (2, nf, nq) master normal
    x: np.ndarray             # (2, nf, nq) deformed slave points
    master_facet: np.ndarray  # (nf, nq) index into the master surface (−1: rigid or none)
    G: sparse.csr_matrix      # (npts, ndof) gap Jacobian (zero rows where no master was found)
    dn: np.ndarray            # (nn,) node weight D_j over the points with a master (mm²)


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
    eps : (nn,) or scalar penalty per slave node (MPa/mm)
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
    pressure_modulus: float = 0.0  # E* of the pressure-error check (MPa; 0: off), see pressure_error
    lam: np.ndarray = field(default=None)
    candidate: np.ndarray = field(default=None)
    mirror: np.ndarray | None = None   # half-turn DOF permutation: the slave is one half (see forces_and_tangent)

    def __post_init__(self):
        s, N, w, Xq = self.slave.quadrature(self.nq)
        self.s, self.N, self.Xq = s, N, Xq
        self.w = w * self.thickness
        nf = len(self.slave)
        # multiplier nodes: the slave facets' end vertices, piecewise-linear multiplier shapes
        # φ0 = 1 − s, φ1 = s (a P1 multiplier against the P2 trace: stable, and p ≥ 0 everywhere)
        xd = self.slave.dofs[0, :2]  # (2, nf) x-DOF identifies a vertex node
        self.node_xdof, inv = np.unique(xd.ravel(), return_inverse=True)
        self.node_of = inv.reshape(2, nf)
        nn = self.node_xdof.size
        Phi = np.stack([1.0 - s, s])  # (2, nq)
        rows = np.broadcast_to(self.node_of[:, :, None], (2, nf, self.nq)).ravel()
        cols = np.broadcast_to(np.arange(nf * self.nq).reshape(1, nf, self.nq), (2, nf, self.nq)).ravel()
        vals = (Phi[:, None, :] * self.w[None, :, :]).ravel()
        self.W = sparse.csr_matrix((vals, (rows, cols)), shape=(nn, nf * self.nq))
        self.D = np.asarray(self.W.sum(axis=1)).ravel()
        self.Nt = sparse.csr_matrix((np.broadcast_to(Phi[:, None, :], (2, nf, self.nq)).ravel(),
                                     (cols, rows)), shape=(nf * self.nq, nn))  # p_q = Nt @ P
        self.eps = np.broadcast_to(np.asarray(self.eps, float), (nn,)).copy()
        self.eps0 = self.eps.copy()
        if self.lam is None:
            self.lam = np.zeros(nn)
        if self.candidate is None:
            self.candidate = np.ones(nn, dtype=bool)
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
        """The pair's state at u. A pair switched off (``enabled`` false) is not searched: no
        point has a master, every node is open (its forces and tangent are zero either way)."""
        x = self.slave_points(u)
        shape = x.shape[1:]
        npts = x[0].size
        xf = x.reshape(2, -1)
        mfac = -np.ones(npts, dtype=np.int64)
        if not self.enabled:
            nn = self.node_xdof.size
            return ContactState(g=np.full(shape, np.inf), p=np.zeros(shape), found=np.zeros(shape, bool),
                                gn=np.full(nn, self.search_radius), pn=np.zeros(nn), node_ok=np.zeros(nn, bool),
                                normal=np.zeros((2,) + shape), x=x, master_facet=mfac.reshape(shape),
                                G=sparse.csr_matrix((npts, self.ndof)), dn=np.zeros(nn))
        if self.rigid:
            g, n, _ = self.master.gap(xf)
            found = np.ones(npts, dtype=bool)
            cols, vals = self._rows(n)
            rows = np.repeat(np.arange(npts), 6)
            G = sparse.csr_matrix((vals.ravel(), (rows, cols.ravel())), shape=(npts, self.ndof))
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
        # a point with no master in reach drops out of its nodes' weighted gaps and weights (it
        # neither opens nor closes them); a node with none left is open (gap = search radius)
        dn = self.W @ found.astype(float)
        nfound = dn > 0
        gsum = self.W @ np.where(found, g, 0.0)
        gn = np.where(nfound, gsum / np.where(nfound, dn, 1.0), self.search_radius)
        ok = nfound & self.candidate & self.enabled
        pn = np.where(ok, np.maximum(0.0, self.lam - self.eps * gn), 0.0)
        p = ((self.Nt @ pn) * found).reshape(shape)  # no traction where no master
        return ContactState(g=np.where(found, g, np.inf).reshape(shape), p=p, found=found.reshape(shape),
                            gn=gn, pn=pn, node_ok=ok, normal=n.reshape(2, *shape), x=x,
                            master_facet=mfac.reshape(shape), G=G, dn=dn)

    # nearest samples per point and size class of the first query (then ×4 where incomplete): 8
    # timed fastest of 4, 6, 8 on the loaded default dca160 (0.36, 0.34, 0.30 s per projection)
    K_FIRST = 8

    def _samples(self, xm: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float]]:
        """Points that represent the deformed master facets xm (2, 3, nfm) for the proximity
        search, in classes of piece size: each facet cut into pieces no longer than h = max(median
        facet chord, search radius / 4), a sample at the centre of each piece; the samples grouped
        by their piece's half chord r in factors of 8 below the largest (four classes at most).
        Returns per class the samples (2, ns), their facet and facet parameter ξ (ns,), and its
        ``reach``, a bound of the distance from a sample to any point of its piece (the class's
        largest r, +5 % for the arc's bulge; the pieces are equal in ξ, so equal in chord while
        the facet's midpoint node stays near its centre). The classes keep the completeness margin local: on
        dca160's default mesh the 1 µm flank-contact cores sit beside 25 µm facets, and one margin
        for all needed hundreds of samples per loaded flank point (2 s per projection instead of
        0.3 s)."""
        L = np.linalg.norm(xm[:, 1] - xm[:, 0], axis=0)
        h = max(float(np.median(L)), 0.25 * self.search_radius)
        npc = np.maximum(1, np.ceil(L / h)).astype(np.int64)
        fac = np.repeat(np.arange(L.size), npc)
        i = np.arange(fac.size) - np.repeat(np.cumsum(npc) - npc, npc)
        xi = (i + 0.5) / npc[fac]
        pts = np.einsum("cif,if->cf", xm[:, :, fac], p2_line_shape(xi))
        r = 1.05 * 0.5 * (L / npc)[fac]
        cls = np.minimum(np.floor(np.log(r.max() / np.maximum(r, 1e-300)) / np.log(8.0)), 3).astype(int)
        return [(pts[:, m], fac[m], xi[m], float(r[m].max())) for m in (cls == c for c in range(4)) if m.any()]

    def _project(self, u: np.ndarray, xf: np.ndarray):
        """Closest points of slave points xf (2, n) on the deformed master facets.

        Returns (g, n, found, facet, ξ) per point. Candidates are the facets of the nearest
        samples of each size class (:meth:`_samples`, a KD-tree per class), and the set is
        checked for completeness: every point of a facet lies within its class's ``reach`` of
        one of its samples, so a facet left out cannot be closer than the class's k-th sample
        distance minus ``reach``. Points where that bound does not exclude a closer facet (or,
        with none found, one within the search radius) are queried again with 4× the samples,
        until it does: on a graded master (0.2 µm facets of a tip-contact core beside 25 µm ones)
        the nearest facet midpoints can all be small facets while the foot point lies on the
        large one."""
        M = self.master
        xm = M.deformed_nodes(u)  # (2, 3, nfm)
        classes = [(cKDTree(p.T), f, x, r) for p, f, x, r in self._samples(xm)]
        npts = xf.shape[1]
        ns_all = np.repeat(self.slave.normal[:, :, None], self.nq, axis=2).reshape(2, -1)
        g_out, n_out = np.zeros(npts), -ns_all.copy()
        found_out, m_out, xi_out = np.zeros(npts, bool), -np.ones(npts, np.int64), np.zeros(npts)
        todo = np.arange(npts)
        k = self.K_FIRST
        while todo.size:
            q = []    # per class: distances, facets, ξ0 of the k nearest samples, and the class's reach
            for tree, fac, xis, r in classes:
                kc = min(k, fac.size)
                dist, idx = tree.query(xf[:, todo].T, k=kc, distance_upper_bound=self.search_radius + r)
                if kc == 1:
                    dist, idx = dist[:, None], idx[:, None]
                ic = np.minimum(idx, fac.size - 1)
                q.append((dist, np.where(np.isfinite(dist), fac[ic], 0), xis[ic], r, kc < fac.size))
            dist = np.hstack([d for d, *_ in q])
            # only the points with a master facet in reach are projected (a third of the flank points
            # of dca160: the rest face open tooth spaces)
            has = np.isfinite(dist).any(axis=1)
            rows = todo[has]
            if rows.size == 0:
                break
            found, g, n, mf, xi, d = self._best_foot(
                xm, xf[:, rows], dist[has], np.hstack([c for _, c, *_ in q])[has], ns_all[:, rows],
                np.hstack([x for _, _, x, *_ in q])[has], np.concatenate([np.full(d.shape[1], r) for d, _, _, r, _ in q]))
            # complete: in every class the k-th sample is so far that no facet left out can be
            # closer than the point's foot point (or, with none found, within the search radius)
            bound = np.where(found, d, self.search_radius)
            more = np.zeros(rows.size, bool)
            for dc, _, _, r, can in q:
                last = dc[has, -1]
                more |= can & np.isfinite(last) & (last < bound + r)
            done = rows[~more]
            found_out[done] = found[~more]
            n_out[:, done[found[~more]]] = n[:, ~more][:, found[~more]]
            g_out[done] = g[~more]
            m_out[done] = np.where(found[~more], mf[~more], -1)
            xi_out[done] = xi[~more]
            todo = rows[more]
            k *= 4
        return g_out, n_out, found_out, m_out, xi_out

    def _best_foot(self, xm, xs, dist, cand, ns, xi0, reach):
        """:meth:`_foot` on the candidates that can hold the nearest point: a candidate whose
        lower bound (its sample distance − its class ``reach`` (per column)) exceeds the nearest
        sample's distance cannot beat that sample's facet; the points whose result a dropped
        candidate could still improve (the nearest facets do not oppose the slave) are redone
        with all their candidates. Exact, and on the loaded default dca160 ≈ 4× fewer pairs."""
        lb = dist - reach[None, :]
        keep = np.isfinite(dist) & (lb <= np.min(dist, axis=1, keepdims=True))
        out = list(self._foot(xm, xs, np.where(keep, dist, np.inf), cand, ns, xi0))
        found, d = out[0], out[5]
        lb_out = np.min(np.where(~keep & np.isfinite(dist), lb, np.inf), axis=1)
        redo = np.flatnonzero(lb_out < np.where(found, d, self.search_radius))
        if redo.size:
            again = self._foot(xm, xs[:, redo], dist[redo], cand[redo], ns[:, redo], xi0[redo])
            for o, a in zip(out, again):
                o[..., redo] = a
        return tuple(out)

    def _foot(self, xm: np.ndarray, xs: np.ndarray, dist: np.ndarray, idx: np.ndarray, ns: np.ndarray,
              xi0: np.ndarray):
        """The best foot point of points xs (2, nr) among their candidate facets idx (nr, k)
        (``dist`` inf: no candidate): Newton on the foot-point condition (x_m(ξ) − x_s)·t(ξ) = 0
        in ξ ∈ [0, 1] from the candidate sample's ξ0, then the nearer of it and the facet's two
        ends (the squared distance on a facet is smallest at a stationary point or an end, and
        Newton may stop at a maximum or be clipped); a candidate counts if its normal opposes the
        slave's (n_s·n_m < −min_opposition) and it lies within the search radius. Returns found,
        g, n, facet, ξ, distance per point. The facet is the quadratic x(ξ) = a + bξ + cξ²
        (a = x0, b = 4x_mid − 3x0 − x1, c = 2(x0 + x1 − 2x_mid)), evaluated per (point,
        candidate) pair of the valid ones only."""
        M = self.master
        nr, k = idx.shape
        valid = np.isfinite(dist)
        pv, cv = np.nonzero(valid)            # the valid (point, candidate) pairs
        fv = idx[pv, cv]
        x0, x1, x2 = xm[:, 0, fv], xm[:, 1, fv], xm[:, 2, fv]
        a = x0 - xs[:, pv]                    # relative to the slave point
        b = 4.0 * x2 - 3.0 * x0 - x1
        c = 2.0 * (x0 + x1 - 2.0 * x2)
        xi = xi0[pv, cv].copy()
        act = np.arange(xi.size)
        for _ in range(12):   # Newton on the pairs still moving (a quadratic facet: a few iterations)
            if act.size == 0:
                break
            s_ = xi[act]
            aa, bb, cc = a[:, act], b[:, act], c[:, act]
            t0, t1 = bb[0] + 2 * cc[0] * s_, bb[1] + 2 * cc[1] * s_
            r0 = aa[0] + s_ * (bb[0] + s_ * cc[0])
            r1 = aa[1] + s_ * (bb[1] + s_ * cc[1])
            f = r0 * t0 + r1 * t1
            df = t0 * t0 + t1 * t1 + 2 * (r0 * cc[0] + r1 * cc[1])
            step = np.where(df > 0, f / np.where(df > 0, df, 1.0), np.sign(f) * 0.5)  # not convex: towards the descent end
            new = np.clip(s_ - step, 0.0, 1.0)
            moving = np.abs(new - s_) >= 1e-12
            xi[act] = new
            act = act[moving]

        def rel(s_):   # x(ξ) − x_s
            return a + s_ * (b + s_ * c)

        d2 = np.stack([np.sum(rel(xi) ** 2, axis=0), np.sum(a ** 2, axis=0), np.sum(rel(1.0) ** 2, axis=0)])
        xi = np.choose(np.argmin(d2, axis=0), [xi, 0.0, 1.0])
        r = -rel(xi)                           # x_s − x_m
        t_ = b + 2 * c * xi
        t_ = t_ / np.linalg.norm(t_, axis=0)
        nm = np.stack([t_[1], -t_[0]]) * M.sign[fv]
        d = np.linalg.norm(r, axis=0)
        opp = np.sum(ns[:, pv] * nm, axis=0) < -self.min_opposition
        ok = opp & (d <= self.search_radius)
        dd = np.full((nr, k), np.inf)
        dd[pv[ok], cv[ok]] = d[ok]
        j = np.argmin(dd, axis=1)
        ar = np.arange(nr)
        found = np.isfinite(dd[ar, j])
        pos = np.full((nr, k), -1, dtype=np.int64)
        pos[pv, cv] = np.arange(pv.size)
        sel = pos[ar, j]
        sel_ok = np.where(found, sel, 0)
        n = np.where(found, nm[:, sel_ok], 0.0)
        g = np.where(found, np.sum(r[:, sel_ok] * nm[:, sel_ok], axis=0), 0.0)
        facet = np.where(found, fv[sel_ok], 0)
        xi_out = np.where(found, xi[sel_ok], 0.0)
        return found, g, n, facet, xi_out, np.where(found, d[sel_ok], np.inf)

    # ------------------------------------------------------------------ algebra
    def forces_and_tangent(self, st: ContactState) -> tuple[np.ndarray, sparse.csr_matrix]:
        """Contact force on the DOFs Gᵀ(w p) (N, :meth:`force`) and the tangent (N/mm)."""
        act = st.pn > 0
        GW = (self.W[act] @ st.G).tocsr()  # ∂G_j/∂u of active nodes (unfound points: zero rows)
        Kc = (GW.T @ sparse.diags(self.eps[act] / st.dn[act]) @ GW).tocsr()
        return self.force(st), (self._turned_matrix(Kc) if self.mirror is not None else Kc)

    def force(self, st: ContactState) -> np.ndarray:
        """Contact force on the DOFs Gᵀ(w p) (N), without the tangent."""
        f = st.G.T @ (self.w * st.p).ravel()
        return self._with_turned(f) if self.mirror is not None else f

    # ------------------------------------------------------------------ the half-turn model
    # With ``mirror`` (π, the permutation of the DOFs that the half turn R_π: X → −X induces; a
    # displacement field is point-symmetric when u[π] = −u) the slave surface is one half of a
    # point-symmetric one, and the state is point-symmetric: the other half's points carry the
    # turned forces. The whole surface's force is then f + S f, (S f)[π] = −f, and its tangent
    # K + S K S = K + P K Pᵀ (S = −P): what the half gives, completed exactly, at half the
    # projection cost. The node-level state (multipliers, candidates, penalties) is the half's.
    def _with_turned(self, f: np.ndarray) -> np.ndarray:
        out = f.copy()
        out[self.mirror] -= f
        return out

    def _turned_matrix(self, K: sparse.csr_matrix) -> sparse.csr_matrix:
        c = K.tocoo()
        T = sparse.csr_matrix((c.data, (self.mirror[c.row], self.mirror[c.col])), shape=K.shape)
        return (K + T).tocsr()

    def potential_pattern(self, st: ContactState) -> sparse.csr_matrix | None:
        """The tangent's pattern (values not meaningful) with every node that has a master point
        and is a candidate active: a superset of the active set's couplings at this geometry."""
        if not self.enabled:
            return None
        GW = (self.W[(st.dn > 0) & self.candidate] @ st.G).tocsr()
        GW.data[:] = 1.0
        P = (GW.T @ GW).tocsr()
        return self._turned_matrix(P) if self.mirror is not None else P

    def insert(self, u: np.ndarray, tol: float) -> int:
        """Switch the pair on with the insertion rule: a slave node is a candidate iff its weighted
        gap at ``u`` is ≥ −tol (mm). Returns the number of nodes excluded (deeper than tol)."""
        self.enabled = True
        self.candidate = np.ones_like(self.candidate)
        st = self.evaluate(u)
        near = (self.W @ st.found.ravel().astype(float)) > 0
        self.candidate = ~near | (st.gn >= -tol)
        return int(np.sum(~self.candidate))

    def readmit(self, st: ContactState) -> int:
        """Nodes excluded at insertion (``insert``) whose weighted gap has opened (ĝ ≥ 0, with a
        master point in reach) become candidates again: they no longer start inside the master, so
        they may touch it later like any other node. Returns how many came back."""
        back = ~self.candidate & (st.dn > 0) & (st.gn >= 0)
        self.candidate = self.candidate | back
        return int(back.sum())

    def uzawa(self, st: ContactState) -> None:
        """Λ ← P at every slave node (multipliers of the next Newton solve)."""
        self.lam = st.pn.copy()

    @property
    def h_node(self) -> np.ndarray:
        """(nn,) slave length (mm) carried by each multiplier node: D_j / thickness (all its points)."""
        return self.D / self.thickness

    def pressure_error(self, st: ContactState) -> float:
        """Pressure that the remaining penetration stands for, relative to the pair's peak pressure:
        max_j (E*·δ_j / h_j) / max_j P_j over the active nodes, δ_j = max(0, −ĝ_j), E* =
        ``pressure_modulus`` (0: not checked, returns 0).

        E*/h_j is the stiffness of closing a gap over one slave facet, an upper bound of a resolved
        contact's own stiffness E*/a (a: half-width ≥ several facets), so the bound holds for the
        contact's pressure. The absolute penetration bound does not: a penetration δ widens a Hertz
        contact as a² → a² + 2Rδ, so at δ = 0.05 µm on dca160's 0.03 mm tip round (a ≈ 1.6 µm) the
        peak pressure falls by about a third (measured on the precise design: 1791 MPa at 0.047 µm
        against 2913 MPa with this check met, docs/fem.md)."""
        if self.pressure_modulus <= 0.0:
            return 0.0
        act = st.node_ok & (st.pn > 0)
        if not act.any():
            return 0.0
        pen = np.maximum(0.0, -st.gn[act])
        return float(np.max(self.pressure_modulus * pen / self.h_node[act]) / np.max(st.pn[act]))

    def open_pressure(self, st: ContactState) -> float:
        """Largest gap (mm) at a node that carries pressure (complementarity violation)."""
        m = st.node_ok & (st.pn > 0)
        return float(max(0.0, np.max(st.gn[m]))) if m.any() else 0.0

    def penetration(self, st: ContactState) -> float:
        """Largest penetration max(−ĝ_j) over candidate slave nodes (mm)."""
        if not st.node_ok.any():
            return 0.0
        return float(max(0.0, -np.min(st.gn[st.node_ok])))

    def force_vector(self, st: ContactState) -> np.ndarray:
        """(2,) resultant contact force on the slave (N)."""
        return np.array([np.sum(self.w * st.p * st.normal[0]), np.sum(self.w * st.p * st.normal[1])])

    def torque(self, st: ContactState) -> float:
        """Moment about the origin of the contact forces on the slave (N·mm)."""
        fx, fy = self.w * st.p * st.normal[0], self.w * st.p * st.normal[1]
        return float(np.sum(st.x[0] * fy - st.x[1] * fx))
