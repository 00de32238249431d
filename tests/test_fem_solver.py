"""The solver's step control (fem/solver.py, ``Problem.run_step``): increments, cut-backs, failure."""
import numpy as np
import pytest
from scipy import sparse

from fem.constraints import ConstraintBuilder
from fem.solver import Problem, Settings, Step, StepFailed


def _problem(max_cutbacks: int = 4) -> Problem:
    return Problem(sparse.identity(4, format="csr"), ConstraintBuilder(4).build(), [],
                   Settings(max_cutbacks=max_cutbacks))


def _fails_late_and_large(attempts):
    """An increment converges unless it ends beyond t = 0.6 with a size above 0.3 (a load step
    whose second half is the hard one)."""
    def increment(f_ext, rec):
        t1, dt = rec["t"], rec["dt"]
        attempts.append((round(t1 - dt, 12), round(t1, 12)))
        rec["iterations"] = 1
        return not (t1 > 0.6 and dt > 0.3 + 1e-12)
    return increment


def test_a_failed_increment_is_halved_not_repeated():
    """After the first half converges, the remaining half fails; the retry is its half (0.5 → 0.75),
    not the same 0.5 → 1.0 again (a nominal step cut short by the end of the step, halved, gave
    the same increment), and the step ends at t = 1 with the converged increments in order."""
    attempts = []
    pr = _problem()
    pr.increment = _fails_late_and_large(attempts)
    recs = pr.run_step(Step("load", 1, apply=lambda t: np.zeros(4)))
    assert attempts == [(0.0, 1.0), (0.0, 0.5), (0.5, 1.0), (0.5, 0.75), (0.75, 1.0)]
    assert [r["t"] for r in recs] == pytest.approx([0.5, 0.75, 1.0])


def test_a_step_that_keeps_failing_raises_with_its_history():
    """More failures than ``max_cutbacks``: StepFailed names the step and carries every attempt."""
    pr = _problem(max_cutbacks=2)

    def never(f_ext, rec):
        rec["residuals"] = [1.0, 0.5]
        rec["reason"] = "test"
        return False

    pr.increment = never
    with pytest.raises(StepFailed) as exc:
        pr.run_step(Step("load", 1, apply=lambda t: np.zeros(4)))
    assert exc.value.step == "load"
    assert len(exc.value.history) == 3 and all(r["reason"] == "test" for r in exc.value.history)
    assert [r["dt"] for r in exc.value.history] == pytest.approx([1.0, 0.5, 0.25])


def test_a_held_column_stays_exactly_and_release_frees_it():
    """``Problem.hold``: the held q column (a rigid ring's rotation θ) keeps its value exactly while
    the other unknowns solve their own equations (the reduced system, solved independently by
    numpy); after ``release`` the Newton solution is that of the full system, T K T q = T f."""
    rng = np.random.default_rng(3)
    a = rng.normal(size=(6, 6))
    K = sparse.csr_matrix(a @ a.T + 6.0 * np.eye(6))
    cb = ConstraintBuilder(6)
    cb.rigid_ring("theta", np.array([[4], [5]]), np.array([[0.3], [1.0]]))  # node 2 at (0.3, 1)
    dm = cb.build()
    th = dm.extra["theta"]
    pr = Problem(K, dm, [], Settings(rtol=1e-12), held={th})
    f = np.array([1.0, -2.0, 0.5, 3.0, 7.0])   # q space: 4 free DOFs, then θ
    assert pr.newton(f, {})
    KT = (dm.T.T @ K @ dm.T).toarray()
    free = [i for i in range(5) if i != th]
    assert pr.q[th] == 0.0
    assert np.allclose(pr.q[free], np.linalg.solve(KT[np.ix_(free, free)], f[free]), rtol=1e-10, atol=0)
    pr.release(th)
    assert pr.newton(f, {})
    assert np.allclose(pr.q, np.linalg.solve(KT, f), rtol=1e-10, atol=0)


def _kinked(pr: Problem, level: float):
    """Give the problem a residual floor: a jump of relative size ``level`` in the first residual
    component at its solution (q0 = 1), which no Newton step can remove: the iterates alternate
    around it (what a contact geometry that is not smooth does near convergence)."""
    true = pr.residual

    def residual(q, mu, f_ext, with_tangent=False):
        R, rc, ref, st, Kc = true(q, mu, f_ext, with_tangent)
        R = R.copy()
        R[0] += level * ref * (1.0 if q[0] >= 1.0 else -1.0)
        return R, rc, ref, st, Kc
    pr.residual = residual


def test_newton_accepts_a_residual_floor_and_says_so():
    """A residual stuck at ≈ 3e-8 (rtol 1e-8, floor factor 10): the loop ends converged
    after ``stall_iterations`` residuals at the floor, records it and counts it; a floor above
    stall_factor × rtol (2e-7) is not accepted: Newton fails with its reason after max_newton."""
    pr = _problem()
    _kinked(pr, 3e-8)
    rec = {}
    assert pr.newton(np.ones(4), rec, rtol=1e-8)
    acc = rec["accepted_at_floor"][0]
    assert 1e-8 < acc["residual"] <= acc["window_max"] <= 1e-7 and acc["rtol"] == 1e-8
    assert acc["residual"] == rec["residuals"][-1]
    assert pr.stats["floor_accepts"] == 1
    assert len(rec["residuals"]) == pr.settings.stall_iterations + 1  # the first one is the unsolved start
    pr = _problem()
    _kinked(pr, 2e-7)
    rec = {}
    assert not pr.newton(np.ones(4), rec, rtol=1e-8)
    assert "did not converge" in rec["reason"] and "accepted_at_floor" not in rec


def test_the_floor_rule_needs_a_fixed_active_set_and_no_progress():
    """``Problem._stalled``: a residual that still halves, or an active set that still moves, is
    not a floor; neither is a window shorter than ``stall_iterations``."""
    pr = _problem()
    same = [b"a"] * 4
    assert pr._stalled([3e-8, 2e-8, 4e-8, 3e-8], same, 1e-8)
    assert not pr._stalled([3e-8, 1.4e-8, 4e-8, 3e-8], same, 1e-8)      # one halving: progress
    assert not pr._stalled([3e-8, 2e-8, 4e-8, 3e-8], [b"a", b"a", b"b", b"a"], 1e-8)
    assert not pr._stalled([3e-8, 2e-8, 4e-8], same[:3], 1e-8)
    assert not pr._stalled([3e-8, 2e-8, 4e-8, 1.1e-7], same, 1e-8)     # above 10 × rtol
