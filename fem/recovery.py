"""Nodal stresses by L2 projection onto continuous P2 per body; von Mises and principal stresses.

Bodies share no nodes, so one global projection keeps stresses discontinuous between bodies. The
scalar P2 DOF of node i is i (vertices first, then nverts + facet), as in :mod:`fem.model`.
"""
from __future__ import annotations

import warnings

import numpy as np
from scipy.sparse import linalg as spla
from skfem import Basis, BilinearForm, ElementTriP2, LinearForm, asm

from .elasticity import stress_at_quadrature
from .material import Material
from .model import Model


@BilinearForm
def _mass(u, v, w):
    return u * v


@LinearForm
def _load(v, w):
    return w.s * v


class L2Projection:
    """L2 projection of quadrature-point fields onto continuous scalar P2 (all bodies at once).

    The consistent mass matrix M is assembled once per model; each field is solved by conjugate
    gradients with the diagonal of M as preconditioner to ``rtol`` (‖r‖ ≤ rtol·‖b‖). The P2 mass
    matrix scaled by its diagonal has a condition number bounded independently of the element size
    (the elements' own ones), so the iteration count does not grow with the mesh: 29 iterations at
    dca160's default mesh (1.1 M nodes), 1.2–1.4 s per field, against 7.4 s for a sparse LU of M,
    the solutions equal to 1e-12 (docs/benchmarks.md)."""

    rtol = 1e-13    # × the scaled matrix's condition number (O(10)) ≈ 1e-12 relative: below any reported digit
    maxiter = 1000

    def __init__(self, model: Model):
        self.model = model
        self._M = None

    def basis(self) -> Basis:
        return Basis(self.model.mesh, ElementTriP2(), quadrature=self.model.basis.quadrature)

    def __call__(self, fields: np.ndarray) -> np.ndarray:
        """(k, nelements, nqp) fields at the vector basis' quadrature points → (k, nnodes)."""
        sb = self.basis()
        if self._M is None:
            self._M = asm(_mass, sb).tocsr()
        M = self._M
        d = M.diagonal()
        P = spla.LinearOperator(M.shape, matvec=lambda v: v / d, dtype=float)
        out = []
        for f in fields:
            b = asm(_load, sb, s=f)
            x, info = spla.cg(M, b, rtol=self.rtol, atol=0.0, M=P, maxiter=self.maxiter)
            if info != 0:   # not expected (bounded condition number): say so, use the exact factorisation
                warnings.warn(f"stress recovery: CG did not reach {self.rtol:g} in {self.maxiter} "
                              f"iterations (info {info}); solved by sparse LU instead", RuntimeWarning)
                x = spla.splu(M.tocsc()).solve(b)
            out.append(x)
        return np.stack(out)


def nodal_stress(model: Model, materials: dict[str, Material], u: np.ndarray,
                 projection: L2Projection | None = None, stress_q: np.ndarray | None = None) -> np.ndarray:
    """(3, nnodes) σxx, σyy, τxy (MPa) at every P2 node, L2-projected (``projection``: one kept
    for the model, so that its mass matrix is assembled once). ``stress_q``: the stresses at the
    quadrature points if already computed (e.g. the Cauchy stresses of the nonlinear model,
    :meth:`fem.total_lagrangian.TotalLagrangian.stress`); default: the linear ones of u."""
    proj = projection if projection is not None else L2Projection(model)
    return proj(stress_at_quadrature(model, materials, u) if stress_q is None else stress_q)


def von_mises(s: np.ndarray) -> np.ndarray:
    """Plane-stress von Mises √(σx² − σxσy + σy² + 3τ²) (MPa); s = (σxx, σyy, τxy, ...)."""
    return np.sqrt(s[0] ** 2 - s[0] * s[1] + s[1] ** 2 + 3 * s[2] ** 2)


def principal(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """In-plane principal stresses σ1 ≥ σ2 (MPa)."""
    c = 0.5 * (s[0] + s[1])
    r = np.sqrt(0.25 * (s[0] - s[1]) ** 2 + s[2] ** 2)
    return c + r, c - r


def facet_trace(model: Model, field: np.ndarray, facets: np.ndarray, n: int = 9
                ) -> tuple[np.ndarray, np.ndarray]:
    """A nodal P2 field and the position along mesh facets, between the nodes.

    The recovered stress is continuous P2, so on a facet it is the quadratic through its two vertex
    nodes and its midside node; a peak between nodes (a fillet three elements long) is missed by a
    max over the nodes. Positions follow the isoparametric (curved) facet.

    Parameters
    ----------
    model : the P2 model (node numbering: vertices, then nverts + facet)
    field : (k, nnodes) nodal values (e.g. σxx, σyy, τxy in MPa)
    facets : (nf,) mesh facet indices
    n : samples per facet, end points included (≥ 2)

    Returns
    -------
    values : (k, nf, n) the field at the samples
    x : (2, nf, n) their reference coordinates (mm)
    """
    from .surface import p2_line_shape

    m = model.mesh
    facets = np.asarray(facets)
    nodes = np.stack([m.facets[0, facets], m.facets[1, facets], m.nvertices + facets])   # (3, nf)
    N = p2_line_shape(np.linspace(0.0, 1.0, n))                                        # (3, n)
    values = np.einsum("knf,ns->kfs", field[:, nodes], N)
    x = np.einsum("knf,ns->kfs", model.node_coords()[:, nodes], N)
    return values, x
