"""The equation of meshing and the cover test (``spec/conjugate.md``).

For a flank point r1(u) with outward normal n1(u) and a WG position x:

    f(u, x) = n1 · v1,   v1 = β'·K·r1 + R(β)ᵀ·p',   K = [[0, 1], [−1, 0]]

with closed-form partial derivatives f_u and f_x (curvature k: dn1/du = k·t1).
The normalised form divides by |β'|·|r1| + |p'| so that it reads as the
cosine-like angle between normal and relative velocity (dimensionless).

The cover test asks whether a point q of S2 lies inside the tooth at some
other WG position: depth(q) = max over x' of the tooth's inside depth at q.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from conjugate.geometry.dca import DCAFlank
from conjugate.motion.kinematics import Kinematics, Motion, rotate, rotate_t
from conjugate.zoom import zoom


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


@dataclass(frozen=True)
class Meshing:
    """Equation of meshing of one flank (right, or left = mirrored) under one kinematics.

    ``segment`` (None: the flank as it is) forces the formulas of one flank segment; with a
    kinematics fixed to one piece of the cam (``Kinematics.on_piece``) f is then analytic on the
    whole cell (segment × cam piece), which the root tracer needs at junctions and cam joins.
    """

    flank: DCAFlank
    kin: Kinematics
    side: int = +1  # +1 right flank, −1 left flank (mirror x → −x)
    segment: int | None = None

    def cell(self, segment: int | None, piece: int | None) -> "Meshing":
        """This meshing function with one flank segment's and one cam piece's formulas."""
        return Meshing(self.flank, self.kin.on_piece(piece), self.side, segment)

    def geometry(self, u: np.ndarray):
        """r1, n1, t1, k at u for this side (S1, mm)."""
        r1, n1, t1, k = self.flank.frame(u, self.segment)
        if self.side < 0:
            flip = np.array([-1.0, 1.0])
            # the mirror keeps t1 = dr1/du and dn1/du = k·t1 with the same k
            r1, n1, t1 = r1 * flip, n1 * flip, t1 * flip
        return r1, n1, t1, k

    def f(self, u: np.ndarray, x: np.ndarray, derivs: bool = False, normalised: bool = True):
        """f(u, x) (broadcast), optionally with (f_u, f_x); normalised by |β'||r1| + |p'|."""
        u = np.asarray(u, dtype=float)
        x = np.asarray(x, dtype=float)
        mo = self.kin(x)
        r1, n1, t1, k = self.geometry(u)
        return meshing_function(mo, r1, n1, t1, k, derivs, normalised)


def meshing_function(mo: Motion, r1, n1, t1, k, derivs=False, normalised=True):
    """f = n1·(β' K r1 + Rᵀ p') with f_u, f_x; arrays broadcast against each other.

    Written out in components (the same operations, in the same order, as the vector form):
    this function is the inner loop of the root tracer, where numpy's per-call cost dominates.
    """
    b1, b2 = mo.beta1, mo.beta2
    c, s = np.cos(mo.beta), np.sin(mo.beta)
    p1x, p1y = mo.p1[..., 0], mo.p1[..., 1]
    rx, ry = r1[..., 0], r1[..., 1]
    nx, ny = n1[..., 0], n1[..., 1]
    qx, qy = c * p1x - s * p1y, s * p1x + c * p1y          # Rᵀ p'
    vx, vy = b1 * ry + qx, -b1 * rx + qy                  # v1 = β' K r1 + Rᵀ p'
    f = nx * vx + ny * vy
    if normalised:
        scale = np.abs(b1) * np.hypot(rx, ry) + np.hypot(p1x, p1y)
    else:
        scale = np.ones_like(f)
    if not derivs:
        return f / scale
    tx, ty = t1[..., 0], t1[..., 1]
    fu = k * (tx * vx + ty * vy) + b1 * (nx * ty + ny * -tx)
    p2x, p2y = mo.p2[..., 0], mo.p2[..., 1]
    wx, wy = c * p2x - s * p2y, s * p2x + c * p2y          # Rᵀ p''
    fx = nx * (b2 * ry - b1 * qy + wx) + ny * (b2 * -rx - b1 * -qx + wy)
    return f / scale, fu / scale, fx / scale


def to_s2(mo: Motion, r1: np.ndarray) -> np.ndarray:
    """r2 = R(β)·r1 + p (mm, S2)."""
    return rotate(mo.beta, r1) + mo.p


@dataclass(frozen=True)
class _Pose:
    beta: np.ndarray
    p: np.ndarray


@dataclass(frozen=True)
class Cover:
    """Cover test: how deep a point of S2 lies inside the tooth over all WG positions.

    Parameters
    ----------
    flank : the tooth (both flanks are tested: the tooth region is symmetric)
    kin : kinematics
    x_range : (lo, hi) radians of WG positions swept
    n_grid : samples of x' before the local refinement
    """

    flank: DCAFlank
    kin: Kinematics
    x_range: tuple[float, float] = (-np.pi / 2, np.pi / 2)
    n_grid: int = 3601

    def _grid(self, window: tuple[float, float] | None = None):
        """Grid positions x' and the tooth poses (β, p) there (cached per window: the full range and
        each event's search window are evaluated once)."""
        lo, hi = self.x_range
        key = None if window is None else (float(window[0]), float(window[1]))
        cache = self.__dict__.setdefault("_grids", {})
        if key in cache:
            return cache[key]
        if window is None:
            xs = np.linspace(lo, hi, self.n_grid)
        else:
            a, b = max(lo, window[0]), min(hi, window[1])
            n = max(121, int(self.n_grid * (b - a) / (hi - lo)))
            xs = np.linspace(a, b, n)
        out = (xs, _Pose(*self.kin.pose(xs)))
        if len(cache) > 64:      # windows come from located events: a few per branch
            cache.clear()
        cache[key] = out
        return out

    def depth_at(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Inside depth of points q (..., 2) in the tooth at positions x (broadcast), mm."""
        beta, p = self.kin.pose(np.asarray(x, dtype=float))
        local = rotate_t(beta, q - p)
        return self.flank.inside_depth(local)

    def depth(self, q: np.ndarray, exclude: np.ndarray | None = None, exclude_width: float = 0.0,
              window: tuple[float, float] | None = None, chunk: int = 256) -> tuple[np.ndarray, np.ndarray]:
        """Max inside depth over x' of each point q (N, 2) and where it is attained.

        ``exclude`` (N,) with ``exclude_width`` (rad) masks |x' − exclude| < width from the grid
        search (the refinement may still move into it); ``window`` = (lo, hi) rad restricts
        the search to that range of x'. Returns (depth mm, x' rad).
        """
        q = np.atleast_2d(q)
        xs, mo = self._grid(window)
        best = np.empty(len(q))
        arg = np.empty(len(q))
        for s in range(0, len(q), chunk):
            qq = q[s:s + chunk, None, :]
            local = rotate_t(mo.beta[None, :], qq - mo.p[None, :, :])
            d = self.flank.inside_depth(local)
            if exclude is not None:
                d = np.where(np.abs(xs[None, :] - exclude[s:s + chunk, None]) < exclude_width, -np.inf, d)
            j = np.argmax(d, axis=1)
            lo = xs[np.maximum(j - 1, 0)]
            hi = xs[np.minimum(j + 1, len(xs) - 1)]
            xb, db = _zoom_max(lambda x: self.depth_at(q[s:s + chunk][None, :, :], x), lo, hi, tol=1e-10)
            grid_best = d[np.arange(len(j)), j]
            use = db >= grid_best
            best[s:s + chunk] = np.where(use, db, grid_best)
            arg[s:s + chunk] = np.where(use, xb, xs[j])
        return best, arg

    def depth_split(self, q: np.ndarray, x_own: np.ndarray, window: float) -> tuple[np.ndarray, np.ndarray]:
        """Max inside depth of q over x', searched separately near and away from its own x.

        A point of an envelope branch touches the tooth at its own position x_own (depth 0
        there); a covering position elsewhere can give a narrow peak that a grid would lose
        next to the broad maximum at x_own. So the neighbourhood |x' − x_own| < window is
        maximised on its own and the rest of the range with it excluded. Returns (depth, x').
        """
        q = np.atleast_2d(q)
        x_own = np.asarray(x_own, float)
        lo = np.maximum(x_own - window, self.x_range[0])
        hi = np.minimum(x_own + window, self.x_range[1])
        xn, dn = _zoom_max(lambda x: self.depth_at(q[None, :, :], x), lo, hi, tol=1e-10)
        df, xf = self.depth(q, exclude=x_own, exclude_width=window)
        far = df > dn
        return np.where(far, df, dn), np.where(far, xf, xn)


FEW_LANES = 4   # lanes up to which a call's cost is its fixed overhead, not its points


def _zoom_max(fun, lo: np.ndarray, hi: np.ndarray, tol: float = 1e-12, n: int | None = None,
              maxlev: int = 40):
    """Vectorised maximisation of fun(x) on [lo, hi] by grid zooming (:func:`conjugate.zoom.zoom`);
    ``fun`` takes x of shape (n, N), one row per trial, one column per lane.

    ``n`` None: 17 points per level (÷ 8) for many lanes, where the points cost; 65 (÷ 32, 5–6
    levels instead of 8–10) for up to FEW_LANES lanes (the root-locating calls), where the per-call
    overhead does. Returns (x, f).
    """
    if n is None:
        n = 65 if len(lo) <= FEW_LANES else 17
    return zoom(lambda xs: fun(xs.T).T, lo, hi, tol, n, maxlev, "max")

