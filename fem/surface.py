"""Quadrature on boundary curves: traces of the P2 displacement on straight mesh facets.

A facet f with end vertices (v0, v1) carries three P2 nodes: v0, v1 and its midpoint. On the facet
parameter s ∈ [0, 1] the trace shape functions are N0 = (1−s)(1−2s), N1 = s(2s−1), Nm = 4s(1−s);
the reference geometry is straight, X(s) = (1−s)X0 + sX1 (mm).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import Model


def p2_line_shape(s: np.ndarray) -> np.ndarray:
    """(3, ...) trace shape functions (v0, v1, mid) at s."""
    s = np.asarray(s, dtype=float)
    return np.stack([(1 - s) * (1 - 2 * s), s * (2 * s - 1), 4 * s * (1 - s)])


def p2_line_shape_ds(s: np.ndarray) -> np.ndarray:
    """(3, ...) dN/ds."""
    s = np.asarray(s, dtype=float)
    return np.stack([4 * s - 3, 4 * s - 1, 4 - 8 * s])


@dataclass
class Surface:
    """Facets of one curve group with their P2 DOFs and an outward orientation.

    Attributes
    ----------
    facets : (nf,) mesh facet indices
    X : (2, 3, nf) reference coordinates of the nodes (v0, v1, mid) (mm)
    dofs : (2, 3, nf) global DOFs (component, node, facet)
    normal : (2, nf) outward unit normal of the reference facet at its midpoint
    sign : (nf,) +1 if the tangent (v0 → v1) turned −90° is outward, else −1
    length : (nf,) reference arc length (mm)
    """

    facets: np.ndarray
    X: np.ndarray
    dofs: np.ndarray
    normal: np.ndarray
    sign: np.ndarray
    length: np.ndarray

    @classmethod
    def from_model(cls, model: Model, names) -> "Surface":
        names = [names] if isinstance(names, str) else list(names)
        f = np.concatenate([model.facets[n] for n in names])
        m = model.mesh
        v0, v1 = m.facets[0, f], m.facets[1, f]
        X0, X1 = m.p[:, v0], m.p[:, v1]
        X = np.stack([X0, X1, m.doflocs[:, m.nvertices + f]], axis=1)
        dofs = np.stack([model.basis.nodal_dofs[:, v0], model.basis.nodal_dofs[:, v1],
                         model.basis.facet_dofs[:, f]], axis=1)
        d = np.einsum("cif,i->cf", X, p2_line_shape_ds(0.5))  # tangent at the midpoint
        nrm = np.stack([d[1], -d[0]]) / np.linalg.norm(d, axis=0)
        xg, wg = np.polynomial.legendre.leggauss(6)
        dX = np.einsum("cif,iq->cfq", X, p2_line_shape_ds(0.5 * (xg + 1)))
        L = np.einsum("fq,q->f", np.linalg.norm(dX, axis=0), 0.5 * wg)  # arc length
        # outward: away from the centroid of the (unique, boundary) adjacent element
        el = m.f2t[0, f]
        cen = m.p[:, m.t[:, el]].mean(axis=1)
        sign = np.where(np.sum(nrm * (X[:, 2] - cen), axis=0) > 0, 1.0, -1.0)
        return cls(f, X, dofs, nrm * sign, sign, L)

    def __len__(self) -> int:
        return self.facets.size

    def subset(self, keep: np.ndarray) -> "Surface":
        """The surface of the facets where ``keep`` (bool, (nf,)) is true."""
        k = np.asarray(keep, dtype=bool)
        return Surface(self.facets[k], self.X[:, :, k], self.dofs[:, :, k], self.normal[:, k], self.sign[k],
                       self.length[k])

    def deformed_nodes(self, u: np.ndarray) -> np.ndarray:
        """(2, 3, nf) deformed node positions x = X + u (mm)."""
        return self.X + u[self.dofs]

    def quadrature(self, nq: int = 4):
        """Gauss–Legendre points on every facet.

        Returns s (nq,), N (3, nq), weights (nf, nq) = w·|dX/ds| (mm, times thickness later),
        X (2, nf, nq) reference points (on the curved facet).
        """
        xi, w = np.polynomial.legendre.leggauss(nq)
        s = 0.5 * (xi + 1.0)
        w = 0.5 * w
        N = p2_line_shape(s)
        Xq = np.einsum("cif,iq->cfq", self.X, N)
        J = np.linalg.norm(np.einsum("cif,iq->cfq", self.X, p2_line_shape_ds(s)), axis=0)
        return s, N, J * w[None, :], Xq

    def normals(self, nq: int = 4) -> np.ndarray:
        """(2, nf, nq) outward unit normals of the reference curve at the Gauss points."""
        xi, _ = np.polynomial.legendre.leggauss(nq)
        dX = np.einsum("cif,iq->cfq", self.X, p2_line_shape_ds(0.5 * (xi + 1.0)))
        n = np.stack([dX[1], -dX[0]]) * self.sign[None, :, None]
        return n / np.linalg.norm(n, axis=0)

    def curve_integral_rows(self, nq: int = 4) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Linear functionals of u on the curve: ∫u_x ds, ∫u_y ds, ∫(X×u) ds as (dofs, coefs)."""
        s, N, w, Xq = self.quadrature(nq)
        cx = np.einsum("in,fn->fi", N, w)  # (nf, 3)
        rows = {}
        rows["ux"] = (self.dofs[0].T.ravel(), cx.ravel())
        rows["uy"] = (self.dofs[1].T.ravel(), cx.ravel())
        # X × u = X u_y − Y u_x
        cY = np.einsum("in,fn,fn->fi", N, w, Xq[1])
        cX = np.einsum("in,fn,fn->fi", N, w, Xq[0])
        rows["rot"] = (np.concatenate([self.dofs[0].T.ravel(), self.dofs[1].T.ravel()]),
                       np.concatenate([-cY.ravel(), cX.ravel()]))
        return rows


def pressure_load(surface: Surface, pressure: float, thickness: float, ndof: int, nq: int = 4) -> np.ndarray:
    """Consistent nodal forces (N) of a uniform pressure (MPa) on the reference surface.

    The traction is −p·n (n outward), i.e. a positive pressure pushes into the body.
    """
    s, N, w, Xq = surface.quadrature(nq)
    f = np.zeros(ndof)
    nrm = surface.normals(nq)
    for c in range(2):
        vals = -pressure * thickness * np.einsum("in,fn,fn->fi", N, w, nrm[c])
        np.add.at(f, surface.dofs[c].T.ravel(), vals.ravel())
    return f
