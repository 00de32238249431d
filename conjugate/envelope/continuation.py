"""Pseudo-arclength continuation of the zero set of a smooth function of two variables.

Generic engine, used by :mod:`conjugate.envelope.branches` on each smooth cell of the equation of meshing
(tested on analytic functions in ``tests/test_continuation.py``). ``F(u, x) -> (f, f_u, f_x)`` is
vectorised; the cell is the rectangle [u0, u1] × [x0, x1]; lengths are measured in the scaled
coordinates (u/su, x/sx).

From a point on f = 0 the curve is followed in steps of arclength h:

- *predictor*: a batch of K points at arclengths h, 2h, …, Kh on the osculating circle (tangent
  t = ∇f turned by 90°, curvature from the last step), with their predicted tangents;
- *corrector*: Newton along the normal of each predicted point, i.e. on f = 0 with the
  pseudo-arclength constraint t_j·(z − z_j) = 0, vectorised over the batch; guarded: a correction
  that differs from its predecessor's by more than h/4, a contraction of the Newton steps worse
  than 1/2 or more than 8 iterations rejects the point — so the corrector cannot leap to another
  branch lying further than h/4 from the one it follows (the caller keeps h below the spacing of
  the branches it must separate);
- *acceptance*: the longest prefix of the batch whose points converged, whose exact tangents turn
  by at most ``turn_max`` per step and along which the curve moves forward;
- *step control*: h grows (×1.5, up to h_max) after an easy batch (few Newton iterations, small
  turning) and shrinks (×0.5) when a batch is cut short; below h_min the curve ends with a
  recorded ``stall`` (never silently);
- *ends*: where a step leaves the cell the crossing with its edge is solved exactly (Newton on the
  edge inside the step's bracket, else Brent's method along the step); a curve that comes back to
  its start is closed there.

Folds in u or x need nothing special: the curve is parametrised by its own arclength.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

EDGES = ("u0", "u1", "x0", "x1")


@dataclass
class Traced:
    """One traced curve in a cell: ordered points (n, 2) as (u, x), unit tangents in scaled
    coordinates, and what ends it at each side: an edge name, "closed" or "stall"."""

    z: np.ndarray
    t: np.ndarray
    ends: tuple[str, str]
    closed: bool = False
    stalls: list[tuple[float, float, str]] = field(default_factory=list)
    evaluations: int = 0


@dataclass
class Continuation:
    """Continuation of the zeros of ``F`` in the cell ``box`` = (u0, u1, x0, x1).

    Parameters
    ----------
    F : (u, x) -> (f, f_u, f_x), vectorised
    box : the cell (u0, u1, x0, x1)
    scale : (su, sx): u/su and x/sx are the coordinates in which lengths and angles are measured
    h_max : largest step (scaled)
    h_min : smallest step before the curve is ended as a stall
    turn_max : largest turn of the tangent per step (rad)
    batch : points per predictor batch
    tol : Newton tolerance of the corrector (scaled): the curve's points follow the branch (its
        topology); exact points are the edge crossings and what the caller polishes
    edge_tol : Newton tolerance of the edge crossings, which end the curve exactly (scaled)
    max_points : a curve longer than this ends as a stall
    """

    F: object
    box: tuple[float, float, float, float]
    scale: tuple[float, float]
    h_max: float
    h_min: float = 1e-9
    turn_max: float = math.radians(8.0)
    batch: int = 32
    tol: float = 1e-10
    edge_tol: float = 1e-14
    max_points: int = 200000
    evaluations: int = 0

    # ------------------------------------------------------------ scaled helpers
    def _eval(self, Z: np.ndarray):
        """f and the scaled gradient at scaled points Z (..., 2)."""
        su, sx = self.scale
        f, fu, fx = self.F(Z[..., 0] * su, Z[..., 1] * sx)
        self.evaluations += int(np.size(f))
        return f, np.stack([fu * su, fx * sx], -1)

    def _box_scaled(self) -> np.ndarray:
        u0, u1, x0, x1 = self.box
        su, sx = self.scale
        return np.array([u0 / su, u1 / su, x0 / sx, x1 / sx])

    @staticmethod
    def _rot(v: np.ndarray) -> np.ndarray:
        """v turned by +90°."""
        return np.stack([-v[..., 1], v[..., 0]], -1)

    def _tangent(self, G: np.ndarray, ref: np.ndarray | None = None) -> np.ndarray:
        t = self._rot(G) / np.linalg.norm(G, axis=-1, keepdims=True)
        if ref is not None:
            t = np.where((np.sum(t * ref, -1) < 0)[..., None], -t, t)
        return t

    def _inside(self, Z: np.ndarray, slack: float = 1e-14) -> np.ndarray:
        b = self._box_scaled()
        return ((Z[..., 0] >= b[0] - slack) & (Z[..., 0] <= b[1] + slack)
                & (Z[..., 1] >= b[2] - slack) & (Z[..., 1] <= b[3] + slack))

    # ------------------------------------------------------------ correction of a start point
    def correct(self, u: np.ndarray, x: np.ndarray, radius: float, iters: int = 30):
        """Move points onto f = 0 along their gradient line (Newton, damped to ``radius`` scaled).

        Returns (u, x, ok): ok where Newton converged within ``radius`` of the start.
        """
        su, sx = self.scale
        Z0 = np.stack([np.asarray(u, float) / su, np.asarray(x, float) / sx], -1)
        f, G = self._eval(Z0)
        n = G / np.linalg.norm(G, axis=-1, keepdims=True)
        a = np.zeros(len(Z0))
        ok = np.zeros(len(Z0), bool)
        last = np.full(len(Z0), np.inf)
        for _ in range(iters):
            Z = Z0 + a[:, None] * n
            f, G = self._eval(Z)
            d = np.sum(G * n, -1)
            step = np.where(np.abs(d) > 0, -f / np.where(d == 0, 1.0, d), np.inf)
            a = a + np.where(ok, 0.0, step)
            slow = np.abs(step) > 0.5 * last
            noise = np.abs(step) < 100 * self.tol
            conv = (np.abs(step) < self.tol) | (slow & noise)
            bad = ~np.isfinite(a) | (np.abs(a) > radius) | (slow & ~noise)
            ok |= conv & ~bad
            last = np.where(ok, 0.0, np.abs(step))
            if np.all(ok | bad):
                break
        Z = Z0 + np.where(np.isfinite(a), a, 0.0)[:, None] * n
        ok &= self._inside(Z)
        return Z[:, 0] * su, Z[:, 1] * sx, ok

    # ------------------------------------------------------------ one direction
    def _march(self, Z0: np.ndarray, T0: np.ndarray, h0: float, start: np.ndarray | None):
        """Follow the curve from Z0 in direction T0; returns (points, tangents, end kind, stalls).

        Each step predicts a batch of K points along the osculating circle (:meth:`_predict`),
        corrects them onto the curve along their normals (:meth:`_correct`), accepts the longest
        prefix that converged, moves forward and turns little (:meth:`_accepted`), then ends at the
        cell's edge or back at ``start``, or adapts the step (:meth:`_next_h`)."""
        pts, tans = [Z0], [T0]
        Z, T, h = Z0, T0, h0
        kappa = self._curvature(Z0, T0)
        stalls: list[tuple[float, float, str]] = []
        length = 0.0
        box = self._box_scaled()
        while True:
            if len(pts) > self.max_points:
                stalls.append((*self._phys(Z), "too many points"))
                return pts, tans, "stall", stalls
            if abs(kappa) > 0:
                h = min(h, 0.8 * self.turn_max / abs(kappa))
            K = self._batch_size(Z, T, h, box)
            P, Tp, Np = self._predict(Z, T, h, kappa, K)
            a, conv, bad, iters, contraction, G = self._correct(P, Np, h)
            Zc, That, chord, turn, J = self._accepted(Z, T, P, Np, Tp, a, G, conv & ~bad)
            if J == 0:
                h *= 0.5
                if h < self.h_min:
                    stalls.append((*self._phys(Z), "corrector failed at the smallest step"))
                    return pts, tans, "stall", stalls
                continue
            Zacc, Tacc = Zc[:J], That[:J]
            # leaving the cell?
            ins = self._inside(Zacc)
            if not ins.all():
                j = int(np.argmin(ins))
                A = Zacc[j - 1] if j > 0 else Z
                TA = Tacc[j - 1] if j > 0 else T
                pts += list(Zacc[:j])
                tans += list(Tacc[:j])
                end, ze, te = self._edge_crossing(A, TA, Zacc[j], Tacc[j])
                if end == "stall":
                    stalls.append((*self._phys(A), "edge crossing not solved"))
                    return pts, tans, "stall", stalls
                if np.linalg.norm(ze - pts[-1]) > 1e-13:
                    pts.append(ze)
                    tans.append(te)
                return pts, tans, end, stalls
            # back at the start? (closed curve)
            if start is not None and length > 3 * h:
                seg0 = np.vstack([Z[None], Zacc[:-1]])
                hit = _near_segment(start, seg0, Zacc, tol=1e-9 + np.linalg.norm(Zacc - seg0, axis=1)
                                    * np.maximum(turn[:J], 1e-3) * 0.25)
                if hit is not None:
                    pts += list(Zacc[:hit - 1])
                    tans += list(Tacc[:hit - 1])
                    return pts, tans, "closed", stalls
            pts += list(Zacc)
            tans += list(Tacc)
            length += float(np.sum(np.linalg.norm(chord[:J], axis=1)))
            # curvature from the last accepted step, step control
            Tp_ = Tacc[-2] if J > 1 else T
            dth = math.atan2(float(Tp_[0] * Tacc[-1][1] - Tp_[1] * Tacc[-1][0]),
                             float(np.dot(Tacc[-2] if J > 1 else T, Tacc[-1])))
            kappa = dth / max(float(np.linalg.norm(chord[J - 1])), 1e-300)
            Z, T = Zacc[-1], Tacc[-1]
            h = self._next_h(h, J, K, iters, contraction, turn)

    def _batch_size(self, Z: np.ndarray, T: np.ndarray, h: float, box: np.ndarray) -> int:
        """Points predicted in one step: no further ahead than the cell's edge along the tangent (and
        two steps beyond), between 2 and ``batch``."""
        with np.errstate(divide="ignore", invalid="ignore"):
            ds = np.concatenate([(box[:2] - Z[0]) / T[0], (box[2:] - Z[1]) / T[1]])
        ds = ds[np.isfinite(ds) & (ds > 0)]
        return int(np.clip(math.ceil(ds.min() / h) + 2 if len(ds) else self.batch, 2, self.batch))

    def _predict(self, Z: np.ndarray, T: np.ndarray, h: float, kappa: float, K: int):
        """K points at arc lengths h, 2h, … Kh along the circle of curvature ``kappa`` through Z with
        tangent T (a parabola where κs is negligible), their tangents and normals (scaled frame)."""
        s = h * np.arange(1, K + 1)
        ks = kappa * s
        N = self._rot(T)
        if abs(kappa) * s[-1] > 1e-8:
            P = Z + np.outer(np.sin(ks) / kappa, T) + np.outer((1 - np.cos(ks)) / kappa, N)
        else:
            P = Z + np.outer(s, T) + np.outer(0.5 * kappa * s * s, N)
        Tp = np.outer(np.cos(ks), T) + np.outer(np.sin(ks), N)
        return P, Tp, self._rot(Tp)

    def _correct(self, P: np.ndarray, Np: np.ndarray, h: float):
        """Newton along the normals Np from the predicted points P, every point at once (≤ 8 sweeps).

        Returns (offsets a, converged, bad, iterations, contraction of the second step, ∇f at the
        last sweep's points); a point is bad when its offset is not finite, leaps from its
        neighbour's by more than h/4, or its steps stop shrinking above the round-off floor."""
        K = len(P)
        a = np.zeros(K)
        conv = np.zeros(K, bool)
        bad = np.zeros(K, bool)
        last = np.full(K, np.inf)
        iters = np.zeros(K, int)
        contraction = np.zeros(K)
        first = np.zeros(K)
        for it in range(8):
            Zc = P + a[:, None] * Np
            f, G = self._eval(Zc)      # G also gives the tangents: the last step is below tol
            d = np.sum(G * Np, -1)
            with np.errstate(divide="ignore", invalid="ignore"):
                step = -f / d
            live = ~conv & ~bad
            step = np.where(live, step, 0.0)
            a = a + step
            iters += live
            if it == 0:
                first = np.abs(step)
            elif it == 1:
                contraction = np.where(first > 1e-12, np.abs(step) / np.maximum(first, 1e-300), 0.0)
            slow = np.abs(step) > 0.5 * last
            noise = np.abs(step) < 100 * self.tol     # round-off floor of f: stagnation is convergence
            # anti-jump: the correction may grow along the batch (prediction error ∝ s³) but not
            # leap between neighbours: |α_j − α_{j−1}| ≤ h/4 (α_0 = 0)
            leap = np.abs(np.diff(np.concatenate([[0.0], np.where(np.isfinite(a), a, np.inf)]))) > 0.25 * h
            bad |= live & (~np.isfinite(a) | leap | (slow & ~noise))
            conv |= live & ~bad & ((np.abs(step) < self.tol) | (slow & noise))
            last = np.where(live, np.abs(step), last)
            if np.all(conv | bad) or (bad.any() and conv[:int(np.argmax(bad))].all()):
                break          # the prefix that can be accepted is settled
        return a, conv, bad, iters, contraction, G

    def _accepted(self, Z, T, P, Np, Tp, a, G, ok):
        """The corrected points and tangents, the chords and turns from point to point, and J, the
        length of the prefix that converged (``ok``), moves forward and turns at most ``turn_max``."""
        Zc = P + np.where(np.isfinite(a), a, 0.0)[:, None] * Np
        That = self._tangent(G, Tp)
        prevZ = np.vstack([Z[None], Zc[:-1]])
        prevT = np.vstack([T[None], That[:-1]])
        chord = Zc - prevZ
        turn = np.arccos(np.clip(np.sum(That * prevT, -1), -1.0, 1.0))
        fwd = (np.sum(chord * prevT, -1) > 0) & (np.sum(chord * That, -1) > 0)
        good = ok & fwd & (turn <= self.turn_max)
        J = int(np.argmin(good)) if not good.all() else len(P)
        return Zc, That, chord, turn, J

    def _next_h(self, h: float, J: int, K: int, iters, contraction, turn) -> float:
        """Step control: ×1.5 (to h_max) after an easy batch (all accepted, ≤ 4 iterations, fast
        contraction, little turning), ×0.5 if less than half was accepted; at least h_min."""
        easy = (J == K and iters[:J].max() <= 4 and np.max(contraction[:J]) < 0.1
                and np.max(turn[:J]) < self.turn_max / 3)
        if easy:
            h = min(1.5 * h, self.h_max)
        elif J < K // 2:
            h *= 0.5
        return max(h, self.h_min)

    def _curvature(self, Z: np.ndarray, T: np.ndarray, d: float = 1e-6) -> float:
        """Signed curvature of the level curve at Z (scaled), κ = −t·H·t/|∇f| · (orientation), with
        t·H·t from central differences of the exact gradient along the tangent."""
        _, G = self._eval(np.stack([Z, Z + d * T, Z - d * T]))
        tht = float((G[1] - G[2]) @ T) / (2 * d)
        g = float(np.linalg.norm(G[0]))
        # the normal N = rot(T) points along −∇f for the tangent convention t = rot(∇f)/|∇f|
        sgn = -1.0 if float(G[0] @ self._rot(T)) < 0 else 1.0
        return -sgn * tht / g if g > 0 else 0.0

    def _phys(self, Z: np.ndarray) -> tuple[float, float]:
        return float(Z[0] * self.scale[0]), float(Z[1] * self.scale[1])

    def _edge_crossing(self, A, TA, B, TB):
        """Exact crossing with the cell's edge of the curve between A (inside) and B (outside)."""
        b = self._box_scaled()
        lam, edge = 2.0, None
        for e, (c, val) in enumerate(((0, b[0]), (0, b[1]), (1, b[2]), (1, b[3]))):
            den = B[c] - A[c]
            outside = B[c] < val if e % 2 == 0 else B[c] > val
            if outside and den != 0:
                lm = (val - A[c]) / den
                if lm < lam:
                    lam, edge = lm, e
        if edge is None:
            return "stall", A, TA
        c, val = [(0, b[0]), (0, b[1]), (1, b[2]), (1, b[3])][edge]
        o = 1 - c
        lo, hi = sorted((A[o], B[o]))
        span = max(hi - lo, abs(B[c] - A[c]))
        z = np.empty(2)
        z[c] = val
        z[o] = A[o] + lam * (B[o] - A[o])
        ok = False
        last = math.inf
        for _ in range(30):
            f, G = self._eval(z[None])
            if G[0, o] == 0:
                break
            dz = -f[0] / G[0, o]
            z[o] += dz
            if not (lo - 0.5 * span <= z[o] <= hi + 0.5 * span):
                break
            if abs(dz) < self.edge_tol or (abs(dz) < 1e-11 and abs(dz) >= 0.5 * last):
                ok = True     # converged, or stagnating at the round-off floor of f
                break
            last = abs(dz)
        if not ok:  # Brent's method along the step: corrected points on the chord's normals
            N = self._rot((B - A) / np.linalg.norm(B - A))

            def on_curve(l):
                P = A + l * (B - A)
                a, last = 0.0, math.inf
                for _ in range(40):
                    f, G = self._eval((P + a * N)[None])
                    da = -f[0] / float(G[0] @ N)
                    a += da
                    if abs(da) < self.edge_tol or (abs(da) < 1e-11 and abs(da) >= 0.5 * last):
                        break
                    last = abs(da)
                return P + a * N

            try:
                l = optimize.brentq(lambda l: on_curve(l)[c] - val, 0.0, 1.0, xtol=1e-15)
            except ValueError:
                return "stall", A, TA
            z = on_curve(l)
            z[c] = val
        _, G = self._eval(z[None])
        return EDGES[edge], z, self._tangent(G[0], TA)

    # ------------------------------------------------------------ a whole curve
    def trace(self, u: float, x: float, h0: float | None = None) -> Traced:
        """The whole curve through the point (u, x) on f = 0 (both directions from it)."""
        su, sx = self.scale
        Z0 = np.array([u / su, x / sx])
        _, G = self._eval(Z0[None])
        T0 = self._tangent(G[0])
        h0 = self.h_max if h0 is None else h0
        fw, tf, end_f, st_f = self._march(Z0, T0, h0, Z0)
        if end_f == "closed":
            z = np.array(fw + [Z0])
            t = np.array(tf + [T0])
            return Traced(z * [su, sx], t, ("closed", "closed"), True, st_f, self.evaluations)
        bw, tb, end_b, st_b = self._march(Z0, -T0, h0, None)
        z = np.array(bw[:0:-1] + fw) * [su, sx]
        t = np.array([-v for v in tb[:0:-1]] + tf)
        for j, end in ((0, end_b), (-1, end_f)):   # an edge end lies exactly on the edge (no scaling round-off)
            if end in EDGES:
                e = EDGES.index(end)
                z[j, e // 2] = self.box[e]
        return Traced(z, t, (end_b, end_f), False, st_b + st_f, self.evaluations)


def _near_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray, tol) -> int | None:
    """Index+1 of the first segment (a_i, b_i) passing within tol_i of p, or None."""
    d = b - a
    L2 = np.sum(d * d, 1)
    t = np.clip(np.sum((p - a) * d, 1) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    dist = np.linalg.norm(a + t[:, None] * d - p, axis=1)
    hit = np.nonzero(dist <= tol)[0]
    return int(hit[0]) + 1 if len(hit) else None
