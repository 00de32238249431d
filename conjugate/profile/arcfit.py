"""Fit a manufacturable CS flank (concave arc – straight line – convex arc) to conjugate points.

Frame S2 (mm): origin at the gear centre, Y2 on the tooth-space axis; the points are the
right side of the CS tooth space (x2 > 0), running from the tooth-space bottom (large y2)
towards the CS tooth tip (small y2).

The fitted flank is a G1 chain, parametrised so that tangency holds by construction:

    T  = (xT, yT)                       concave/line tangent point
    d  = (cos α, sin α)                 line direction, pointing from the bottom towards the tip
    n  = (d_y, −d_x)                    unit normal towards the tooth space (free side)
    V  = T + L·d                        line/convex tangent point, L ≥ 0 (L = 0: arcs joined directly)
    Cc = T + ρc·n                       concave-arc centre (in the tooth space)
    Cv = V − ρv·n                       convex-arc centre (in the CS material)

The signed deviation of a point q (positive = q lies in the tooth space, i.e. the fitted CS
flank leaves clearance there) is exact for points near the chain: with t = (q − T)·d,
t < 0 → ρc − |q − Cc|, 0 ≤ t ≤ L → (q − T)·n, t > L → |q − Cv| − ρv (the normals at T
and V bound the pieces' neighbourhoods because the chain is G1).

Two fits (both scipy): ``lsq`` – plain least squares of the signed deviations
(``least_squares``); ``clearance`` – the same objective subject to deviation ≥ 0 at every
conjugate point (``SLSQP``), so the fitted CS material never cuts the envelope of the FS
tooth at a conjugate point: the backlash is then ≥ 0 and bounded by the largest deviation.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import optimize

UM = 1e-3  # one micrometre in mm
MIN_POINTS = 12  # fewest conjugate points the three-piece fit (6 parameters) accepts


@dataclass(frozen=True)
class FlankFit:
    """A fitted concave–line–convex flank in S2 (mm, rad). See the module docstring."""

    xT: float
    yT: float
    alpha: float
    L: float
    rho_c: float
    rho_v: float

    @classmethod
    def from_vector(cls, v) -> "FlankFit":
        return cls(*(float(x) for x in v))

    def vector(self) -> np.ndarray:
        return np.array([self.xT, self.yT, self.alpha, self.L, self.rho_c, self.rho_v])

    @property
    def T(self) -> np.ndarray:
        return np.array([self.xT, self.yT])

    @property
    def d(self) -> np.ndarray:
        return np.array([math.cos(self.alpha), math.sin(self.alpha)])

    @property
    def n(self) -> np.ndarray:
        d = self.d
        return np.array([d[1], -d[0]])

    @property
    def V(self) -> np.ndarray:
        return self.T + self.L * self.d

    @property
    def Cc(self) -> np.ndarray:
        return self.T + self.rho_c * self.n

    @property
    def Cv(self) -> np.ndarray:
        return self.V - self.rho_v * self.n

    def offset(self, delta: float) -> "FlankFit":
        """The parallel chain moved by ``delta`` (mm) along −n, into the CS material: every point's
        deviation grows by exactly delta (T moves, ρc grows, ρv shrinks, the centres stay)."""
        T = self.T - delta * self.n
        return FlankFit(float(T[0]), float(T[1]), self.alpha, self.L, self.rho_c + delta, self.rho_v - delta)

    def piece_of(self, q: np.ndarray) -> np.ndarray:
        """Which piece each point projects to: 2 concave, 1 line, 0 convex (FS-style ids)."""
        t = (np.asarray(q) - self.T) @ self.d
        return np.where(t < 0, 2, np.where(t <= self.L, 1, 0))

    def deviation(self, q: np.ndarray) -> np.ndarray:
        """Signed distance of points q (..., 2) from the chain (mm); > 0 in the tooth space."""
        return _deviation(self.vector(), np.asarray(q, dtype=float))


def _deviation(v: np.ndarray, q: np.ndarray) -> np.ndarray:
    xT, yT, al, L, rc, rv = v
    d = np.array([math.cos(al), math.sin(al)])
    n = np.array([d[1], -d[0]])
    T = np.array([xT, yT])
    rel = q - T
    t = rel @ d
    cc = T + rc * n
    cv = T + L * d - rv * n
    dc = rc - _norm(q - cc)
    dl = rel @ n
    dv = _norm(q - cv) - rv
    return np.where(t < 0, dc, np.where(t <= L, dl, dv))


def _norm(w: np.ndarray) -> np.ndarray:
    """|w| over the last axis (length 2): the operations of ``np.linalg.norm(w, axis=-1)`` (the sum of
    the squares, then the root: the same bits) without its overhead, which dominates on the fit's
    few hundred points."""
    x, y = w[..., 0], w[..., 1]
    return np.sqrt(x * x + y * y)


# ---------------------------------------------------------------------------- initial guess
def circle_fit(q: np.ndarray) -> tuple[np.ndarray, float]:
    """Algebraic (Kåsa) circle through points q (n, 2): centre, radius (mm)."""
    x, y = q[:, 0], q[:, 1]
    x0, y0 = x.mean(), y.mean()
    A = np.column_stack([2 * (x - x0), 2 * (y - y0), np.ones_like(x)])
    b = (x - x0) ** 2 + (y - y0) ** 2
    (cx, cy, c), *_ = np.linalg.lstsq(A, b, rcond=None)
    return np.array([cx + x0, cy + y0]), float(math.sqrt(c + cx**2 + cy**2))


def split_by_curvature(q: np.ndarray, window: int | None = None) -> tuple[int, int]:
    """Indices (i0, i1) such that q[:i0] turn one way (concave), q[i1:] the other (convex).

    q must be ordered along the flank (bottom → tip). The turning of chords ``window`` points (default n/25, robust to sub-µm noise)
    apart is classified as concave (> 0: turning towards the tooth space), straight or convex;
    a straight middle stretch (|turn| below 5 % of the median) becomes the initial line.
    """
    n = len(q)
    w = max(1, min(window or max(5, n // 25), (n - 1) // 4))
    a, b, c = q[:-2 * w], q[w:-w], q[2 * w:]
    u, v = b - a, c - b
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    den = np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1) * np.linalg.norm(c - a, axis=1)
    k = np.divide(2 * cross, den, out=np.zeros_like(cross), where=den > 0)   # repeated points: straight
    # going down the right flank, the concave arc (centre on the free side) turns clockwise here:
    # its free-side normal n = (d_y, −d_x) is d turned by −90°. Concave: cross < 0.
    conc = k < 0
    if conc.all() or (~conc).all():
        raise ValueError("the conjugate points do not change curvature: cannot split them into a "
                         "concave and a convex arc")
    thr = 0.05 * np.median(np.abs(k))
    first_cvx = int(np.argmax(~conc & (np.abs(k) > thr)))
    last_conc = int(len(k) - 1 - np.argmax((conc & (np.abs(k) > thr))[::-1]))
    i0 = min(last_conc, first_cvx) + w
    i1 = max(first_cvx, last_conc) + w
    return max(i0, 3), min(max(i1, i0), n - 3)


def initial_guess(q: np.ndarray) -> np.ndarray:
    """Starting chain from separate circle fits of the concave and convex stretches."""
    i0, i1 = split_by_curvature(q)
    cc, rc = circle_fit(q[:i0])
    cv, rv = circle_fit(q[i1:])
    # the line: direction from the end of the concave stretch to the start of the convex one
    pa, pb = q[i0 - 1], q[min(i1, len(q) - 1)]
    if np.linalg.norm(pb - pa) < 1e-9:
        pb = q[min(i1 + 2, len(q) - 1)]
    dvec = (pb - pa) / np.linalg.norm(pb - pa)
    al = math.atan2(dvec[1], dvec[0])
    n = np.array([dvec[1], -dvec[0]])
    T = cc - rc * n
    L = max(float((cv + rv * n - T) @ dvec), 0.0)
    return np.array([T[0], T[1], al, L, rc, rv])


# ---------------------------------------------------------------------------- fit
@dataclass(frozen=True)
class FitResult:
    """A flank fit and its residuals (deviations in µm, positive = clearance)."""

    fit: FlankFit
    mode: str
    deviation_um: np.ndarray
    pieces: np.ndarray          # 2 concave, 1 line, 0 convex: the piece each point projects to
    lsq: FlankFit               # the unconstrained least-squares fit (for comparison)
    lsq_deviation_um: np.ndarray
    iterations: int
    optimizer: dict | None = None    # clearance mode: SLSQP status, message, restarts, margins (µm)

    @property
    def max_um(self) -> float:
        return float(np.abs(self.deviation_um).max())

    @property
    def rms_um(self) -> float:
        return float(np.sqrt(np.mean(self.deviation_um**2)))


_SCALE = np.array([UM, UM, 1e-3, UM, UM, UM])  # µm for lengths, mrad for the angle


def fit_flank(q: np.ndarray, mode: str = "clearance", x0: np.ndarray | None = None,
              keep_out: np.ndarray | list | None = None, continuous: bool = False,
              min_line: float = 0.0) -> FitResult:
    """Fit the concave–line–convex chain to ordered points q (n, 2) in S2 (mm).

    Parameters
    ----------
    q : conjugate points of the right CS flank, ordered bottom → tip (mm)
    mode : "lsq" (least squares) or "clearance" (least squares with deviation ≥ 0 everywhere)
    x0 : optional starting parameters (xT, yT, α, L, ρc, ρv)
    keep_out : optional (m, 2) points that take no part in the objective but must also keep
        deviation ≥ 0 in "clearance" mode (e.g. the trace of the FS tip corner, which bounds the
        swept region beyond a zone's end; see conjugate.profile.build.corner_trace); a list of
        arrays is a list of separately ordered paths (see ``continuous``)
    continuous : in "clearance" mode, make the constraint hold on the curves through the points,
        not only at them: each constrained point must clear the chain by the margin of
        :func:`continuity_margins` for the chain's own curvature 1/min(ρc, ρv) (q and every
        keep-out path are taken as ordered samples of smooth curves). False keeps the constraint
        at the samples only.
    min_line : shortest line the chain may have (mm): a fitted line 0 < L < min_line (a piece a
        mesher cannot take) is refitted with L = 0, the arcs joined directly.

    Raises ValueError when the optimiser does not converge (message carries its status). An
    SLSQP stall (status 8) is restarted from where it stopped (continuous mode); if it still stalls, the fit is
    accepted only when feasible with a stagnated objective, and ``FitResult.optimizer`` says so.
    """
    if mode not in ("lsq", "clearance"):
        raise ValueError(f"fit mode must be 'lsq' or 'clearance', got {mode!r}")
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != 2 or len(q) < MIN_POINTS:
        raise ValueError(f"need at least {MIN_POINTS} points of shape (n, 2), got {q.shape}")
    v0 = initial_guess(q) if x0 is None else np.asarray(x0, dtype=float)
    out = _fit(q, mode, v0, keep_out, continuous, line=True)
    if 0.0 < out.fit.L < min_line:
        v1 = out.fit.vector()
        v1[3] = 0.0
        out = _fit(q, mode, v1, keep_out, continuous, line=False)
    return out


def _fit(q: np.ndarray, mode: str, v0: np.ndarray, keep_out, continuous: bool, line: bool) -> FitResult:
    """:func:`fit_flank` from the start ``v0``; ``line`` False keeps L at v0's (0: no line).

    The parameters are offsets from v0 scaled by _SCALE (:func:`_scaled`); a least-squares fit first
    (:func:`_lsq`), then for ``clearance`` SLSQP from it shifted clear (:func:`_clearance`)."""
    free = np.array([True, True, True, line, True, True])
    full, res, lb = _scaled(q, v0, free)
    ls = optimize.least_squares(res, np.clip(np.zeros(len(lb)), lb, np.inf), bounds=(lb, np.full(len(lb), np.inf)),
                                xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=20000)
    if ls.status <= 0:
        raise ValueError(f"least-squares arc fit did not converge: {ls.message} (cost {ls.cost:.3g} µm²)")
    lsq = FlankFit.from_vector(v0 + full(ls.x) * _SCALE)
    d_lsq = res(ls.x)
    if mode == "lsq":
        return FitResult(lsq, mode, d_lsq, lsq.piece_of(q), lsq, d_lsq, int(ls.nfev))
    return _clearance(q, v0, free, full, res, lb, ls.x, lsq, d_lsq, keep_out, continuous)


def _scaled(q: np.ndarray, v0: np.ndarray, free: np.ndarray):
    """(full, res, lb): the six parameters from the scaled offsets of the free ones, the deviations
    (µm) of the points q as a function of those offsets, and their lower bounds (L ≥ 0, radii ≥ 1 µm)."""
    def full(zf):   # scaled offsets of the free parameters → all six
        z = np.zeros(6)
        z[free] = zf
        return z

    def res(zf):  # deviations in µm as a function of scaled offsets
        return _deviation(v0 + full(zf) * _SCALE, q) / UM

    lb6 = np.full(6, -np.inf)
    lb6[3] = -v0[3] / UM  # L >= 0
    lb6[4], lb6[5] = (1e-3 - v0[4]) / UM, (1e-3 - v0[5]) / UM
    return full, res, lb6[free]


def _shifted(z6: np.ndarray, nvec: np.ndarray, shift: float) -> np.ndarray:
    """Scaled offsets with T moved along −n by ``shift`` µm and both radii adjusted: the chain's shape
    kept, every point's deviation raised by ``shift``."""
    z6[0] -= shift * nvec[0]
    z6[1] -= shift * nvec[1]
    z6[4] += shift
    z6[5] -= shift
    return z6


def _margin_function(q: np.ndarray, paths: list, v0: np.ndarray, full, continuous: bool, n: int):
    """The clearance each constrained point must keep (µm) as a function of the scaled offsets: zero
    for the sampled fit; for the continuous one, the max over a sample's two intervals of
    A + k_chain(z)·B (:func:`continuity_terms`), with the chain's own curvature bound
    k_chain = 1/min(ρc, ρv) of the parameters being evaluated (no assumed radius), plus
    CLEARANCE_FLOOR_UM; kept per curvature bound (it depends on the radii only)."""
    if not continuous:
        return lambda z: np.zeros(n)
    terms = [continuity_terms(p) for p in [q] + paths]
    A = np.concatenate([t[0] for t in terms]) / UM
    B = np.concatenate([t[1] for t in terms]) / UM
    margins: dict[float, np.ndarray] = {}

    def margin_of(z):
        v = v0 + full(z) * _SCALE
        k_chain = 1.0 / max(min(v[4], v[5]), 1e-300)
        if k_chain not in margins:
            if len(margins) > 64:
                margins.clear()
            margins[k_chain] = np.max(A + k_chain * B, axis=1) + CLEARANCE_FLOOR_UM
        return margins[k_chain]
    return margin_of


def _clearance(q, v0, free, full, res, lb, z_lsq, lsq: FlankFit, d_lsq, keep_out, continuous: bool) -> FitResult:
    """The clearance fit: from the lsq fit shifted to the free side by its worst cut (and further if a
    keep-out point is cut), SLSQP on the squared deviations with every point (and keep-out point) at
    least its margin clear (:func:`_slsqp`)."""
    shift = max(0.0, -d_lsq.min()) + 1e-3
    nvec = lsq.n
    z_start = np.maximum(_shifted(full(z_lsq), nvec, shift)[free], lb)
    paths = [] if keep_out is None else ([np.asarray(keep_out, float)] if not isinstance(keep_out, list)
                                         else [np.asarray(k, float) for k in keep_out])
    paths = [k for k in paths if len(k)]
    qc = q if not paths else np.concatenate([q] + paths)
    margin_of = _margin_function(q, paths, v0, full, continuous, len(qc))

    def cres(z):
        return _deviation(v0 + full(z) * _SCALE, qc) / UM - margin_of(z)

    # start feasible for the keep-out points too
    shift2 = max(0.0, -cres(z_start).min())
    if shift2 > 0:
        z_start = _shifted(full(z_start), nvec, shift2 + 1e-3)[free]
    z, out, restarts, nit, hist = _slsqp(res, cres, z_start, lb, continuous)
    d = res(z)
    dc = cres(z)
    stalled = out.status == 8 and len(hist) >= 3 and np.ptp(hist[-3:]) <= 1e-5 * max(hist[-1], 1e-30)
    if not (out.success or stalled) or dc.min() < -1e-6:
        raise ValueError(f"clearance arc fit did not converge: {out.message}; min deviation "
                         f"{d.min():.3g} µm; objective history {hist[-10:]}")
    fit = FlankFit.from_vector(v0 + full(z) * _SCALE)
    margin = margin_of(z)
    info = {"status": int(out.status), "message": str(out.message), "restarts": restarts,
            "accepted_stalled": bool(not out.success and stalled), "continuous": bool(continuous),
            "margin_max_um": float(margin.max()) if len(margin) else 0.0,
            "constraint_min_um": float(dc.min())}
    if info["accepted_stalled"]:
        warnings.warn(f"clearance arc fit: SLSQP stalled (status 8) after {restarts} restarts; accepted: "
                      f"feasible (constraint min {dc.min():.3g} µm) and objective stagnated", RuntimeWarning,
                      stacklevel=4)
    return FitResult(fit, "clearance", d, fit.piece_of(q), lsq, d_lsq, nit, info)


def _slsqp(res, cres, z_start, lb, continuous: bool):
    """SLSQP on Σ res² subject to cres ≥ 0 from ``z_start``; a stall (status 8, "positive directional
    derivative in line search") is restarted from where it stopped, up to MAX_RESTARTS times, in
    continuous mode (the sampled mode keeps its single run and records the stall). Returns
    (z, the last run's result, restarts, iterations, objective history)."""
    hist = []

    def obj(z):
        r = res(z)
        return float(r @ r)

    def jac(z):
        return 2 * res(z) @ _fd_jac(res, z)

    cons = {"type": "ineq", "fun": cres, "jac": lambda z: _fd_jac(cres, z)}
    z, restarts, nit = z_start, 0, 0
    while True:
        out = optimize.minimize(obj, z, jac=jac, method="SLSQP", constraints=[cons],
                                bounds=list(zip(lb, [None] * len(lb))),
                                options={"maxiter": 500, "ftol": 1e-12},
                                callback=lambda z: hist.append(obj(z)))
        nit += int(out.nit)
        z = out.x
        if out.status != 8 or restarts >= MAX_RESTARTS or not continuous:
            break
        restarts += 1
    return z, out, restarts, nit, hist


def clearance_shift(fit: FlankFit, q: np.ndarray, keep_out: list | None = None, continuous: bool = False) -> float:
    """Smallest move δ ≥ 0 (mm) of the chain along −n (:meth:`FlankFit.offset`, which raises every
    point's deviation by exactly δ) after which the points q and the keep-out paths clear it: at the
    samples, or (``continuous``) by the margins of :func:`continuity_terms` for the moved chain's own
    curvature 1/min(ρc + δ, ρv − δ), plus ``CLEARANCE_FLOOR_UM``, as the clearance fit's constraint."""
    paths = [np.asarray(q, float)] + [np.asarray(k, float) for k in (keep_out or []) if len(k)]
    d = np.concatenate([fit.deviation(p) for p in paths])
    if not continuous:
        return max(0.0, float(-d.min()))
    terms = [continuity_terms(p) for p in paths]
    A, B = np.concatenate([t[0] for t in terms]), np.concatenate([t[1] for t in terms])
    delta = 0.0
    for _ in range(20):     # δ grows monotonically to the fixed point (the margins grow with δ)
        k_chain = 1.0 / min(fit.rho_c + delta, fit.rho_v - delta)
        need = float(np.max(np.max(A + k_chain * B, axis=1) + CLEARANCE_FLOOR_UM * UM - d))
        if need <= delta:
            break
        delta = need
    return max(0.0, delta)


CLEARANCE_FLOOR_UM = 1e-5   # continuous mode: clearance kept above round-off of the chain's evaluation (µm)
MAX_RESTARTS = 3            # SLSQP restarts after a stall


def continuity_terms(p: np.ndarray, gap_factor: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """The two parts of :func:`continuity_margins` per sample and per adjacent interval: arrays A, B of
    shape (n, 2) (mm, mm²) with margin(k_chain) = max(A + k_chain·B) over the two intervals.

    Between two samples a chord h apart, the signed distance d(s) of a smooth curve from the
    G1 chain has |d''| ≤ κ_curve + κ_chain (the distance function's Hessian is bounded by the
    chain's curvature, < k_chain, and the curve's own curvature enters through γ''), so the
    curve dips at most K·h²/8 below the linear interpolation of its end values, with
    K = 2·max(three-point curvature of the neighbouring samples) + k_chain (the factor 2 covers
    the curvature estimate) and h enlarged by 1 % for arc length over chord: A = 2κ·(1.01h)²/8,
    B = (1.01h)²/8. A sample needs the larger margin of its two intervals (column 0: the interval
    before it, 1: after it). Consecutive samples further apart than ``gap_factor`` times the median
    spacing are not one curve (a zone's end) and get no interval (A = B = 0).
    """
    p = np.asarray(p, float)
    n = len(p)
    A, B = np.zeros((n, 2)), np.zeros((n, 2))
    if n < 2:
        return A, B
    h = np.linalg.norm(np.diff(p, axis=0), axis=1)
    link = h <= gap_factor * np.median(h)
    kap = np.zeros(n)
    if n >= 3:
        a, b, c = p[:-2], p[1:-1], p[2:]
        ab, bc, ca = (np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1), np.linalg.norm(a - c, axis=1))
        cr = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
        den = ab * bc * ca
        k3 = np.divide(2 * cr, den, out=np.zeros_like(cr), where=den > 0)
        ok = link[:-1] & link[1:]
        kap[1:-1] = np.where(ok, k3, 0.0)
        kap[0], kap[-1] = kap[1], kap[-2]
    hh = np.where(link, (1.01 * h) ** 2 / 8, 0.0)
    a_int = 2 * np.maximum(kap[:-1], kap[1:]) * hh
    A[1:, 0], B[1:, 0] = a_int, hh        # the interval before sample i + 1
    A[:-1, 1], B[:-1, 1] = a_int, hh      # the interval after sample i
    return A, B


def continuity_margins(p: np.ndarray, k_chain: float, gap_factor: float = 10.0) -> np.ndarray:
    """Clearance (mm) each sample of an ordered curve needs so that the curve clears a G1 chain whose
    curvature is below ``k_chain`` (1/mm) everywhere between the samples, not only at them
    (:func:`continuity_terms`: max over the sample's two intervals of K·h²/8)."""
    A, B = continuity_terms(p, gap_factor)
    return np.max(A + k_chain * B, axis=1)


def _fd_jac(f, z, h: float = 1e-4) -> np.ndarray:
    """Central-difference Jacobian of f at z (6 parameters, scaled units)."""
    cols = []
    for i in range(len(z)):
        e = np.zeros_like(z)
        e[i] = h
        cols.append((f(z + e) - f(z - e)) / (2 * h))
    return np.column_stack(cols)
