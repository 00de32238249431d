"""Nodal stresses by L2 projection onto continuous P2 per body; von Mises and principal stresses.

Bodies share no nodes, so one global projection keeps stresses discontinuous between bodies. The
scalar P2 DOF of node i is i (vertices first, then nverts + facet), as in :mod:`fem.model`.
"""
from __future__ import annotations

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


def nodal_stress(model: Model, materials: dict[str, Material], u: np.ndarray) -> np.ndarray:
    """(3, nnodes) σxx, σyy, τxy (MPa) at every P2 node, L2-projected."""
    sb = Basis(model.mesh, ElementTriP2(), quadrature=model.basis.quadrature)
    sq = stress_at_quadrature(model, materials, u)
    M = asm(_mass, sb).tocsc()
    lu = spla.splu(M)
    return np.stack([lu.solve(asm(_load, sb, s=sq[i])) for i in range(3)])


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
