"""Root branches of the equation of meshing, traced as curves in (u, x).

The zero set of f(u, x) over the flank (0 ≤ u ≤ L) and the WG range
(−90° ≤ x ≤ 90°) is seeded by marching squares (contourpy) on a grid and every
vertex is then projected onto f = 0 with Newton's method on the exact
function, so the grid only decides the topology (which branch, in which
order), never the accuracy. Points where a branch crosses an arc/line junction
of the flank are inserted exactly. The result is a list of :class:`Branch`,
each an ordered polyline of exact roots.
"""
from __future__ import annotations

from dataclasses import dataclass

import contourpy
import numpy as np

from .envelope import Meshing

X_LIMIT = np.pi / 2
RESIDUAL_TOL = 1e-12  # normalised |f| a root must reach; above it the point is dropped


@dataclass(frozen=True)
class Branch:
    """One root branch: ordered exact roots (u mm, x rad) and the segment of each point."""

    u: np.ndarray
    x: np.ndarray
    segment: np.ndarray
    closed: bool = False

    def __len__(self) -> int:
        return len(self.u)


def project(mesh: Meshing, u: np.ndarray, x: np.ndarray, iters: int = 8):
    """Move points onto f = 0; u kept in [0, L], x in ±90°.

    A few steps along the (scaled) gradient bring each point close to the
    curve; Newton in one coordinate then polishes it: in x at fixed u where the
    curve is steeper in x (|f_x| ≥ L·|f_u|), else in u at fixed x. The polish is
    smooth even next to an arc/line junction, where f_u jumps and a gradient
    step would oscillate. Scaling: u by the flank length L (mm), x by 1 rad.
    Returns the projected (u, x) and the final |f| (normalised).
    """
    L = mesh.flank.length
    u = np.clip(np.asarray(u, float).copy(), 0.0, L)
    x = np.clip(np.asarray(x, float).copy(), -X_LIMIT, X_LIMIT)
    for _ in range(iters):
        f, fu, fx = mesh.f(u, x, derivs=True)
        gu, gx = fu * L, fx
        g2 = gu**2 + gx**2
        step = -f / np.where(g2 > 0, g2, 1.0)
        u = np.clip(u + step * gu * L, 0.0, L)
        x = np.clip(x + step * gx, -X_LIMIT, X_LIMIT)
    _, fu, fx = mesh.f(u, x, derivs=True)
    in_x = np.abs(fx) >= L * np.abs(fu)
    if np.any(in_x):
        x[in_x] = solve_x(mesh, u[in_x], x[in_x])
    if np.any(~in_x):
        u[~in_x] = np.clip(solve_u(mesh, x[~in_x], u[~in_x]), 0.0, L)
    return u, x, np.abs(mesh.f(u, x))


def solve_x(mesh: Meshing, u: np.ndarray, x0: np.ndarray, iters: int = 30, tol: float = 1e-14):
    """Newton in x at fixed u (vectorised): roots of f(u, ·) near x0.

    Stops when every step is below ``tol`` rad (quadratic convergence makes the
    last step's error ≈ tol², i.e. round-off) or when the steps stop shrinking.
    """
    x = np.asarray(x0, float).copy()
    u = np.broadcast_to(np.asarray(u, float), x.shape)
    last = np.inf
    for _ in range(iters):
        f, _, fx = mesh.f(u, x, derivs=True)
        dx = -f / fx
        x = x + dx
        big = np.max(np.abs(dx)) if dx.size else 0.0
        if big < tol or (big < 1e-12 and big >= 0.5 * last):
            break
        last = big
    return x


def solve_u(mesh: Meshing, x: np.ndarray, u0: np.ndarray, iters: int = 30, tol: float = 1e-14):
    """Newton in u at fixed x (vectorised): roots of f(·, x) near u0 (stopping as :func:`solve_x`)."""
    u = np.asarray(u0, float).copy()
    x = np.broadcast_to(np.asarray(x, float), u.shape)
    last = np.inf
    for _ in range(iters):
        f, fu, _ = mesh.f(u, x, derivs=True)
        du = -f / fu
        u = u + du
        big = np.max(np.abs(du)) if du.size else 0.0
        if big < tol or (big < 1e-12 and big >= 0.5 * last):
            break
        last = big
    return u


def trace(mesh: Meshing, n_u: int, n_x: int) -> list[Branch]:
    """All root branches of one flank (see module docstring).

    Parameters
    ----------
    n_u : grid samples along the flank (per unit of the whole flank length)
    n_x : grid samples of x over [−90°, 90°]
    """
    fl = mesh.flank
    # grid nodes include the junctions so that no branch hides between samples across them
    u = np.unique(np.concatenate([np.linspace(0.0, fl.length, n_u), fl.breaks]))
    x = np.linspace(-X_LIMIT, X_LIMIT, n_x)
    F = mesh.f(u[:, None], x[None, :])
    lines = contourpy.contour_generator(x, u, F, name="serial", line_type="Separate").lines(0.0)
    branches = []
    for ln in lines:
        if len(ln) < 3:
            continue
        closed = bool(np.allclose(ln[0], ln[-1]))
        uu, xx, res = project(mesh, ln[:, 1], ln[:, 0])
        ok = res < RESIDUAL_TOL
        if closed:
            ok[-1] = False
        uu, xx = uu[ok], xx[ok]
        if not closed:
            uu, xx = _snap_ends(mesh, uu, xx, ln)
        uu, xx = _insert_junctions(mesh, uu, xx)
        keep = np.concatenate([[True], (np.abs(np.diff(uu)) + np.abs(np.diff(xx))) > 1e-13])
        uu, xx = uu[keep], xx[keep]
        branches.append(Branch(uu, xx, fl.segment(uu), closed))
    # deterministic order: by x of the first point
    branches.sort(key=lambda b: (float(b.x.min()), float(b.u.min())))
    return branches


def _snap_ends(mesh: Meshing, u: np.ndarray, x: np.ndarray, ln: np.ndarray):
    """Put a branch end that the grid saw on the flank's ends (u = 0 or L) exactly there."""
    L = mesh.flank.length
    for j, raw in ((0, ln[0]), (-1, ln[-1])):
        for ub in (0.0, L):
            if abs(raw[1] - ub) < 1e-9 * max(L, 1.0):
                u[j] = ub
                x[j] = solve_x(mesh, np.array([ub]), np.array([x[j]]))[0]
    return u, x


def _insert_junctions(mesh: Meshing, u: np.ndarray, x: np.ndarray):
    """Insert the exact roots at u = junction wherever consecutive points straddle one."""
    fl = mesh.flank
    for ub in fl.breaks[1:-1]:
        s = (u[:-1] - ub) * (u[1:] - ub)
        idx = np.nonzero(s < 0)[0]
        if len(idx) == 0:
            continue
        w = (ub - u[idx]) / (u[idx + 1] - u[idx])
        xj = solve_x(mesh, np.full(len(idx), ub), x[idx] + w * (x[idx + 1] - x[idx]))
        u = np.insert(u, idx + 1, ub)
        x = np.insert(x, idx + 1, xj)
    # points that sit on a junction already: snap exactly
    for ub in fl.breaks[1:-1]:
        on = np.abs(u - ub) < 1e-12
        if np.any(on):
            u[on] = ub
            x[on] = solve_x(mesh, u[on], x[on])
    return u, x
