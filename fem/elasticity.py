"""Plane-stress linear elasticity: stiffness and stresses (mm, N, MPa)."""
from __future__ import annotations

import numpy as np
from scipy import sparse
from skfem import BilinearForm
from skfem.helpers import ddot, sym_grad, trace

from .material import Material
from .model import Model


@BilinearForm
def elasticity_form(u, v, w):
    """The plane-stress bilinear form t·(2μ ε(u):ε(v) + λ* tr ε(u) tr ε(v)) (scikit-fem): the
    reference :func:`stiffness` is tested against (``tests/test_fem_elastic.py``)."""
    eu, ev = sym_grad(u), sym_grad(v)
    return w.thk * (2.0 * w.mu * ddot(eu, ev) + w.lam * trace(eu) * trace(ev))


def lame_fields(model: Model, materials: dict[str, Material]) -> tuple[np.ndarray, np.ndarray]:
    """Element-wise plane-stress (λ*, μ) of every element (MPa)."""
    lam = np.zeros(model.mesh.nelements)
    mu = np.zeros(model.mesh.nelements)
    for i, name in enumerate(model.body_names):
        lam[model.body == i], mu[model.body == i] = materials[name].plane_stress_lame()
    return lam, mu


CHUNK = 65536   # elements per block of element matrices (bounds the temporary arrays to ~0.5 GB)


def stiffness(model: Model, materials: dict[str, Material], thickness: float,
              elements: np.ndarray | None = None) -> sparse.csr_matrix:
    """Global stiffness K (N/mm) of all bodies (or of the ``elements`` given), plane stress with
    out-of-plane ``thickness`` (mm).

    The element matrices K_e,ij = Σ_q t·w_q (λ* tr ε_i tr ε_j + 2μ (ε_xx,i ε_xx,j + ε_yy,i ε_yy,j)
    + μ γ_i γ_j) of the basis' shape-function gradients at its quadrature points (w_q: the basis'
    weights × |det J|, isoparametric), as batched 12 × nq by nq × 12 products over blocks of
    elements, then summed into CSR once. The same matrix as scikit-fem's ``asm`` of
    :func:`elasticity_form` (to round-off), 4× faster on dca160's meshes (docs/benchmarks.md)."""
    lam, mu = lame_fields(model, materials)
    b = model.basis
    sel = np.arange(model.mesh.nelements) if elements is None else np.asarray(elements, dtype=np.int64)
    ne = sel.size
    nl = len(b.basis)
    data = np.empty((ne, nl, nl))
    for a in range(0, ne, CHUNK):
        e = sel[a:a + CHUNK] if elements is not None else slice(a, min(ne, a + CHUNK))
        G = np.stack([bf[0].grad[:, :, e] for bf in b.basis])   # (nl, 2, 2, nc, nq): ∂u_c/∂x_j
        exx, eyy, gxy = G[:, 0, 0], G[:, 1, 1], G[:, 0, 1] + G[:, 1, 0]
        tr = exx + eyy
        w = thickness * b.dx[e]                                    # (nc, nq) mm³ per unit strain²

        def block(f: np.ndarray, coef: np.ndarray) -> np.ndarray:
            left = f.transpose(1, 0, 2)                                        # (nc, nl, nq)
            right = (f * (w * coef[e, None])[None]).transpose(1, 2, 0)         # (nc, nq, nl)
            return np.matmul(left, right)

        data[a:a + CHUNK] = block(tr, lam) + block(exx, 2 * mu) + block(eyy, 2 * mu) + block(gxy, mu)
    idx = np.int32 if b.N < 2**31 else np.int64
    d = b.element_dofs.T[sel].astype(idx)                             # (ne, nl)
    rows = np.broadcast_to(d[:, :, None], data.shape).ravel()
    cols = np.broadcast_to(d[:, None, :], data.shape).ravel()
    return sparse.coo_matrix((data.ravel(), (rows, cols)), shape=(b.N, b.N)).tocsr()


def stress_at_quadrature(model: Model, materials: dict[str, Material], u: np.ndarray) -> np.ndarray:
    """(3, nelements, nqp) σxx, σyy, τxy (MPa) at the basis' quadrature points."""
    lam, mu = lame_fields(model, materials)
    g = model.basis.interpolate(u).grad  # (2, 2, ne, nq): g[i, j] = du_i/dx_j
    exx, eyy = g[0, 0], g[1, 1]
    gxy = g[0, 1] + g[1, 0]
    tr = exx + eyy
    L, M = lam[:, None], mu[:, None]
    return np.stack([L * tr + 2 * M * exx, L * tr + 2 * M * eyy, M * gxy])
