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

from .dca import DCAFlank
from .kinematics import Kinematics, Motion, rotate, rotate_t


def _kr(v: np.ndarray) -> np.ndarray:
    """K·v with K = [[0, 1], [−1, 0]]."""
    return np.stack([v[..., 1], -v[..., 0]], -1)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


@dataclass(frozen=True)
class Meshing:
    """Equation of meshing of one flank (right, or left = mirrored) under one kinematics."""

    flank: DCAFlank
    kin: Kinematics
    side: int = +1  # +1 right flank, −1 left flank (mirror x → −x)

    def geometry(self, u: np.ndarray):
        """r1, n1, t1, k at u for this side (S1, mm)."""
        r1, n1, t1 = self.flank.point(u), self.flank.normal(u), self.flank.tangent(u)
        k = self.flank.curvature(u)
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
    """f = n1·(β' K r1 + Rᵀ p') with f_u, f_x; arrays broadcast against each other."""
    b1, b2 = mo.beta1, mo.beta2
    rtp1 = rotate_t(mo.beta, mo.p1)
    v1 = b1[..., None] * _kr(r1) + rtp1
    f = _dot(n1, v1)
    scale = np.abs(b1) * np.hypot(r1[..., 0], r1[..., 1]) + np.hypot(mo.p1[..., 0], mo.p1[..., 1])
    if not normalised:
        scale = np.ones_like(scale)
    if not derivs:
        return f / scale
    fu = k * _dot(t1, v1) + b1 * _dot(n1, _kr(t1))
    rtp2 = rotate_t(mo.beta, mo.p2)
    fx = _dot(n1, b2[..., None] * _kr(r1) - b1[..., None] * _kr(rtp1) + rtp2)
    return f / scale, fu / scale, fx / scale


def to_s2(mo: Motion, r1: np.ndarray) -> np.ndarray:
    """r2 = R(β)·r1 + p (mm, S2)."""
    return rotate(mo.beta, r1) + mo.p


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

    def _grid(self):
        xs = np.linspace(*self.x_range, self.n_grid)
        mo = self.kin(xs)
        return xs, mo

    def depth_at(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Inside depth of points q (..., 2) in the tooth at positions x (broadcast), mm."""
        mo = self.kin(np.asarray(x, dtype=float))
        local = rotate_t(mo.beta, q - mo.p)
        return self.flank.inside_depth(local)

    def depth(self, q: np.ndarray, exclude: np.ndarray | None = None, exclude_width: float = 0.0,
              chunk: int = 256) -> tuple[np.ndarray, np.ndarray]:
        """Max inside depth over x' of each point q (N, 2) and where it is attained.

        ``exclude`` (N,) with ``exclude_width`` (rad) masks |x' − exclude| < width from the grid
        search (the refinement may still move into it). Returns (depth mm, x' rad).
        """
        q = np.atleast_2d(q)
        xs, mo = self._grid()
        best = np.empty(len(q))
        arg = np.empty(len(q))
        h = xs[1] - xs[0]
        for s in range(0, len(q), chunk):
            qq = q[s:s + chunk, None, :]
            local = rotate_t(mo.beta[None, :], qq - mo.p[None, :, :])
            d = self.flank.inside_depth(local)
            if exclude is not None:
                d = np.where(np.abs(xs[None, :] - exclude[s:s + chunk, None]) < exclude_width, -np.inf, d)
            j = np.argmax(d, axis=1)
            lo = xs[np.maximum(j - 1, 0)]
            hi = xs[np.minimum(j + 1, len(xs) - 1)]
            xb, db = _golden_max(lambda x: self.depth_at(q[s:s + chunk], x), lo, hi, tol=1e-12)
            grid_best = d[np.arange(len(j)), j]
            use = db >= grid_best
            best[s:s + chunk] = np.where(use, db, grid_best)
            arg[s:s + chunk] = np.where(use, xb, xs[j])
        del h
        return best, arg


def _golden_max(fun, lo: np.ndarray, hi: np.ndarray, tol: float = 1e-12, maxiter: int = 80):
    """Vectorised golden-section maximisation of fun(x) (x array) on [lo, hi]."""
    g = (np.sqrt(5.0) - 1.0) / 2.0
    a, b = lo.astype(float).copy(), hi.astype(float).copy()
    c = b - g * (b - a)
    d = a + g * (b - a)
    fc, fd = fun(c), fun(d)
    for _ in range(maxiter):
        if np.all(b - a < tol):
            break
        left = fc > fd
        b = np.where(left, d, b)
        a = np.where(left, a, c)
        new_c = b - g * (b - a)
        new_d = a + g * (b - a)
        c_next = np.where(left, new_c, d)
        d_next = np.where(left, c, new_d)
        fc_next = np.where(left, np.nan, fd)
        fd_next = np.where(left, fc, np.nan)
        need_c = left
        need_d = ~left
        # evaluate the one new point per lane
        xe = np.where(need_c, c_next, d_next)
        fe = fun(xe)
        fc = np.where(need_c, fe, fc_next)
        fd = np.where(need_d, fe, fd_next)
        c, d = c_next, d_next
    xm = np.where(fc > fd, c, d)
    return xm, np.maximum(fc, fd)
