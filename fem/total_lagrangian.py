"""Geometrically nonlinear plane stress: total Lagrangian, Green–Lagrange strain, St Venant–Kirchhoff.

Large rotations, small strains (mm, N, MPa; reference frame X, current x = X + u). At every
quadrature point of the P2 elements (the model's basis, reference configuration):

    H = ∇_X u,  F = I + H,  E = ½(H + Hᵀ + HᵀH)                  (Green–Lagrange strain)
    S = λ* tr E I + 2μ E                                          (2nd Piola–Kirchhoff, plane stress)
    f_int = ∫ t·(F S) : ∇_X δu dX                                  (internal force, N)
    K_T = ∫ t·[ (Fᵀ∇δu)_sym : C : (Fᵀ∇Δu)_sym + ∇δu S : ∇Δu ] dX  (material + geometric tangent)

with λ* = Eν/(1−ν²), μ = E/2(1+ν) (:meth:`fem.material.Material.plane_stress_lame`) and t the
out-of-plane thickness of the reference configuration. St Venant–Kirchhoff is the linear material
written in the rotation-free strain E: at the strains of the gear (≤ 3e-3) it differs from any other
small-strain hyperelastic law by O(strain) ≈ 0.3 % of the stress, while it removes the rotation
error of the linear strain (≈ θ²/2: 4.5e-4 at the rim's 0.03 rad, 90 MPa) entirely: a rigid
rotation gives E = 0 exactly (``tests/test_fem_nonlinear.py``).

Stresses for output are the Cauchy stresses σ = J⁻¹ F S Fᵀ with J = det F · λ₃, λ₃ = √(1 + 2E₃₃)
the out-of-plane stretch of plane stress (S₃₃ = 0: E₃₃ = −ν/(1−ν)·(E₁₁ + E₂₂)), in the global
frame at the material points' reference positions.

The element arrays are computed in blocks of elements with batched small matrix products (no Python
loop over elements or nodes): the reference gradients of the six scalar P2 shape functions at the
quadrature points are kept per element, (ne, 6, 2·nq). Local DOF i of an element is component
c = i mod 2 of scalar shape function a = i // 2 (scikit-fem's ``ElementVector`` ordering).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse

from .elasticity import lame_fields, stiffness
from .material import Material
from .model import Model

CHUNK = 8192   # elements per block: the block's temporaries (≈ 30 arrays of CHUNK × nq) stay in cache


@dataclass
class _Block:
    """The reference data of a block of elements."""

    g: np.ndarray      # (n, 6, 2·nq) ∂N_a/∂X_j at the quadrature points, column j·nq + q
    w: np.ndarray      # (n, nq) thickness × quadrature weight × |det J| (mm³)
    lam: np.ndarray    # (n, 1) λ* (MPa)
    mu: np.ndarray     # (n, 1) μ (MPa)


class TotalLagrangian:
    """Internal force, tangent and stresses of plane-stress St Venant–Kirchhoff bodies.

    Parameters
    ----------
    model : the P2 model (reference configuration, mm)
    materials : body name → :class:`~fem.material.Material`
    thickness : out-of-plane thickness (mm)
    tangent_elements : the elements whose tangent :meth:`tangent_upper` assembles (default: all);
        the others' tangent is their linear stiffness, :attr:`K_fixed` (see the solver: the
        residual is always the full nonlinear one, so this choice changes the Newton iteration
        only, never the solution)
    """

    def __init__(self, model: Model, materials: dict[str, Material], thickness: float,
                 tangent_elements: np.ndarray | None = None):
        self.model = model
        self.materials = materials
        self.thickness = float(thickness)
        b = model.basis
        self.ne = model.mesh.nelements
        self.ndof = b.N
        self.nq = b.dx.shape[1]
        all_el = np.arange(self.ne)
        self.tangent_elements = all_el if tangent_elements is None else np.asarray(tangent_elements, dtype=np.int64)
        rest = np.setdiff1d(all_el, self.tangent_elements)
        # the element arrays are stored with the tangent elements first (storage position i holds
        # element order[i]), so that the tangent's blocks are slices
        self.order = np.concatenate([self.tangent_elements, rest])
        self.position = np.empty(self.ne, dtype=np.int64)
        self.position[self.order] = all_el
        self.n_tangent = self.tangent_elements.size
        o = self.order
        # (ne, 6, 2, nq) → (ne, 6, 2·nq): scalar shape function a = basis function 2a, component 0
        G = np.stack([b.basis[2 * a][0].grad[0][:, o] for a in range(6)])     # (6, 2, ne, nq)
        self.G = np.ascontiguousarray(G.transpose(2, 0, 1, 3).reshape(self.ne, 6, 2 * self.nq))
        self.W = np.ascontiguousarray(self.thickness * b.dx[o])
        lam, mu = lame_fields(model, materials)
        self.lam, self.mu = lam[o, None], mu[o, None]
        self.dofs = np.ascontiguousarray(b.element_dofs.T[o])                 # (ne, 12)
        self.K_fixed = stiffness(model, materials, thickness, elements=rest)
        self._layout = None   # q-space scatter of the tangent elements (see bind)

    # ------------------------------------------------------------------ kinematics per block
    def _block(self, e: slice | np.ndarray) -> _Block:
        return _Block(self.G[e], self.W[e], self.lam[e], self.mu[e])

    def _gradients(self, u: np.ndarray, e, blk: _Block) -> np.ndarray:
        """(2, 2, n, nq) H_cj = ∂u_c/∂X_j of the block's elements."""
        ue = u[self.dofs[e]].reshape(-1, 6, 2).transpose(0, 2, 1)           # (n, c, a)
        n = ue.shape[0]
        return np.matmul(ue, blk.g).reshape(n, 2, 2, self.nq).transpose(1, 2, 0, 3)

    @staticmethod
    def _strain(H: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Green–Lagrange E11, E22, E12 from H (2, 2, n, nq)."""
        H00, H01, H10, H11 = H[0, 0], H[0, 1], H[1, 0], H[1, 1]
        E00 = H00 + 0.5 * (H00 * H00 + H10 * H10)
        E11 = H11 + 0.5 * (H01 * H01 + H11 * H11)
        E01 = 0.5 * (H01 + H10) + 0.5 * (H00 * H01 + H10 * H11)
        return E00, E11, E01

    @staticmethod
    def _pk2(E, blk: _Block) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """St Venant–Kirchhoff S11, S22, S12 (MPa)."""
        E00, E11, E01 = E
        tr = blk.lam * (E00 + E11)
        return tr + 2 * blk.mu * E00, tr + 2 * blk.mu * E11, 2 * blk.mu * E01

    @staticmethod
    def _chunks(a: int, b: int):
        """Blocks of CHUNK storage positions in [a, b) (slices: no gathers)."""
        for s in range(a, b, CHUNK):
            yield slice(s, min(b, s + CHUNK))

    def _storage(self, elements) -> np.ndarray | slice:
        """Storage positions of elements given by their mesh index (an array or a slice)."""
        e = np.arange(self.ne)[elements] if isinstance(elements, slice) else np.asarray(elements)
        return self.position[e]

    # ------------------------------------------------------------------ force, tangent, stresses
    def force(self, u: np.ndarray) -> np.ndarray:
        """Internal force f_int(u) (N) in the full DOF space."""
        fe = np.empty((self.ne, 6, 2))
        for e in self._chunks(0, self.ne):
            blk = self._block(e)
            H = self._gradients(u, e, blk)
            S00, S11, S01 = self._pk2(self._strain(H), blk)
            S00, S11, S01 = S00 * blk.w, S11 * blk.w, S01 * blk.w
            n = H.shape[2]
            P = np.empty((n, 2, 2, self.nq))        # first Piola–Kirchhoff P = F S, times the weights
            P[:, 0, 0] = (1 + H[0, 0]) * S00 + H[0, 1] * S01
            P[:, 0, 1] = (1 + H[0, 0]) * S01 + H[0, 1] * S11
            P[:, 1, 0] = H[1, 0] * S00 + (1 + H[1, 1]) * S01
            P[:, 1, 1] = H[1, 0] * S01 + (1 + H[1, 1]) * S11
            # f_(a,c) = Σ_jq P_cj g_aj
            fe[e] = np.matmul(P.reshape(n, 2, 2 * self.nq), blk.g.transpose(0, 2, 1)).transpose(0, 2, 1)
        return np.bincount(self.dofs.ravel(), weights=fe.reshape(self.ne, 12).ravel(), minlength=self.ndof)

    def element_tangents(self, u: np.ndarray, elements) -> np.ndarray:
        """(n, 12, 12) tangent matrices at u of the elements given by their mesh index (an array or
        a slice), local DOFs in scikit-fem's order (those of ``model.basis.element_dofs``)."""
        return self._tangents(u, self._storage(elements))

    def _tangents(self, u: np.ndarray, e) -> np.ndarray:
        """(n, 12, 12) tangent matrices of the elements at storage positions ``e``.

        K_(a,c),(b,d) = Σ_q w Σ_jl g_aj A_cj,dl g_bl with the tangent modulus A = ∂P/∂F of
        P = F S: A_cj,dl = δ_cd S_jl + λ* F_cj F_dl + μ (F Fᵀ)_cd δ_jl + μ F_cl F_dj (material and
        geometric parts together). One batched 6 × 2nq by 2nq × 6 product per component pair
        (c, d) ∈ {00, 01, 11}; the 10 block is the transpose of the 01 block."""
        blk = self._block(e)
        H = self._gradients(u, e, blk)
        S = self._pk2(self._strain(H), blk)
        w = blk.w
        Sm = [[S[0] * w, S[2] * w], [S[2] * w, S[1] * w]]
        F = [[1 + H[0, 0], H[0, 1]], [H[1, 0], 1 + H[1, 1]]]
        lw, mw = blk.lam * w, blk.mu * w
        nq = self.nq
        g = blk.g
        g0, g1 = g[:, :, :nq], g[:, :, nq:]                                  # (n, 6, nq) per j
        n = g.shape[0]
        K = np.empty((n, 6, 2, 6, 2))
        for c, d in ((0, 0), (0, 1), (1, 1)):
            mFFt = mw * (F[c][0] * F[d][0] + F[c][1] * F[d][1])
            A = np.empty((2, 2, n, 1, nq))                                    # w·A_cj,dl (j, l)
            for j in range(2):
                for l_ in range(2):
                    a = lw * F[c][j] * F[d][l_] + mw * F[c][l_] * F[d][j]
                    if j == l_:
                        a += mFFt
                    if c == d:
                        a += Sm[j][l_]
                    A[j, l_, :, 0] = a
            gs = np.concatenate([g0 * A[0, 0] + g1 * A[1, 0], g0 * A[0, 1] + g1 * A[1, 1]], axis=2)
            Kcd = np.matmul(gs.reshape(n, 6, 2 * nq), g.transpose(0, 2, 1))   # (n, 6 a, 6 b)
            K[:, :, c, :, d] = Kcd
            if c != d:
                K[:, :, d, :, c] = Kcd.transpose(0, 2, 1)
        return K.reshape(n, 12, 12)

    def tangent(self, u: np.ndarray) -> sparse.csr_matrix:
        """The full tangent K_T(u) (N/mm) of every element, full DOF space (tests, small models)."""
        rows, cols, vals = [], [], []
        for e in self._chunks(0, self.ne):
            K = self._tangents(u, e)
            d = self.dofs[e]
            rows.append(np.broadcast_to(d[:, :, None], K.shape).ravel())
            cols.append(np.broadcast_to(d[:, None, :], K.shape).ravel())
            vals.append(K.ravel())
        return sparse.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                                 shape=(self.ndof, self.ndof)).tocsr()

    def stress(self, u: np.ndarray) -> np.ndarray:
        """(3, nelements, nq) Cauchy σxx, σyy, τxy (MPa) at the quadrature points, global frame."""
        out = np.empty((3, self.ne, self.nq))
        nu_ratio = self.lam / (self.lam + 2 * self.mu)    # plane stress: ν/(1−ν) = λ*/(λ* + 2μ)
        for e in self._chunks(0, self.ne):
            blk = self._block(e)
            H = self._gradients(u, e, blk)
            E = self._strain(H)
            S00, S11, S01 = self._pk2(E, blk)
            F00, F01, F10, F11 = 1 + H[0, 0], H[0, 1], H[1, 0], 1 + H[1, 1]
            lam3 = np.sqrt(1.0 - 2.0 * nu_ratio[e] * (E[0] + E[1]))
            Jinv = 1.0 / ((F00 * F11 - F01 * F10) * lam3)
            # σ = J⁻¹ F S Fᵀ
            A00, A01 = F00 * S00 + F01 * S01, F00 * S01 + F01 * S11
            A10, A11 = F10 * S00 + F11 * S01, F10 * S01 + F11 * S11
            o = self.order[e]
            out[0, o] = Jinv * (A00 * F00 + A01 * F01)
            out[1, o] = Jinv * (A10 * F10 + A11 * F11)
            out[2, o] = Jinv * (A00 * F10 + A01 * F11)
        return out

    def bind(self, T: sparse.csr_matrix, size: int | None = None) -> None:
        """Prepare :meth:`tangent_upper` for the DOF map u = T q (T: one entry at most per row on
        the DOFs of the tangent elements, as ties, free DOFs and rigid rings give). The upper
        triangle of Tᵀ K_T T restricted to those elements has a fixed pattern; each element entry's
        position in it (and its factor c_i c_j) is found once here. ``size``: the matrices are
        the leading size × size block of the q space (default all of it); a tangent element
        coupling to a later q column is refused (e.g. a rigid-ring rotation kept in the solver's
        border)."""
        T = sparse.csr_matrix(T)
        nt = self.n_tangent
        d = self.dofs[:nt]                                                    # (n, 12), storage order
        nnz_row = np.diff(T.indptr)
        if nnz_row[d].max(initial=0) > 1:
            raise ValueError("TotalLagrangian.bind: a DOF of a tangent element maps to several q columns")
        has = nnz_row > 0
        col = np.full(T.shape[0], -1, dtype=np.int64)
        coef = np.zeros(T.shape[0])
        col[has] = T.indices[T.indptr[:-1][has]]
        coef[has] = T.data[T.indptr[:-1][has]]
        qc, qv = col[d], coef[d]                                              # (n, 12)
        ri = np.broadcast_to(qc[:, :, None], (nt, 12, 12))
        ci = np.broadcast_to(qc[:, None, :], (nt, 12, 12))
        keep = (ri >= 0) & (ci >= 0) & (ri <= ci)
        nq_ = T.shape[1] if size is None else int(size)
        if np.any(qc >= nq_):
            raise ValueError(f"TotalLagrangian.bind: a tangent element couples to q column {int(qc.max())} "
                             f"beyond the leading {nq_}")
        key = ri[keep] * nq_ + ci[keep]
        uk, slot = np.unique(key, return_inverse=True)
        r, c = np.divmod(uk, nq_)
        indptr = np.concatenate([[0], np.cumsum(np.bincount(r, minlength=nq_))])
        self._layout = {"T": T, "keep": keep, "slot": slot.astype(np.int64), "coef": qv,
                        "indices": c.astype(np.int32), "indptr": indptr.astype(np.int32), "shape": (nq_, nq_),
                        "nnz": uk.size}

    def tangent_upper(self, u: np.ndarray) -> sparse.csr_matrix:
        """Upper triangle of Tᵀ K_T(u) T over the tangent elements (q space, the pattern fixed by
        :meth:`bind`: the same ``indices``/``indptr`` arrays on every call)."""
        L = self._layout
        keep, coef = L["keep"], L["coef"]
        vals = np.empty(L["slot"].size)
        pos = 0
        for e in self._chunks(0, self.n_tangent):
            c = coef[e]
            v = (self._tangents(u, e) * c[:, :, None] * c[:, None, :])[keep[e]]
            vals[pos:pos + v.size] = v
            pos += v.size
        data = np.bincount(L["slot"], weights=vals, minlength=L["nnz"])
        return sparse.csr_matrix((data, L["indices"], L["indptr"]), shape=L["shape"])
