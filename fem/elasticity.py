"""Plane-stress linear elasticity: stiffness and stresses (mm, N, MPa)."""
from __future__ import annotations

import numpy as np
from scipy import sparse
from skfem import BilinearForm, asm
from skfem.helpers import ddot, sym_grad, trace

from .material import Material
from .model import Model


@BilinearForm
def _elasticity(u, v, w):
    eu, ev = sym_grad(u), sym_grad(v)
    return w.thk * (2.0 * w.mu * ddot(eu, ev) + w.lam * trace(eu) * trace(ev))


def lame_fields(model: Model, materials: dict[str, Material]) -> tuple[np.ndarray, np.ndarray]:
    """Element-wise plane-stress (λ*, μ) of every element (MPa)."""
    lam = np.zeros(model.mesh.nelements)
    mu = np.zeros(model.mesh.nelements)
    for i, name in enumerate(model.body_names):
        lam[model.body == i], mu[model.body == i] = materials[name].plane_stress_lame()
    return lam, mu


def stiffness(model: Model, materials: dict[str, Material], thickness: float) -> sparse.csr_matrix:
    """Global stiffness K (N/mm) of all bodies, plane stress with out-of-plane ``thickness`` (mm)."""
    lam, mu = lame_fields(model, materials)
    nq = model.basis.X.shape[1]
    ones = np.ones((1, nq))
    K = asm(_elasticity, model.basis, lam=lam[:, None] * ones, mu=mu[:, None] * ones,
            thk=thickness * np.ones((model.mesh.nelements, nq)))
    return K.tocsr()


def stress_at_quadrature(model: Model, materials: dict[str, Material], u: np.ndarray) -> np.ndarray:
    """(3, nelements, nqp) σxx, σyy, τxy (MPa) at the basis' quadrature points."""
    lam, mu = lame_fields(model, materials)
    g = model.basis.interpolate(u).grad  # (2, 2, ne, nq): g[i, j] = du_i/dx_j
    exx, eyy = g[0, 0], g[1, 1]
    gxy = g[0, 1] + g[1, 0]
    tr = exx + eyy
    L, M = lam[:, None], mu[:, None]
    return np.stack([L * tr + 2 * M * exx, L * tr + 2 * M * eyy, M * gxy])
