"""Incremental Newton solver for linear elastic bodies in frictionless contact.

Each increment at pseudo-time t solves R(q) = Tᵀ(K u − f_c(u)) − f_ext(t) + C_qᵀ μ = 0,
C_q q + t·C u_D = 0, with u = T q + t·u_D, by Newton on the saddle system

    [Tᵀ(K + K_c)T   C_qᵀ] [Δq]   [−R]
    [C_q            0   ] [μ ] = [−r_c]

(the tangent K_c keeps the normal-gap term εGᵀG of the active points and drops the second
variation of the gap (the curvature term is optional, ``ContactPair.curvature_tangent``), so it is
not the consistent tangent and convergence is not quadratic near a converged active set; the active
set is re-evaluated every iteration; the step length is found by an Illinois regula-falsi search
for the zero of the energy's directional derivative R(q + α·dq)·dq, see :meth:`Problem._line_search`). Around Newton, Uzawa updates of the contact multipliers (λ ← p) run until the
largest penetration (and any pressurised gap) is below ``max_penetration`` and, on pairs that
check it, the pressure the remaining penetration stands for is at most ``pressure_rtol`` of the
pair's peak pressure (``ContactPair.pressure_error``); a pair whose violation
max(penetration/max_penetration, pressure error/pressure_rtol) does not at least halve in an
update gets its penalty raised ×10 (adaptive penalty). An increment that fails is halved and
retried up to ``max_cutbacks`` times; then :class:`StepFailed` is raised with the residual history.
A Newton loop whose residual stays within ``stall_factor`` × rtol for ``stall_iterations``
iterations at a fixed active set without halving has reached the discretisation's floor and is
accepted; the increment record lists the accepted residual (``accepted_at_floor``) and the
summary counts such loops (``floor_accepts``), see :meth:`Problem._stalled`.
"""
from __future__ import annotations

import logging
import sys
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy import sparse

from .constraints import DofMap
from .contact import ContactPair
from .linsolve import ReusedFactorSolver, UpperPart


log = logging.getLogger("fem.solver")


def _progress(label: str, rec: dict, ok: bool) -> None:
    """One line per increment on stderr, so that a long run shows where it is."""
    its = rec.get("iterations", "?")
    pens = rec.get("penetration_mm") or []
    pen_s = f", penetration {1e3 * pens[-1]:.3g} µm" if pens else ""
    print(f"[fea{' ' + label if label else ''}] {rec['step']} t = {rec['t']:.3f}: "
          f"{'converged' if ok else 'NOT converged, cutting back'} in {its} Newton iterations"
          f"{pen_s} ({rec.get('time_s', 0.0):.1f} s)", file=sys.stderr, flush=True)


class StepFailed(RuntimeError):
    """A step could not be completed; ``history`` holds every attempt's residuals."""

    def __init__(self, step: str, t: float, history: list[dict]):
        self.step, self.t, self.history = step, t, history
        last = history[-1] if history else {}
        res = ", ".join(f"{r:.3e}" for r in last.get("residuals", [])[-8:])
        super().__init__(f"step '{step}' failed at t = {t:.6g} after cut-backs; last residuals: [{res}]"
                         f"; reason: {last.get('reason', '?')}")


@dataclass(frozen=True)
class Settings:
    """Solver settings: relative force tolerance, penetration (mm), iteration limits."""

    rtol: float = 1e-8
    max_penetration: float = 0.05e-3
    max_newton: int = 30
    max_uzawa: int = 25
    max_cutbacks: int = 4
    line_search: int = 6
    uzawa_rtol: float = 1e-5  # Newton tolerance of the intermediate Uzawa passes
    pressure_rtol: float = 0.01  # pressure error of the remaining penetration / the pair's peak pressure
    stall_factor: float = 10.0  # a residual stuck below this × rtol for ``stall_iterations`` is accepted (see newton)
    stall_iterations: int = 4


@dataclass
class Step:
    """A load step: pseudo-time 0 → 1 in ``increments``.

    ``apply(t)`` sets the state of rigid masters for pseudo-time t and returns f_ext (nq,) in the
    q space; ``u_D_scale(t)`` scales the prescribed displacements; ``on_start(t, u, pairs)`` may
    switch contact pairs on at the start of an increment.
    """

    name: str
    increments: int
    apply: Callable[[float], np.ndarray]
    u_D_scale: Callable[[float], float] = lambda t: 0.0
    on_start: Callable | None = None


@dataclass
class Problem:
    K: sparse.csr_matrix
    dofmap: DofMap
    pairs: list[ContactPair]
    settings: Settings = Settings()
    q: np.ndarray = None
    mu: np.ndarray = None
    step_caps: dict = field(default_factory=dict)
    q_springs: dict = field(default_factory=dict)  # weak springs on q columns (e.g. θ_cs), N·mm/rad
    held: set = field(default_factory=set)  # q columns held exactly at their value (see hold)
    full_step_if_residual_drops: bool = False
    label: str = ""  # shown in the per-increment progress lines
    _settled: bool = False  # the current state is a converged increment (see _carry_pressures)
    reuse_states: bool = True  # reuse the contact states of an unchanged u and pair state (see states)
    # geometrically nonlinear bodies (fem.total_lagrangian.TotalLagrangian); None: linear, f_int = K u
    elastic: object = None
    stats: dict = field(default_factory=lambda: {"newton_iterations": 0,
                                                   "solve_time_s": 0.0, "contact_time_s": 0.0})

    def __post_init__(self):
        # the constant part of the tangent: the linear stiffness of the elements whose tangent is
        # not reassembled (all of them in the linear model)
        Kc = self.K if self.elastic is None else self.elastic.K_fixed
        self.KT = (self.dofmap.T.T @ Kc @ self.dofmap.T).tocsr()
        if self.q_springs:
            d = np.zeros(self.dofmap.nq)
            for idx, k in self.q_springs.items():
                d[idx] = k
            self.KT = (self.KT + sparse.diags(d)).tocsr()
        self.Kabs = abs(self.K).tocsr()
        self.Cq = self.dofmap.Cq()
        nc = self.Cq.shape[0]
        # scale the constraint rows to the stiffness so that the saddle system is well balanced
        dmax = float(np.abs(self.K.diagonal()).max())  # not KT: it may hold stiff q springs
        cmax = float(abs(self.Cq).max()) if nc else 1.0
        self.cscale = dmax / cmax if nc else 1.0
        if self.q is None:
            self.q = np.zeros(self.dofmap.nq)
        if self.mu is None:
            self.mu = np.zeros(nc)
        self.uD_t = 0.0
        self._t0 = time.perf_counter()
        self.lin = ReusedFactorSolver(n_border=len(self.dofmap.extra) + nc, n_mult=nc)
        self.lin.pattern_hint = self._potential_pattern
        if self.elastic is not None:
            self.lin.spring_scale = dmax
        kinds = [n.rsplit(".", 1)[-1] for n in self.dofmap.row_names]
        self.lin.row_kinds = kinds if set(kinds) <= {"ux", "uy", "rot"} else None
        self._A0 = None           # the saddle matrix without contact (rebuilt when a q spring changes)
        self._factored_active = None  # active contact nodes of the tangent last factorised
        self._last_states = None      # (u, pair key, states) of the last contact evaluation
        self._el_tangent = None       # UpperPart: the nonlinear bodies' tangent at the last assembled state
        self._tangent_due = False     # the next iteration reassembles the elastic tangent (see _elastic_part)
        if self.elastic is not None:
            self.elastic.bind(self.dofmap.T, self.dofmap.nq - len(self.dofmap.extra))
            self.stats.update({"tangent_assemblies": 0, "tangent_time_s": 0.0, "internal_force_time_s": 0.0})

    def hold(self, idx: int) -> None:
        """Hold q column ``idx`` exactly at its present value (e.g. θ_cs during assembly): its row
        and column of the Newton matrix become a unit diagonal (times the stiffness scale) and its
        residual is zero, so every Newton update leaves it unchanged. ``release`` frees it."""
        self.held.add(idx)
        self._A0 = None
        self.lin._free()

    def release(self, idx: int) -> None:
        """Free a column held by ``hold``."""
        self.held.discard(idx)
        self._A0 = None
        self.lin._free()

    def set_q_spring(self, idx: int, k: float) -> None:
        """Set the spring on q column ``idx`` (e.g. the weak θ_cs spring of the load step, N·mm/rad)."""
        old = self.q_springs.get(idx, 0.0)
        self.q_springs[idx] = k
        d = np.zeros(self.dofmap.nq)
        d[idx] = k - old
        self.KT = (self.KT + sparse.diags(d)).tocsr()
        self._A0 = None
        self.lin._free()

    # ------------------------------------------------------------------ state
    def u(self, q=None) -> np.ndarray:
        return self.dofmap.T @ (self.q if q is None else q) + self.uD_t * self.dofmap.u_D

    def snapshot(self):
        return (self.q.copy(), self.mu.copy(), self.uD_t,
                [(p.lam.copy(), p.eps.copy(), p.candidate.copy(), p.enabled) for p in self.pairs])

    def restore(self, snap):
        self.q, self.mu, self.uD_t = snap[0].copy(), snap[1].copy(), snap[2]
        for p, (lam, eps, cand, en) in zip(self.pairs, snap[3]):
            p.lam, p.eps, p.candidate, p.enabled = lam.copy(), eps.copy(), cand.copy(), en

    def _carry_pressures(self) -> None:
        """At a converged state, before the next increment: multipliers ← the pressures (the state
        stays in equilibrium), penalties ← their initial values, nodes excluded at insertion whose
        gap has opened readmitted (``ContactPair.readmit``). A penalty raised in an earlier
        increment would make every contact that closes now as stiff as the worst one ever was, and
        the energy line search would then advance one contact event per Newton iteration."""
        for p, x in zip(self.pairs, self.states(self.u())):
            p.uzawa(x)
            p.eps = p.eps0.copy()
            self.stats["readmitted"] = self.stats.get("readmitted", 0) + p.readmit(x)

    def _pair_key(self) -> list:
        return [(p.lam, p.eps, p.candidate, p.enabled, p.master) for p in self.pairs]

    def _same_key(self, key: list) -> bool:
        return all(a[3] == b[3] and a[4] is b[4] and all(np.array_equal(x, y) for x, y in zip(a[:3], b[:3]))
                   for a, b in zip(key, self._pair_key()))

    def states(self, u):
        """Contact states of every pair at ``u``. A Newton iteration evaluates the contacts at the
        point the previous line search accepted, which it has just evaluated: when u and every
        pair's multipliers, penalties, candidates, switch and master are unchanged the states are
        reused (``ContactPair.evaluate`` is a pure function of those), saving one of the ~3 contact
        evaluations per iteration; results are bit-identical (``test_fem_contact.py``)."""
        if self.reuse_states and self._last_states is not None:
            u0, key, st = self._last_states
            if np.array_equal(u, u0) and self._same_key(key):
                self.stats["contact_reused"] = self.stats.get("contact_reused", 0) + 1
                return st
        t0 = time.perf_counter()
        st = [p.evaluate(u) for p in self.pairs]
        self.stats["contact_time_s"] += time.perf_counter() - t0
        if self.reuse_states:
            self._last_states = (u.copy(), [(a.copy(), b.copy(), c.copy(), d, m) for a, b, c, d, m in
                                            self._pair_key()], st)
        return st

    def residual(self, q, mu, f_ext, with_tangent=False):
        u = self.u(q)
        st = self.states(u)
        fc = np.zeros(self.K.shape[0])
        Kc = None
        for p, s in zip(self.pairs, st):
            if not with_tangent:
                fc += p.force(s)
                continue
            f, k = p.forces_and_tangent(s)
            fc += f
            Kc = k if Kc is None else Kc + k
        T = self.dofmap.T
        Ku = self.internal_force(u)
        R = T.T @ (Ku - fc) - f_ext + self.cscale * (self.Cq.T @ mu)
        for idx, k in self.q_springs.items():
            R[idx] += k * q[idx]
        if self.held:
            R[list(self.held)] = 0.0
        rc = self.cscale * (self.Cq @ q + self.uD_t * (self.dofmap.C @ self.dofmap.u_D))
        # reference force: the load, the internal and contact forces, and the round-off floor of
        # K·u (the norm of |K|·|u|, times 1e-12/rtol so that it binds only near machine precision)
        # (only for a Newton iteration's own check: the line search's evaluations use R alone)
        floor = 1e-12 / self.settings.rtol * np.linalg.norm(self.Kabs @ np.abs(u)) if with_tangent else 0.0
        ref = max(np.linalg.norm(Ku), np.linalg.norm(f_ext), np.linalg.norm(fc), floor, 1e-30)
        return R, rc, ref, st, Kc

    def internal_force(self, u: np.ndarray) -> np.ndarray:
        """Internal (elastic) force of the bodies at u (N, full DOF space): K u in the linear model,
        the total Lagrangian one of :mod:`fem.total_lagrangian` in the nonlinear model."""
        if self.elastic is None:
            return self.K @ u
        t0 = time.perf_counter()
        f = self.elastic.force(u)
        self.stats["internal_force_time_s"] += time.perf_counter() - t0
        return f

    # a Newton iteration whose residual fell by less than this factor gets a fresh elastic tangent
    # (nonlinear model): the kept one would contract no faster (modified Newton)
    TANGENT_CONTRACTION = 0.2

    def _elastic_part(self) -> UpperPart | None:
        """The nonlinear bodies' tangent for this Newton iteration: the one last assembled, which
        the kept factor holds, so that operator and factor agree; reassembled at the current u
        only when there is none yet or the last iteration contracted slowly (``_tangent_due``,
        set with the refactorisation it triggers). A contact active set that moves brings a new
        factorisation with the same elastic tangent: a modified Newton step on the elastic part.
        The residual is always the exact one, so the solution does not depend on the choice,
        only the iteration count. Measured on the coarse dca160 (precise design): 11 tangent
        assemblies instead of 27 (one per factorisation), the same 30 Newton iterations, every
        metric equal to 1e-9 relative (CHANGELOG.md)."""
        if self.elastic is None:
            return None
        if self._el_tangent is None or self._tangent_due:
            self.elastic_tangent(self.u())
        self._tangent_due = False
        return self._el_tangent

    def elastic_tangent(self, u: np.ndarray) -> UpperPart | None:
        """The nonlinear bodies' tangent at u (q space, upper triangle; None in the linear model,
        whose tangent is the constant KT), assembled afresh."""
        if self.elastic is None:
            return None
        t0 = time.perf_counter()
        self._el_tangent = UpperPart(self.elastic.tangent_upper(u), self.elastic)
        self.stats["tangent_assemblies"] += 1
        self.stats["tangent_time_s"] += time.perf_counter() - t0
        return self._el_tangent

    def saddle(self, Kc: sparse.spmatrix | None) -> tuple[sparse.csr_matrix, sparse.csr_matrix | None]:
        """The Newton matrix [[Tᵀ(K + Kc)T, Cqᵀ], [Cq, 0]] (scaled constraint rows) as its constant
        part A0 (built once per q spring) and the contact block TᵀKcT in A0's shape (None without
        contact): the linear solver keeps A0's layout and adds only the few contact entries."""
        if self._A0 is None:
            nc = self.Cq.shape[0]
            KT, Cq = self.KT, self.Cq
            if self.held:   # held columns: unit rows and columns (hold)
                h = np.zeros(KT.shape[0])
                h[list(self.held)] = 1.0
                P = sparse.diags(1.0 - h)
                KT = (P @ KT @ P + sparse.diags(h * float(np.abs(self.K.diagonal()).max()))).tocsr()
                Cq = (Cq @ P).tocsr()
            self._A0 = (sparse.bmat([[KT, self.cscale * Cq.T], [self.cscale * Cq, None]],
                                    format="csr") if nc else KT.tocsr())
        if Kc is None or Kc.nnz == 0:
            return self._A0, None
        return self._A0, self._to_saddle(Kc)

    def _to_saddle(self, Kc: sparse.spmatrix) -> sparse.csr_matrix:
        """A full-DOF matrix in the q space, padded to the saddle matrix's shape."""
        T = self.dofmap.T
        KcT = (T.T @ Kc @ T).tocsr()
        KcT.resize(self._A0.shape)
        return KcT

    def _potential_pattern(self) -> sparse.csr_matrix:
        """Pattern (saddle indices) of every contact coupling the current geometry could activate:
        each pair's tangent with all its found, candidate nodes active. Handed to the linear
        solver, which adds it when it has to analyse a new pattern anyway, so that the couplings
        of later active sets need no new analysis."""
        st = self.states(self.u())
        P = None
        for p, x in zip(self.pairs, st):
            k = p.potential_pattern(x)
            if k is not None and k.nnz:
                P = k if P is None else P + k
        if P is None:
            return sparse.csr_matrix(self._A0.shape)
        P.data[:] = 1.0
        return self._to_saddle(P)

    def _refresh_if_active_set_moved(self, act: np.ndarray) -> None:
        """Refactorise directly when the contact active set moved by more nodes than the Krylov
        correction can absorb: A_old⁻¹A − I then has rank ≈ 2 × (nodes switched), and GMRES(m)
        needs about that many iterations; trying it first would only waste m solves."""
        prev = self._factored_active
        if prev is None or prev.shape != act.shape or int(np.sum(prev != act)) > self.lin.max_krylov // 2:
            self.lin.refresh_next = True

    # ------------------------------------------------------------------ one increment
    def newton(self, f_ext: np.ndarray, rec: dict, rtol: float | None = None) -> bool:
        s = self.settings
        rtol = s.rtol if rtol is None else rtol
        nq = self.dofmap.nq
        res_hist = rec.setdefault("residuals", [])
        mine: list[float] = []   # this call's residuals (res_hist holds the increment's passes)
        sets: list[bytes] = []   # and its active sets
        for it in range(s.max_newton):
            R, rc, ref, st, Kc = self.residual(self.q, self.mu, f_ext, with_tangent=True)
            norm = np.sqrt(np.linalg.norm(R) ** 2 + np.linalg.norm(rc) ** 2)
            res_hist.append(norm / ref)
            mine.append(norm / ref)
            act_now = np.concatenate([x.pn > 0 for x in st]) if st else np.zeros(0, bool)
            sets.append(act_now.tobytes())
            log.info("  newton %2d  |R|/ref %.3e  active %s  factorizations %d  t %.1f s", it, norm / ref,
                     [int(np.count_nonzero(x.pn > 0)) for x in st], self.lin.stats["factorizations"],
                     time.perf_counter() - self._t0)
            if not np.isfinite(norm):
                rec["reason"] = "non-finite residual"
                return False
            if norm <= rtol * ref:
                rec["iterations"] = rec.get("iterations", 0) + it
                return True
            if self._stalled(mine, sets, rtol):
                rec["iterations"] = rec.get("iterations", 0) + it
                # the accepted state's own relative residual, and the largest of the window
                rec.setdefault("accepted_at_floor", []).append(
                    {"residual": float(mine[-1]), "window_max": float(max(mine[-s.stall_iterations:])),
                     "rtol": float(rtol)})
                self.stats["floor_accepts"] = self.stats.get("floor_accepts", 0) + 1
                log.info("  newton: residual floor accepted at %.3e (window max %.3e, rtol %.1e): no decrease "
                         "in %d iterations", mine[-1], max(mine[-s.stall_iterations:]), rtol, s.stall_iterations)
                return True
            A, dA = self.saddle(Kc)
            act = act_now
            self._refresh_if_active_set_moved(act)
            if self.elastic is not None and len(mine) >= 2 and mine[-1] > self.TANGENT_CONTRACTION * mine[-2]:
                self.lin.refresh_next = True    # slow contraction: a fresh elastic tangent (and factor)
                self._tangent_due = True
            Ael = self._elastic_part()
            nfac = self.lin.stats["factorizations"]
            t0 = time.perf_counter()
            rhs = -np.concatenate([R - self.cscale * (self.Cq.T @ self.mu), rc])
            try:
                sol = self.lin.solve(A, rhs, dA, Ael)  # the multiplier unknown is μ_new (not an increment)
            except RuntimeError as exc:
                rec["reason"] = f"singular tangent ({exc})"
                return False
            self.stats["solve_time_s"] += time.perf_counter() - t0
            self.stats["newton_iterations"] += 1
            if self.lin.stats["factorizations"] > nfac:
                self._factored_active = act
            dq, mu_new = sol[:nq], sol[nq:]
            if not np.all(np.isfinite(dq)):
                rec["reason"] = "singular tangent (non-finite update)"
                return False
            for idx, cap in self.step_caps.items():  # e.g. the CS ring rotation: |Δθ| ≤ cap per iteration
                if abs(dq[idx]) > cap:
                    dq = dq * (cap / abs(dq[idx]))
            # R is linear in μ: the line search's R(q, μ_new) at α = 0 needs no new contact evaluation
            R0 = R + self.cscale * (self.Cq.T @ (mu_new - self.mu))
            alpha = self._line_search(dq, mu_new, f_ext, s.line_search, R0, R)
            rec.setdefault("alphas", []).append(alpha)
            self.q = self.q + alpha * dq
            self.mu = mu_new
        rec["iterations"] = rec.get("iterations", 0) + s.max_newton
        rec["reason"] = f"Newton did not converge in {s.max_newton} iterations"
        return False

    def _stalled(self, res: list[float], sets: list[bytes], rtol: float) -> bool:
        """The relative residuals ``res`` of this Newton loop have reached a floor above rtol: over
        the last ``stall_iterations`` the contact active sets (``sets``) did not change, every
        residual lies below ``stall_factor`` × rtol, and none of the later ones is below half the
        first. Measured on the fine dca160 mesh (precise design, load step, rtol 1e-8): with the
        active set fixed and no new factorisation the iterates alternate between 1.5e-8 and
        9.6e-8 for 25 iterations, so the loop would end in cut-backs of a converged state. (The
        likely floor: the master normal is discontinuous across the junctions of P2 facets, and
        the tip cores' 0.2 µm facets carry ≈ 3 GPa.)"""
        s = self.settings
        k = s.stall_iterations
        if len(res) < k or len(set(sets[-k:])) != 1:
            return False
        last = res[-k:]
        return max(last) <= s.stall_factor * rtol and min(last[1:]) > 0.5 * last[0]

    def _line_search(self, dq, mu, f_ext, maxit: int, R0: np.ndarray | None = None,
                     R_start: np.ndarray | None = None) -> float:
        """Step length α ∈ (0, 1] where the directional derivative of the energy, s(α) = R(q + α·dq)·dq,
        changes sign (Illinois regula falsi), α = 1 if the full step is still descending.

        The problem is a minimisation (elastic energy + augmented-Lagrangian contact energy on the
        linear constraint manifold), so s is monotone along the Newton direction; this stops the
        cycling of the semi-smooth Newton between "all in" and "all out" active sets on flexible
        bodies, where the pressures are tiny and the gap's curvature over one step exceeds p/ε.

        Only the contact forces are evaluated along the line: the rest of R is affine in q (linear
        model) or modelled by its tangent (nonlinear model: the elastic forces' remainder over the
        step is O(α²·|Δ∇u|²), and the next Newton iteration evaluates the exact residual at the
        accepted point, so the model only chooses α), so s(α) = R0·dq + α·dqᵀK_T dq +
        (f_c(q) − f_c(q + α·dq))·T dq with one product K_T dq per search (K_T = TᵀKT plus the q
        springs and the nonlinear bodies' tangent; R0 the residual at q with the new μ).
        """
        if R0 is None:
            R0 = self.residual(self.q, mu, f_ext)[0]
        slope, R_at = self._slope(dq, R0)
        s0 = float(R0 @ dq)
        s1, f1 = slope(1.0)
        if s0 >= 0 or s1 <= 0:
            return 1.0
        if self.full_step_if_residual_drops:
            # R_start: the residual at the start of the iteration (q, its μ), if the caller has it
            if R_start is None:
                R_start = self.residual(self.q, self.mu, f_ext)[0]
            if np.linalg.norm(R_at(1.0, f1)) < np.linalg.norm(R_start):
                return 1.0  # overshoots the energy minimum along dq, but activates the new contacts
        a0, a1, side = 0.0, 1.0, 0
        for _ in range(maxit):
            a = (a0 * s1 - a1 * s0) / (s1 - s0)
            sa = slope(a)[0]
            if abs(sa) <= 0.1 * abs(s0 if side == 0 else min(abs(s0), abs(s1))):
                return a
            if sa < 0:
                a0, s0 = a, sa
                if side == -1:
                    s1 *= 0.5
                side = -1
            else:
                a1, s1 = a, sa
                if side == 1:
                    s0 *= 0.5
                side = 1
        return a

    def _slope(self, dq: np.ndarray, R0: np.ndarray):
        """The line search's functions along q + α·dq: ``slope(α)`` → (R(q + α·dq)·dq, the
        contact force there) and ``R_at(α, f)`` → the residual vector, from R0 = R(q) (with the
        iteration's μ) and one product K_T dq: the rest of R is affine in q (or modelled by its
        tangent, see _line_search)."""
        w = self.dofmap.T @ dq
        KTdq = self.KT @ dq
        if self._el_tangent is not None:
            KTdq = KTdq + self._el_tangent.matvec(dq)
        held = list(self.held)   # their rows have no residual (and dq is 0 there)
        fc0 = self._contact_force(self.u())
        s0, c1 = float(R0 @ dq), float(KTdq @ dq)

        def slope(a: float):
            fa = self._contact_force(self.u(self.q + a * dq))
            return s0 + a * c1 + float((fc0 - fa) @ w), fa

        def R_at(a: float, fa: np.ndarray) -> np.ndarray:
            R = R0 + a * KTdq + self.dofmap.T.T @ (fc0 - fa)
            if held:
                R[held] = 0.0
            return R

        return slope, R_at

    def _contact_force(self, u: np.ndarray) -> np.ndarray:
        """Σ of the pairs' contact forces at u (N, full DOF space), without their tangents."""
        fc = np.zeros(self.K.shape[0])
        for p, x in zip(self.pairs, self.states(u)):
            fc += p.force(x)
        return fc

    def increment(self, f_ext: np.ndarray, rec: dict) -> bool:
        """Newton + Uzawa at fixed load until residual, penetration and multipliers are converged."""
        s = self.settings
        v_prev = np.full(len(self.pairs), np.inf)
        rec["penetration_mm"] = []
        loose = max(s.rtol, s.uzawa_rtol)
        for k in range(s.max_uzawa):
            # the multipliers of this pass are provisional unless they already meet their targets:
            # solve to the loose tolerance first, to the full one only when they do
            if not self.newton(f_ext, rec, rtol=loose):
                return False
            st, v = self._violations()
            if v.max(initial=0.0) <= 1.0 and loose > s.rtol:
                if not self.newton(f_ext, rec):
                    return False
                st, v = self._violations()
            pen = max([p.penetration(x) for p, x in zip(self.pairs, st)] + [0.0])
            # complementarity as well as penetration: multipliers carried from the previous
            # increment can hold pressure on a gap that has opened since
            opn = max([p.open_pressure(x) for p, x in zip(self.pairs, st)] + [0.0])
            dp = max([p.pressure_error(x) for p, x in zip(self.pairs, st)] + [0.0])
            rec["penetration_mm"].append(pen)
            rec.setdefault("open_gap_mm", []).append(opn)
            rec.setdefault("pressure_error", []).append(dp)
            rec["uzawa"] = k + 1
            if v.max(initial=0.0) <= 1.0:
                return True
            for i, (p, x) in enumerate(zip(self.pairs, st)):
                p.uzawa(x)
                if 1.0 < v[i] > 0.5 * v_prev[i]:
                    p.eps = p.eps * 10.0
            v_prev = v
        rec["reason"] = (f"penetration {pen:.3e} mm or pressurised gap {opn:.3e} mm > {s.max_penetration:.3e} mm, "
                         f"or pressure error {dp:.3g} > {s.pressure_rtol:.3g} of the peak, "
                         f"after {s.max_uzawa} Uzawa updates")
        return False

    def _violations(self):
        """Contact states at the current u and each pair's normalised violation
        max(penetration, pressurised gap)/max_penetration ∨ pressure error/pressure_rtol (≤ 1: met)."""
        s = self.settings
        st = self.states(self.u())
        v = np.array([max(max(p.penetration(x), p.open_pressure(x)) / s.max_penetration,
                          p.pressure_error(x) / s.pressure_rtol) if p.enabled else 0.0
                      for p, x in zip(self.pairs, st)])
        return st, v

    # ------------------------------------------------------------------ a step
    def run_step(self, step: Step) -> list[dict]:
        """Run a step from t = 0 to 1; returns the increment records; raises StepFailed."""
        s = self.settings
        t, dt0 = 0.0, 1.0 / step.increments
        dt, cuts = dt0, 0
        records, failed = [], []
        prev = None  # (t, q) of the previous converged state of this step: secant predictor
        while t < 1.0 - 1e-12:
            t1 = min(1.0, t + dt)
            snap = self.snapshot()
            if self._settled:
                self._carry_pressures()
            if prev is not None and t > prev[0]:
                self.q = self.q + (t1 - t) / (t - prev[0]) * (self.q - prev[1])
            rec = {"step": step.name, "t": t1, "dt": t1 - t, "cutbacks": cuts}
            t0 = time.perf_counter()
            self.uD_t = step.u_D_scale(t1)
            f_ext = step.apply(t1)
            if step.on_start is not None:
                step.on_start(t1, self.u(), self.pairs)
            ok = self.increment(f_ext, rec)
            rec["time_s"] = time.perf_counter() - t0
            _progress(self.label, rec, ok)
            if ok:
                self._settled = True
                records.append(rec)
                prev = (t, snap[0])
                t = t1
                dt = min(dt0, 2 * dt) if cuts else dt
                continue
            failed.append(rec)
            self.restore(snap)
            prev = None
            step.apply(t)
            cuts += 1
            if cuts > s.max_cutbacks:
                raise StepFailed(step.name, t1, records + failed)
            dt = 0.5 * (t1 - t)  # half the increment that failed (not of a nominal step the end of the step cut short)
        return records

    # ------------------------------------------------------------------ reports
    def reaction_rows(self) -> dict[str, float]:
        """Generalised reaction of every constraint row (N, or N·mm for rotations)."""
        return {n: float(-self.cscale * m) for n, m in zip(self.dofmap.row_names, self.mu)}

    def constraint_reaction_vector(self, f_nodal: np.ndarray | None = None) -> np.ndarray:
        """Nodal reaction forces of the multiplier rows and the ties (N), in the full DOF space: a
        tie's force at its two DOFs is what their equilibrium lacks, −(K u − f_contact − f_nodal)
        (``f_nodal``: external nodal forces in the full space, if any act there)."""
        r = -self.cscale * (self.dofmap.C.T @ self.mu)
        t = self.dofmap.tied
        if t.size:
            u = self.u()
            fc = self._contact_force(u)
            if f_nodal is not None:
                fc = fc + f_nodal
            r[t] = -(self.internal_force(u) - fc)[t]   # the rows' share at these DOFs included
        return r
