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


@pytest.mark.parametrize("which", BACKENDS)
def test_analysed_pattern_reuses_the_analysis_exactly(which):
    """Penalty-like couplings (e_i − e_j)(e_i − e_j)ᵀ added to the stiffness and removed again:
    the first new pattern is analysed once (the union), the original matrix (a sub-pattern) and a
    repeat of the coupled one are only refactorised, and every solve matches the dense solution
    (1e-8, the bound of test_factor_matches_dense)."""
    from fem.linsolve import AnalysedPattern

    A = _stiffness()
    n = A.shape[0]
    rng = np.random.default_rng(3)
    i, j = rng.integers(0, n, 6), rng.integers(0, n, 6)
    D = sparse.csr_matrix((np.r_[np.ones(6), -np.ones(6)], (np.r_[np.arange(6), np.arange(6)], np.r_[i, j])),
                          shape=(6, n))
    M = (A + 0.01 * float(A.diagonal().max()) * (D.T @ D)).tocsr()
    b = rng.standard_normal(n)
    ap = AnalysedPattern(which)
    for mat, analyses in ((M, 1), (A, 1), (M, 1), (A, 1)):
        x = ap.factor(mat).solve(b)
        x_ref = np.linalg.solve(mat.toarray(), b)
        assert np.abs(x - x_ref).max() / np.abs(x_ref).max() < 1e-8
        if which == "pardiso":
            assert ap.chol.stats["analyses"] == analyses
    i2 = (i + 7) % n  # a coupling outside the analysed pattern: one more analysis (of the union)
    D2 = sparse.csr_matrix((np.r_[1.0, -1.0], ([0, 0], [i2[0], j[0] if j[0] != i2[0] else (j[0] + 1) % n])),
                           shape=(1, n))
    M2 = (A + 0.01 * float(A.diagonal().max()) * (D2.T @ D2)).tocsr()
    x = ap.factor(M2).solve(b)
    x_ref = np.linalg.solve(M2.toarray(), b)
    assert np.abs(x - x_ref).max() / np.abs(x_ref).max() < 1e-8
    if which == "pardiso":
        assert ap.chol.stats["analyses"] == 2
    ap.free()


@pytest.mark.parametrize("which", BACKENDS)
def test_base_plus_delta_and_hint(which):
    """A constant base plus a small delta (the contact tangent) factorises to the same solution as
    the summed matrix (1e-8, the bound of test_factor_matches_dense); a ``hint`` handed over at the
    first analysis covers a later delta inside it, which then needs no new analysis."""
    from fem.linsolve import AnalysedPattern, ReusedFactorSolver

    A = _stiffness()
    n = A.shape[0]
    rng = np.random.default_rng(4)
    k = 0.01 * float(A.diagonal().max())

    def coupling(i, j):
        D = sparse.csr_matrix((np.r_[np.ones(i.size), -np.ones(i.size)],
                               (np.r_[np.arange(i.size), np.arange(i.size)], np.r_[i, j])), shape=(i.size, n))
        return (k * (D.T @ D)).tocsr()

    i, j = rng.integers(0, n, 8), rng.integers(0, n, 8)
    i = np.where(i == j, (i + 1) % n, i)
    d1, d2 = coupling(i[:4], j[:4]), coupling(i[4:], j[4:])
    hint = lambda: coupling(i, j)  # noqa: E731  every coupling that may come
    b = rng.standard_normal(n)
    ap = AnalysedPattern(which)
    for d, analyses in ((d1, 1), (d2, 1), (None, 1)):
        x = ap.factor(A, d, hint).solve(b)
        M = A if d is None else A + d
        x_ref = np.linalg.solve(M.toarray(), b)
        assert np.abs(x - x_ref).max() / np.abs(x_ref).max() < 1e-8
        if which == "pardiso":
            assert ap.chol.stats["analyses"] == analyses
    ap.free()
    lin = ReusedFactorSolver(backend=which)
    x = lin.solve(A, b, d1)
    assert np.linalg.norm((A + d1) @ x - b) <= 1e-9 * np.linalg.norm(b)


@pytest.mark.skipif("pardiso" not in BACKENDS, reason="MKL PARDISO not available on this platform")
def test_kept_ordering_is_exact_and_guarded_against_fill():
    """Reusing the last fill-reducing ordering (``keep_ordering``): on the same pattern it gives the
    same factor fill as METIS did (so the kept permutation is METIS's, in PARDISO's convention);
    for a pattern grown by a few local couplings the solve matches the dense one (1e-8) with only
    the symbolic phase redone; a union whose kept ordering fills > FILL_GROWTH beyond the last
    ordering's factor is ordered afresh (long-range couplings across the ring)."""
    from fem.linsolve import AnalysedPattern

    A = _stiffness()
    U = factor.upper_csr(A)
    c = factor.Cholesky("pardiso")
    c.analyse(U)
    fill = c.factor_nnz
    c.analyse(U, keep_ordering=True)
    assert c.stats["orderings_kept"] == 1 and c.factor_nnz == fill > U.nnz
    c.free()
    n = A.shape[0]
    rng = np.random.default_rng(5)
    b = rng.standard_normal(n)
    k = 0.01 * float(A.diagonal().max())

    def coupled(i, j):
        D = sparse.csr_matrix((np.r_[np.ones(i.size), -np.ones(i.size)],
                               (np.r_[np.arange(i.size), np.arange(i.size)], np.r_[i, j])), shape=(i.size, n))
        return (A + k * (D.T @ D)).tocsr()

    ap = AnalysedPattern("pardiso")
    ap.factor(A)
    A2 = (abs(A) @ abs(A)).tocsr()  # DOFs two elements apart: not coupled in A, close in the mesh
    i = np.array([10, 200])
    j = np.array([next(c for c in A2[r].indices if A[r, c] == 0) for r in i])
    M = coupled(i, j)              # local couplings: few new entries, little fill
    x = ap.factor(M).solve(b)
    assert np.abs(x - np.linalg.solve(M.toarray(), b)).max() < 1e-8 * np.abs(x).max()
    assert [e["ordering_kept"] for e in ap.log] == [False, True]
    far = rng.permutation(n)[:40]
    M = coupled(far[:20], far[20:])  # 20 long-range couplings: the kept ordering fills far more
    x = ap.factor(M).solve(b)
    assert np.abs(x - np.linalg.solve(M.toarray(), b)).max() < 1e-8 * np.abs(x).max()
    assert ap.log[2]["ordering_kept"] and ap.log[2]["factor_nnz"] > (1 + ap.FILL_GROWTH) * ap.log[0]["factor_nnz"]
    assert len(ap.log) == 4 and not ap.log[3]["ordering_kept"]     # ... so it was ordered afresh
    assert ap.log[3]["factor_nnz"] < ap.log[2]["factor_nnz"]
    ap.free()
