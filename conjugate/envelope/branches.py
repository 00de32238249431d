"""Root branches of the equation of meshing, traced as curves in (u, x) by continuation.

The zero set of f(u, x) over the flank (0 ≤ u ≤ L) and the WG range (−90° ≤ x ≤ 90°) is
traced in *cells* on which f is analytic: flank segment (convex arc, line, concave arc) × smooth
piece of the cam (one for a smooth cam; a four-arc cam's curvature jump at ±φj makes β' and f
jump there). In every cell:

1. *seeds*: marching squares (contourpy) on the seed grid, every vertex projected onto f = 0 by
   Newton on the exact function (as the grid tracer of old did; a vertex that does not reach
   |f| < RESIDUAL_TOL is kept as a start point and counted, never silently lost); plus one seed
   inside every closed loop smaller than a grid cell: a strict local extremum of f on the grid
   with no sign change around it is polished to the critical point of f (Newton on ∇f = 0), and a
   loop exists if f changes sign between them;
2. *continuation* (:mod:`conjugate.envelope.continuation`): from the first unclaimed seed the branch is
   followed by pseudo-arclength continuation in both directions, through its folds in u and x, to
   the cell's edges (each crossing solved exactly) or back to its start; every seed on it is then
   *claimed* — verified exactly (Newton on the branch at the seed's coordinate reproduces the seed
   to 1e-9) — and the next unclaimed seed starts the next branch.

The pieces are joined across the cells: at a flank junction f is continuous, so a piece's end is
the next piece's start (matched to 1e-9 rad); at a cam join f jumps, and the branch continues
along x = ±φj over the u-interval where f(u, φj−) and f(u, φj+) have opposite signs (a
*connector*: at that instant the tooth's flank itself bounds the swept region) to the next piece.

Samples of a branch (its vertices): the claimed seeds in branch order (so the CS fit sees the
same points as the grid tracer gave, and the reference case's results do not change), the exact
ends, and continuation points wherever consecutive seeds lie more than GAP_CELLS grid cells apart.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import contourpy
import numpy as np

from conjugate.envelope.continuation import Continuation, Traced
from conjugate.envelope.meshing import Meshing

X_LIMIT = np.pi / 2
RESIDUAL_TOL = 1e-12  # normalised |f| a projected seed must reach to count as a root (and a sample)
CLAIM_TOL = 1e-9      # scaled distance within which a seed is the branch's point at its coordinate
JOIN_TOL = 1e-9       # rad: two piece ends on a flank junction are the same point
SAME_ROOT = 1e-10     # |Δu| + |Δx| (mm + rad) within which a seed and a piece end are one root
GAP_CELLS = 1.5       # consecutive samples further apart (grid-cell diagonals) get continuation points
STEP_CELLS = 2.0      # largest continuation step (grid-cell diagonals): branches more than half a
#                       cell apart (what the seed grid separates) are never confused


@dataclass(frozen=True)
class Branch:
    """One root branch: ordered exact roots (u mm, x rad) and the segment of each point.

    ``connector`` (len n − 1) marks the steps that run along a cam join (x = ±φj fixed, f jumps
    there: its one-sided values bracket 0); ``piece`` (len n − 1) is the cam piece whose formulas
    hold on each step (the piece on the side of the step, for a connector the one before it).
    ``events`` are the tracer's records (stalls, unmatched ends) as (kind, u, x).
    """

    u: np.ndarray
    x: np.ndarray
    segment: np.ndarray
    closed: bool = False
    connector: np.ndarray | None = None
    piece: np.ndarray | None = None
    events: tuple = ()

    def __post_init__(self):
        n = max(len(self.u) - 1, 0)
        if self.connector is None:
            object.__setattr__(self, "connector", np.zeros(n, bool))
        if self.piece is None:
            object.__setattr__(self, "piece", np.zeros(n, int))

    def __len__(self) -> int:
        return len(self.u)


@dataclass
class TraceReport:
    """What the tracer did, for conjugate.json: counts and the events it could not resolve."""

    seeds: int = 0
    unconverged_seeds: int = 0
    unclaimed_seeds: int = 0
    loop_seeds: int = 0
    continued: int = 0
    gap_points: int = 0
    connectors: int = 0
    evaluations: int = 0
    events: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"seeds": self.seeds, "unconverged_seeds": self.unconverged_seeds,
                "unclaimed_seeds": self.unclaimed_seeds, "loop_seeds": self.loop_seeds,
                "continued_pieces": self.continued, "gap_fill_points": self.gap_points,
                "connectors": self.connectors, "f_evaluations": self.evaluations,
                "events": [{"kind": k, "u_mm": u, "x_deg": math.degrees(x)} for k, u, x in self.events]}


# ---------------------------------------------------------------------------- Newton helpers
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


def _newton(mesh: Meshing, u: np.ndarray, x: np.ndarray, var: int, iters: int, tol: float) -> np.ndarray:
    """Vectorised Newton on f(u, x) = 0 in one variable (var 0: u, 1: x) with the other fixed; returns
    that variable. Stops when every step is below ``tol`` (quadratic convergence makes the last step's
    error ≈ tol², i.e. round-off) or when the steps stop shrinking."""
    z = (u, x)[var]
    last = np.inf
    for _ in range(iters):
        f, fu, fx = mesh.f(*((z, x) if var == 0 else (u, z)), derivs=True)
        dz = -f / (fu if var == 0 else fx)
        z = z + dz
        big = np.max(np.abs(dz)) if dz.size else 0.0
        if big < tol or (big < 1e-12 and big >= 0.5 * last):
            break
        last = big
    return z


def solve_x(mesh: Meshing, u: np.ndarray, x0: np.ndarray, iters: int = 30, tol: float = 1e-14):
    """Newton in x at fixed u (vectorised): roots of f(u, ·) near x0, to steps below ``tol`` rad."""
    x = np.asarray(x0, float).copy()
    return _newton(mesh, np.broadcast_to(np.asarray(u, float), x.shape), x, 1, iters, tol)


def solve_u(mesh: Meshing, x: np.ndarray, u0: np.ndarray, iters: int = 30, tol: float = 1e-14):
    """Newton in u at fixed x (vectorised): roots of f(·, x) near u0, to steps below ``tol`` mm."""
    u = np.asarray(u0, float).copy()
    return _newton(mesh, u, np.broadcast_to(np.asarray(x, float), u.shape), 0, iters, tol)


# ---------------------------------------------------------------------------- seeds
@dataclass
class _Seeds:
    u: np.ndarray
    x: np.ndarray
    ok: np.ndarray           # converged root (a sample)
    claimed: np.ndarray
    res: np.ndarray


def _grid_seeds(mesh: Meshing, u: np.ndarray, x: np.ndarray, F: np.ndarray) -> list[np.ndarray]:
    """Projected contour vertices, per contour line: arrays (n, 3) of (u, x, |f|)."""
    L = mesh.flank.length
    lines = contourpy.contour_generator(x, u, F, name="serial", line_type="Separate").lines(0.0)
    out = []
    for ln in lines:
        if len(ln) < 2:
            continue
        closed = len(ln) > 2 and bool(np.allclose(ln[0], ln[-1]))
        if closed:
            ln = ln[:-1]
        uu, xx, res = project(mesh, ln[:, 1], ln[:, 0])
        if not closed:   # a line end that the grid saw on the flank's ends (u = 0 or L): exactly there
            for j in (0, -1):
                for ub in (0.0, L):
                    if abs(ln[j, 1] - ub) < 1e-9 * max(L, 1.0):
                        uu[j] = ub
                        xx[j] = solve_x(mesh, np.array([ub]), np.array([xx[j]]))[0]
                        res[j] = abs(float(mesh.f(np.array([ub]), np.array([xx[j]]))[0]))
        for ub in mesh.flank.breaks[1:-1]:   # vertices on a junction: exactly there
            on = np.abs(uu - ub) < 1e-12
            if np.any(on):
                uu[on] = ub
                xx[on] = solve_x(mesh, uu[on], xx[on])
                res[on] = np.abs(mesh.f(uu[on], xx[on]))
        out.append(np.column_stack([uu, xx, res]))
    return out


def _loop_seeds(mesh: Meshing, u: np.ndarray, x: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Seeds (m, 2) on closed branches smaller than a grid cell (see the module docstring)."""
    if F.shape[0] < 3 or F.shape[1] < 3:
        return np.zeros((0, 2))
    c = F[1:-1, 1:-1]
    nb = [F[1 + di:F.shape[0] - 1 + di, 1 + dj:F.shape[1] - 1 + dj]
          for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
    nbmax, nbmin = np.max(nb, axis=0), np.min(nb, axis=0)
    ext = ((c > 0) & (c < nbmin)) | ((c < 0) & (c > nbmax))
    # on a flank junction (or a cam join) f has a kink, not a critical point: a loop is not there
    ext &= ~np.isin(u[1:-1], mesh.flank.breaks)[:, None]
    ext &= ~np.isin(x[1:-1], np.asarray(mesh.kin.breaks))[None, :]
    iu, ix = np.nonzero(ext)
    if len(iu) == 0:
        return np.zeros((0, 2))
    L = mesh.flank.length
    du, dx = np.diff(u).min(), np.diff(x).min()
    uu, xx = u[iu + 1].astype(float), x[ix + 1].astype(float)
    f0 = c[iu, ix]
    # Newton on ∇f = 0 (Hessian by central differences of the exact gradient), 2 cells at most
    h = 1e-6
    for _ in range(12):
        _, fu, fx = mesh.f(uu, xx, derivs=True)
        _, fuu_p, fxu_p = mesh.f(uu + h * L, xx, derivs=True)
        _, fuu_m, fxu_m = mesh.f(uu - h * L, xx, derivs=True)
        _, fux_p, fxx_p = mesh.f(uu, xx + h, derivs=True)
        _, fux_m, fxx_m = mesh.f(uu, xx - h, derivs=True)
        a = (fuu_p - fuu_m) / (2 * h * L)
        b = 0.5 * ((fxu_p - fxu_m) / (2 * h * L) + (fux_p - fux_m) / (2 * h))
        d = (fxx_p - fxx_m) / (2 * h)
        det = a * d - b * b
        ok = np.abs(det) > 0
        su = np.where(ok, -(d * fu - b * fx) / np.where(ok, det, 1.0), 0.0)
        sx = np.where(ok, -(a * fx - b * fu) / np.where(ok, det, 1.0), 0.0)
        uu, xx = uu + su, xx + sx
        if np.max(np.abs(su) / L + np.abs(sx)) < 1e-10:   # the critical point's f, not its place, matters
            break
    near = (np.abs(uu - u[iu + 1]) <= 2 * du) & (np.abs(xx - x[ix + 1]) <= 2 * dx)
    fc = mesh.f(uu, xx)
    loop = near & (np.sign(fc) != np.sign(f0)) & np.isfinite(fc)
    if not np.any(loop):
        return np.zeros((0, 2))
    # bisection on the segment from the critical point to the grid node (signs differ at its ends)
    ua, xa, ub, xb = uu[loop], xx[loop], u[iu[loop] + 1], x[ix[loop] + 1]
    lo, hi = np.zeros(len(ua)), np.ones(len(ua))
    sa = np.sign(fc[loop])
    for _ in range(60):
        m = 0.5 * (lo + hi)
        fm = mesh.f(ua + m * (ub - ua), xa + m * (xb - xa))
        same = np.sign(fm) == sa
        lo, hi = np.where(same, m, lo), np.where(same, hi, m)
    m = 0.5 * (lo + hi)
    return np.column_stack([ua + m * (ub - ua), xa + m * (xb - xa)])


# ---------------------------------------------------------------------------- one cell
@dataclass
class _Piece:
    """A branch piece traced in one cell, with its samples."""

    seg: int
    piece: int
    u: np.ndarray
    x: np.ndarray
    ends: tuple[str, str]
    closed: bool
    stalls: list
    seed: np.ndarray | None = None   # which samples are grid seeds (the others: ends, gap points)


def _cell_pieces(mesh: Meshing, seg: int, piece: int, box, seeds: _Seeds, cell: float,
                 report: TraceReport, pieces_of_kin: bool) -> list[_Piece]:
    L = mesh.flank.length
    cm = mesh.cell(seg, piece if pieces_of_kin else None)
    F = lambda uu, xx: cm.f(uu, xx, derivs=True)  # noqa: E731
    cont = Continuation(F, box, (L, 1.0), h_max=STEP_CELLS * cell)
    u0, u1, x0, x1 = box
    inside = ((seeds.u >= u0) & (seeds.u <= u1) & (seeds.x >= x0) & (seeds.x <= x1))
    out: list[_Piece] = []
    tried = np.zeros(len(seeds.u), bool)
    while True:
        cand = inside & ~seeds.claimed & ~tried
        conv = np.nonzero(cand & seeds.ok)[0]
        if len(conv):
            i = int(conv[0])
            su, sx = seeds.u[i], seeds.x[i]
        else:
            rest = np.nonzero(cand)[0]
            if not len(rest):
                break
            i = int(rest[0])
            cu, cx, ok = cont.correct(seeds.u[[i]], seeds.x[[i]], radius=2 * cell)
            tried[i] = True
            if not ok[0]:
                continue
            su, sx = float(cu[0]), float(cx[0])
        tried[i] = True
        tr = cont.trace(su, sx)
        report.continued += 1
        samples = _claim(cm, tr, seeds, inside, cell)
        out.append(_samples_piece(cm, tr, samples, seeds, seg, piece, cell, report))
    report.evaluations += cont.evaluations
    return out


def _claim(cm: Meshing, tr: Traced, seeds: _Seeds, inside: np.ndarray, cell: float) -> np.ndarray:
    """Indices of the seeds lying on the traced curve, and their positions (chord index + fraction)."""
    L = cm.flank.length
    Z = tr.z / [L, 1.0]
    cand = np.nonzero(inside & ~seeds.claimed)[0]
    if len(cand) == 0 or len(Z) < 2:
        return np.zeros((0, 2))
    S = np.column_stack([seeds.u[cand] / L, seeds.x[cand]])
    A, B = Z[:-1], Z[1:]
    D = B - A
    L2 = np.maximum(np.sum(D * D, 1), 1e-300)
    t = np.clip(((S[:, None, :] - A[None]) * D[None]).sum(-1) / L2, 0.0, 1.0)
    dist = np.linalg.norm(A[None] + t[..., None] * D[None] - S[:, None, :], axis=-1)
    j = np.argmin(dist, axis=1)
    dmin = dist[np.arange(len(cand)), j]
    turn = np.arccos(np.clip(np.sum(tr.t[:-1] * tr.t[1:], 1), -1, 1))
    sag = np.sqrt(L2) * np.maximum(turn, 1e-6) * 0.25 + CLAIM_TOL
    near = dmin <= np.maximum(sag[j], 2 * CLAIM_TOL)
    ok_seed = seeds.ok[cand]
    # converged seeds: the branch's own point at the seed's coordinate must be the seed
    by_u = np.abs(D[j, 0]) >= np.abs(D[j, 1])
    uu, xx = seeds.u[cand].copy(), seeds.x[cand].copy()
    ui = (A[j, 0] + t[np.arange(len(cand)), j] * D[j, 0]) * L
    xi = A[j, 1] + t[np.arange(len(cand)), j] * D[j, 1]
    xs = xx.copy()
    us = uu.copy()
    m = near & ok_seed & by_u
    if np.any(m):
        xs[m] = solve_x(cm, uu[m], xi[m])
    m2 = near & ok_seed & ~by_u
    if np.any(m2):
        us[m2] = solve_u(cm, xx[m2], ui[m2])
    exact = (np.abs(xs - xx) <= CLAIM_TOL) & (np.abs(us - uu) / L <= CLAIM_TOL)
    # unconverged seeds: close to the branch within their own distance from f = 0
    f, fu, fx = cm.f(uu, xx, derivs=True)
    off = np.abs(f) / np.maximum(np.hypot(fu * L, fx), 1e-300)
    loose = ~ok_seed & (dmin <= np.maximum(2 * off, sag[j])) & (dmin <= cell)
    take = (near & ok_seed & exact) | loose
    idx = cand[take]
    seeds.claimed[idx] = True
    pos = j[take] + t[take, j[take]]
    return np.column_stack([idx, pos])


def _samples_piece(cm, tr: Traced, claimed: np.ndarray, seeds: _Seeds, seg, piece, cell, report) -> _Piece:
    """Samples of one traced piece: its converged claimed seeds in order, its exact ends, and
    continuation points (densified to one cell) across gaps of more than GAP_CELLS cells.

    Where a seed and an end of the piece are the same root (a seed snapped exactly onto the end's
    edge, e.g. the flank's end or a junction, within SAME_ROOT of it), the seed is kept, so the
    samples are the grid tracer's to the bit."""
    L = cm.flank.length
    Z = tr.z / [L, 1.0]
    n = len(Z)
    idx = claimed[:, 0].astype(int) if len(claimed) else np.zeros(0, int)
    pos = claimed[:, 1] if len(claimed) else np.zeros(0)
    keep = seeds.ok[idx]
    idx, pos = idx[keep], pos[keep]
    order = np.argsort(pos, kind="stable")
    idx, pos = idx[order], pos[order]
    # anchors: the piece's ends (exact) and the seeds; positions along the polyline
    su = np.concatenate([[tr.z[0, 0]], seeds.u[idx], [tr.z[-1, 0]]])
    sx = np.concatenate([[tr.z[0, 1]], seeds.x[idx], [tr.z[-1, 1]]])
    sp = np.concatenate([[0.0], pos, [n - 1.0]])
    ss = np.concatenate([[False], np.ones(len(idx), bool), [False]])
    if tr.closed:   # a closed piece starts and ends at its start: the first anchor is the seed itself
        su, sx, sp, ss = su[1:-1], sx[1:-1], sp[1:-1], ss[1:-1]
        if len(su) == 0:
            su, sx, sp, ss = tr.z[:1, 0], tr.z[:1, 1], np.array([0.0]), np.array([False])
        su, sx, sp, ss = (np.append(su, su[0]), np.append(sx, sx[0]), np.append(sp, sp[0] + n - 1.0),
                          np.append(ss, ss[0]))
    elif len(su) > 2:   # an end that a seed snapped onto the same edge already is: keep the seed
        for e, nb, kind in ((0, 1, tr.ends[0]), (-1, -2, tr.ends[1])):
            on_edge = (su[nb] == su[e]) if kind in ("u0", "u1") else (sx[nb] == sx[e]) if kind in ("x0", "x1") else False
            if on_edge and abs(su[e] - su[nb]) + abs(sx[e] - sx[nb]) <= SAME_ROOT:
                su[e], sx[e], ss[e] = su[nb], sx[nb], True
    gap = GAP_CELLS * cell
    uo, xo, so = [su[0]], [sx[0]], [ss[0]]
    for k in range(len(su) - 1):
        a, b = sp[k], sp[k + 1]
        d = math.hypot((su[k + 1] - su[k]) / L, sx[k + 1] - sx[k])
        if d > gap:
            ins = _densify(cm, Z, a, b, cell, n, tr.closed)
            report.gap_points += len(ins)
            uo += list(ins[:, 0] * L)
            xo += list(ins[:, 1])
            so += [False] * len(ins)
        uo.append(su[k + 1])
        xo.append(sx[k + 1])
        so.append(ss[k + 1])
    uo, xo, so = np.array(uo), np.array(xo), np.array(so)
    keep = np.concatenate([[True], (np.abs(np.diff(uo)) + np.abs(np.diff(xo))) > 1e-13])
    return _Piece(seg, piece, uo[keep], xo[keep], tr.ends, tr.closed, tr.stalls, so[keep])


def _densify(cm, Z, a: float, b: float, cell: float, n: int, closed: bool) -> np.ndarray:
    """Exact points (scaled) of the polyline Z strictly between positions a < b, at most one cell
    apart: its vertices, and points corrected onto the curve along the chords' normals."""
    L = cm.flank.length
    if closed and b > n - 1:
        Zc = np.vstack([Z, Z[1:]])
    else:
        Zc = Z
    verts = np.arange(math.floor(a) + 1, math.ceil(b))
    # polyline points at positions a, verts, b, then sub-divided chords
    def at(p):
        i = min(int(math.floor(p)), len(Zc) - 2)
        return Zc[i] + (p - i) * (Zc[i + 1] - Zc[i])
    P = [at(a)] + [Zc[v] for v in verts] + [at(b)]
    out = []
    for k in range(len(P) - 1):
        d = np.linalg.norm(P[k + 1] - P[k])
        m = int(math.ceil(d / cell))
        lam = np.arange(1, m + 1) / m if k < len(P) - 2 else np.arange(1, m) / m
        if k > 0:
            out.append(P[k][None])
        if len(lam):
            out.append(P[k][None] + lam[:, None] * (P[k + 1] - P[k])[None])
    if not out:
        return np.zeros((0, 2))
    Q = np.vstack(out)
    # correct the points (chord points and the continuation's vertices) onto f = 0 along the chord normal
    dvec = np.gradient(Q, axis=0) if len(Q) > 1 else (P[-1] - P[0])[None]
    nrm = np.stack([-dvec[:, 1], dvec[:, 0]], -1)
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    alpha = np.zeros(len(Q))
    last = np.inf
    for _ in range(30):
        q = Q + alpha[:, None] * nrm
        f, fu, fx = cm.f(q[:, 0] * L, q[:, 1], derivs=True)
        g = fu * L * nrm[:, 0] + fx * nrm[:, 1]
        step = -f / np.where(g == 0, 1.0, g)
        alpha += step
        big = float(np.max(np.abs(step)))
        if big < 1e-14 or (big < 1e-12 and big >= 0.5 * last):   # converged, or at the round-off floor
            break
        last = big
    return Q + alpha[:, None] * nrm


# ---------------------------------------------------------------------------- the whole flank
def _cells(mesh: Meshing):
    """(segment, piece, box) of every cell; the x breaks of the cam."""
    fl = mesh.flank
    xb = (-X_LIMIT,) + tuple(mesh.kin.breaks) + (X_LIMIT,)
    pieces = [int(mesh.kin.piece_at(np.array(0.5 * (a + b)))) for a, b in zip(xb[:-1], xb[1:])]
    cells = []
    for p, (xa, xe) in enumerate(zip(xb[:-1], xb[1:])):
        for s in range(len(fl.breaks) - 1):
            cells.append((s, p, pieces[p], (float(fl.breaks[s]), float(fl.breaks[s + 1]), xa, xe)))
    return cells, xb, pieces


def trace(mesh: Meshing, n_u: int, n_x: int, report: TraceReport | None = None) -> list[Branch]:
    """All root branches of one flank (see the module docstring).

    Parameters
    ----------
    n_u : seed-grid samples along the flank (per unit of the whole flank length)
    n_x : seed-grid samples of x over [−90°, 90°]
    report : filled with the tracer's counts and unresolved events, if given
    """
    report = TraceReport() if report is None else report
    fl = mesh.flank
    L = fl.length
    # grid nodes include the junctions and the cam joins so that no branch hides between samples
    u = np.unique(np.concatenate([np.linspace(0.0, L, n_u), fl.breaks]))
    xg = np.unique(np.concatenate([np.linspace(-X_LIMIT, X_LIMIT, n_x), mesh.kin.breaks]))
    cell = math.hypot(1.0 / max(n_u - 1, 1), math.pi / max(n_x - 1, 1))
    cells, xb, pieces = _cells(mesh)
    has_pieces = len(xb) > 2
    all_pieces: list[_Piece] = []
    for p, (xa, xe) in enumerate(zip(xb[:-1], xb[1:])):
        mp = mesh.cell(None, pieces[p] if has_pieces else None)
        xs = xg[(xg >= xa) & (xg <= xe)]
        F = mp.f(u[:, None], xs[None, :])
        lines = _grid_seeds(mp, u, xs, F)
        pts = np.concatenate(lines) if lines else np.zeros((0, 3))
        if has_pieces and len(pts):   # a seed the projection pushed across a cam join: onto the join
            for edge, out in ((xa, pts[:, 1] < xa), (xe, pts[:, 1] > xe)):
                if np.any(out) and abs(edge) < X_LIMIT:
                    pts[out, 1] = edge
                    pts[out, 0] = np.clip(solve_u(mp, pts[out, 1], pts[out, 0]), 0.0, L)
                    pts[out, 2] = np.abs(mp.f(pts[out, 0], pts[out, 1]))
        loops = _loop_seeds(mp, u, xs, F)
        report.loop_seeds += len(loops)
        su = np.concatenate([pts[:, 0], loops[:, 0]])
        sx = np.concatenate([pts[:, 1], loops[:, 1]])
        res = np.concatenate([pts[:, 2], np.zeros(len(loops))])
        ok = res < RESIDUAL_TOL
        if len(loops):   # the loop seeds are bisection points: polish them onto f = 0 in x
            sx[len(pts):] = solve_x(mp, su[len(pts):], sx[len(pts):])
            res[len(pts):] = np.abs(mp.f(su[len(pts):], sx[len(pts):]))
            ok[len(pts):] = res[len(pts):] < RESIDUAL_TOL
        seeds = _Seeds(su, sx, ok, np.zeros(len(su), bool), res)
        report.seeds += len(su)
        report.unconverged_seeds += int((~ok).sum())
        for s, pc, piece, box in cells:
            if pc != p:
                continue
            all_pieces += _cell_pieces(mesh, s, piece, box, seeds, cell, report, has_pieces)
        report.unclaimed_seeds += int((~seeds.claimed).sum())
        for i in np.nonzero(~seeds.claimed)[0]:
            report.events.append(("unclaimed_seed", float(seeds.u[i]), float(seeds.x[i])))
    for pc in all_pieces:
        for (uu, xx, why) in pc.stalls:
            report.events.append(("stall", uu, xx))
    branches = _assemble(mesh, all_pieces, xb, pieces, u, report)
    # deterministic order: by x of the first point
    branches.sort(key=lambda b: (float(b.x.min()), float(b.u.min())))
    return branches


# ---------------------------------------------------------------------------- assembly
@dataclass
class _End:
    piece: int          # index into the pieces list, or −1 for a connector
    side: int           # 0 start, 1 end
    u: float
    x: float
    kind: str           # cell-edge name or "stall"


def _assemble(mesh: Meshing, pcs: list[_Piece], xb, pieces, ugrid, report: TraceReport) -> list[Branch]:
    """Join the cells' pieces into branches (flank junctions, cam-join connectors)."""
    ends = _piece_ends(pcs)
    # link[(i, side)] = (j, side_j, connector points (m, 2) or None)
    link: dict[tuple[int, int], tuple] = {}
    _link_junctions(mesh.flank, pcs, ends, link)
    _link_cam_joins(mesh, xb, pieces, ugrid, ends, link, report)
    branches = _walk_chains(mesh, pcs, link)
    report.events += [e for b in branches for e in b.events]
    return branches


def _piece_ends(pcs: list[_Piece]) -> list[_End]:
    """Both ends of every open piece."""
    ends: list[_End] = []
    for i, pc in enumerate(pcs):
        if pc.closed:
            continue
        for side in (0, 1):
            j = 0 if side == 0 else -1
            ends.append(_End(i, side, float(pc.u[j]), float(pc.x[j]), pc.ends[side]))
    return ends


def _link_junctions(fl, pcs: list[_Piece], ends: list[_End], link: dict) -> None:
    """Flank junctions: an end on u = junction meets the neighbouring cell's end at the same x
    (nearest within JOIN_TOL); both ends are linked in ``link``."""
    L = fl.length
    for ub in fl.breaks[1:-1]:
        on = [e for e in ends if e.kind in ("u0", "u1") and abs(e.u - ub) < 1e-12 * max(L, 1)]
        used = set()
        for a in on:
            if id(a) in used:
                continue
            best = None
            for b in on:
                if b is a or id(b) in used or pcs[b.piece].seg == pcs[a.piece].seg:
                    continue
                if pcs[b.piece].piece != pcs[a.piece].piece:
                    continue
                d = abs(b.x - a.x)
                if d < JOIN_TOL and (best is None or d < abs(best.x - a.x)):
                    best = b
            if best is not None:
                used |= {id(a), id(best)}
                link[(a.piece, a.side)] = (best.piece, best.side, None)
                link[(best.piece, best.side)] = (a.piece, a.side, None)


def _link_cam_joins(mesh: Meshing, xb, pieces, ugrid, ends: list[_End], link: dict, report: TraceReport) -> None:
    """Cam joins: connectors along x = xj between consecutive ends where f changes side; a flank end
    reached along a connector is a branch end there (tip / root, linked to −1)."""
    L = mesh.flank.length
    for k in range(1, len(xb) - 1):
        xj = xb[k]
        left, right = pieces[k - 1], pieces[k]
        on = [e for e in ends if e.kind in ("x0", "x1") and abs(e.x - xj) < 1e-12]
        on.sort(key=lambda e: e.u)
        marks = [(0.0, None)] + [(e.u, e) for e in on] + [(L, None)]
        ml, mr = mesh.cell(None, left), mesh.cell(None, right)
        for (ua, ea), (ub_, eb) in zip(marks[:-1], marks[1:]):
            if ub_ - ua <= 1e-15 or (ea is None and eb is None):
                continue
            um = 0.5 * (ua + ub_)
            if float(ml.f(np.array([um]), np.array([xj]))[0]) * float(mr.f(np.array([um]), np.array([xj]))[0]) > 0:
                continue
            inner = ugrid[(ugrid > ua) & (ugrid < ub_)]
            conn = np.column_stack([inner, np.full(len(inner), xj)])
            report.connectors += 1
            if ea is None or eb is None:
                e = ea if ea is not None else eb
                uend = 0.0 if ea is None else L
                pts = np.vstack([conn, [[uend, xj]]]) if ea is not None else np.vstack([[[uend, xj]], conn])
                key = (e.piece, e.side)
                if key in link:
                    report.events.append(("degenerate_join", e.u, xj))
                    continue
                link[key] = (-1, 0 if uend == 0.0 else 1, pts if ea is not None else pts[::-1])
                continue
            ka, kb = (ea.piece, ea.side), (eb.piece, eb.side)
            if ka in link or kb in link:
                report.events.append(("degenerate_join", ea.u, xj))
                continue
            link[ka] = (eb.piece, eb.side, conn)
            link[kb] = (ea.piece, ea.side, conn[::-1])


def _chain_from(pcs: list[_Piece], link: dict, visited: set[int], i: int, side_in: int):
    """Points of the chain entered at piece i, side side_in, following ``link`` (the pieces walked are
    added to ``visited``); (u, x, seed flags, events, kind at its far end)."""
    us, xs, ss, events = [], [], [], []
    cur, entry = i, side_in
    while True:
        visited.add(cur)
        pc = pcs[cur]
        sd = pc.seed if pc.seed is not None else np.zeros(len(pc.u), bool)
        uu, xx, s_ = (pc.u, pc.x, sd) if entry == 0 else (pc.u[::-1], pc.x[::-1], sd[::-1])
        if us and (us[-1] == uu[0] or xs[-1] == xx[0]) and abs(us[-1] - uu[0]) + abs(xs[-1] - xx[0]) <= SAME_ROOT:
            # the shared end of two pieces (on their common edge)
            if s_[0] and not ss[-1]:
                us[-1], xs[-1], ss[-1] = float(uu[0]), float(xx[0]), True
            uu, xx, s_ = uu[1:], xx[1:], s_[1:]
        us += list(uu)
        xs += list(xx)
        ss += list(s_)
        out_side = 1 - entry
        nxt = link.get((cur, out_side))
        if nxt is None:
            kind = pc.ends[out_side]
            if kind == "stall":
                events.append(("stall", us[-1], xs[-1]))
            return us, xs, ss, events, kind
        j, side_j, cpts = nxt
        if cpts is not None:
            us += list(cpts[:, 0])
            xs += list(cpts[:, 1])
            ss += [False] * len(cpts)
        if j == -1:   # a connector that runs to a flank end
            return us, xs, ss, events, "flank_end"
        if j == i and side_j == side_in:
            if abs(us[-1] - us[0]) + abs(xs[-1] - xs[0]) <= SAME_ROOT:
                us, xs, ss = us[:-1], xs[:-1], ss[:-1]
            return us, xs, ss, events, "closed"
        if j in visited:
            events.append(("chain_revisit", us[-1], xs[-1]))
            return us, xs, ss, events, "closed"
        cur, entry = j, side_j


def _walk_chains(mesh: Meshing, pcs: list[_Piece], link: dict) -> list[Branch]:
    """The branches: open chains first (from a piece end without a link), then the closed ones (a
    closed piece, or pieces linked in a ring)."""
    visited: set[int] = set()
    branches = []
    for i, pc in enumerate(pcs):
        if i in visited or pc.closed:
            continue
        for side in (0, 1):
            if (i, side) not in link:
                us, xs, ss, ev, _ = _chain_from(pcs, link, visited, i, side)
                branches.append(_branch(mesh, us, xs, ev, False, ss))
                break
    for i, pc in enumerate(pcs):
        if i in visited:
            continue
        if pc.closed:
            visited.add(i)
            uu, xx = list(pc.u), list(pc.x)
            if len(uu) > 1 and abs(uu[-1] - uu[0]) + abs(xx[-1] - xx[0]) <= 1e-12:
                uu, xx = uu[:-1], xx[:-1]
            sd = list(pc.seed[:len(uu)]) if pc.seed is not None else None
            branches.append(_branch(mesh, uu, xx, [], True, sd))
            continue
        us, xs, ss, ev, _ = _chain_from(pcs, link, visited, i, 0)
        branches.append(_branch(mesh, us, xs, ev, True, ss))
    return branches


def _branch(mesh: Meshing, us, xs, events, closed, seed=None) -> Branch:
    """A Branch from its points: connector steps are those along a cam join (both ends exactly on
    x = ±φj), each other step's cam piece is the one at its midpoint.

    A point on a flank junction that is no seed is re-solved as the grid tracer inserted it
    (Newton in x with the flank as it is, from the straddling neighbours' interpolation), so the
    samples stay the grid tracer's to the bit."""
    u, x = np.array(us, float), np.array(xs, float)
    seed = np.zeros(len(u), bool) if seed is None else np.asarray(seed, bool)
    for ub in mesh.flank.breaks[1:-1]:
        for k in np.nonzero((u == ub) & ~seed)[0]:
            if 0 < k < len(u) - 1 and (u[k - 1] - ub) * (u[k + 1] - ub) < 0:
                mk = mesh.cell(None, int(mesh.kin.piece_at(np.array(x[k])))) if mesh.kin.breaks else mesh
                w = (ub - u[k - 1]) / (u[k + 1] - u[k - 1])
                xk = solve_x(mk, np.array([ub]), np.array([x[k - 1] + w * (x[k + 1] - x[k - 1])]))
                xk = solve_x(mk, np.array([ub]), xk)[0]   # (the grid tracer polished its junction points twice)
                if abs(xk - x[k]) < 1e-9:      # the same root (else keep the cell's exact one)
                    x[k] = xk
    brk = np.array(mesh.kin.breaks)
    if len(brk) and len(u) > 1:
        onb = np.isin(x, brk)
        conn = onb[:-1] & onb[1:] & (x[:-1] == x[1:])
        piece = mesh.kin.piece_at(0.5 * (x[:-1] + x[1:]))
    else:
        conn = np.zeros(max(len(u) - 1, 0), bool)
        piece = np.zeros(max(len(u) - 1, 0), int)
    return Branch(u, x, mesh.flank.segment(u), closed, conn, piece, tuple(events))
