"""The two sparse factorisation backends (fem.factor) against each other and a dense solve.

The matrix is a real P2 plane-stress stiffness (ring, bore held by springs) of 1 766 unknowns,
small enough for a dense reference. Tolerances: the condition number of this matrix is 2.0e6
(numpy.linalg.cond), so both backends' solutions agree with the dense one to
~1e-16 × 2e6 ≈ 2e-10; we ask 1e-8.
"""
import numpy as np
import pytest
from scipy import sparse

from fem import elasticity, factor, meshes
from fem.material import Material
from fem.linsolve import ReusedFactorSolver

BACKENDS = ["superlu"] + (["pardiso"] if factor.backend() == "pardiso" else [])


def _stiffness():
    m = meshes.ring(10.0, 20.0, 2.5)
    K = elasticity.stiffness(m, {"ring": Material(206000.0, 0.3)}, 1.0).tocsr()
    d = m.node_dofs(m.facet_nodes("ring_in"))[:, :2].ravel()  # springs on a few bore DOFs
    k = float(K.diagonal().max())
    return (K + sparse.csr_matrix((np.full(d.size, k), (d, d)), shape=K.shape)).tocsr()


@pytest.mark.parametrize("which", BACKENDS)
def test_factor_matches_dense(which):
    A = _stiffness()
    rng = np.random.default_rng(1)
    B = rng.standard_normal((A.shape[0], 3))
    X_ref = np.linalg.solve(A.toarray(), B)
    f = factor.factorize(A, which)
    assert f.name == which
    X = f.solve(B)
    assert np.abs(X - X_ref).max() / np.abs(X_ref).max() < 1e-8
    x = f.solve(B[:, 0])  # 1-D right-hand side
    assert x.shape == (A.shape[0],)
    assert np.abs(x - X_ref[:, 0]).max() / np.abs(X_ref[:, 0]).max() < 1e-8
    f.free()


@pytest.mark.skipif("pardiso" not in BACKENDS, reason="MKL PARDISO not available on this platform")
def test_pardiso_indefinite_falls_back_to_ldlt():
    """A symmetric indefinite matrix (not SPD): the Cholesky mode fails, LDLᵀ is used; the
    caller's refinement (ReusedFactorSolver's GMRES) reaches 1e-9."""
    A = _stiffness()
    n = A.shape[0]
    A = (A - 0.5 * float(A.diagonal().min()) * 50 * sparse.identity(n)).tocsr()  # shift: indefinite
    assert np.linalg.eigvalsh(A.toarray()).min() < 0
    f = factor.factorize(A, "pardiso")
    assert f.mtype == -2
    b = np.random.default_rng(2).standard_normal(n)
    lin = ReusedFactorSolver(backend="pardiso")
    x = lin.solve(A, b)
    assert np.linalg.norm(A @ x - b) <= 1e-9 * np.linalg.norm(b)
    f.free()


def test_backend_rejects_bad_env(monkeypatch):
    monkeypatch.setattr(factor, "_BACKEND", None)
    monkeypatch.setenv("FEM_FACTOR", "umfpack")
    with pytest.raises(ValueError, match="FEM_FACTOR"):
        factor.backend()
