"""Validity of envelope points and the conjugate zones with exactly located bounds.

Along every root branch (``branches.py``) each exact root gives a point r2 of
S2. It is a real conjugate point only if no other position of the tooth
(either flank, any x' in [−90°, 90°]) covers it (``envelope.Cover``). The zone
of contact is then the set of WG positions x at which some valid root exists.
Its bounds are events along the branches, each solved by root finding on the
exact functions (not by sampling):

- ``tip`` / ``root``: the branch reaches the end of the flank (u = 0 / u = L);
- ``fold``: x is extremal along the branch inside a segment (f_u = 0): the
  branch turns back in WG angle;
- ``junction``: x is extremal exactly at an arc/line junction (f_u jumps sign);
- ``crossing``: the branch enters the region swept by another part of the
  tooth's motion (it crosses another envelope branch in S2), located where the
  cover depth changes sign;
- ``tip_path``: the same, where the covering boundary is the path of the tooth
  tip rather than an envelope branch;
- ``domain``: the branch leaves the computed range |x| ≤ 90°.

Where a branch reverses along the flank (f_x = 0, the contact point on the
FS turns back) the zone is continuous; such points are recorded as
``reversal`` events but never end a zone.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from .branches import X_LIMIT, Branch, solve_u, solve_x
from .dca import SEGMENT_NAMES
from .envelope import Cover, Meshing, to_s2
from .kinematics import rotate_t

LOCAL_WINDOW = np.radians(0.5)  # covering positions closer than this to x are "local"
SEARCH_WINDOW = np.radians(5.0)  # while locating a crossing, x' is searched this close to the cover


@dataclass(frozen=True)
class Event:
    """An exactly located point on a branch: where it is and what happens there."""

    kind: str
    u: float
    x: float


@dataclass
class ClassifiedBranch:
    """A branch with validity, events and S2 points (all arrays aligned)."""

    u: np.ndarray
    x: np.ndarray
    segment: np.ndarray
    q: np.ndarray          # S2 points (mm)
    depth: np.ndarray      # cover depth (mm), > tol = covered
    valid: np.ndarray
    kind: np.ndarray       # per point: "" or the event kind located at this vertex
    events: list[Event] = field(default_factory=list)


@dataclass(frozen=True)
class Zone:
    """A conjugate zone of one flank, in the method's independent variable x (rad)."""

    flank: str
    x: tuple[float, float]
    u: tuple[float, float]
    segments: tuple[str, ...]
    ends: tuple[str, str]


class _Walker:
    """Exact points between two consecutive roots of a branch, by a local parameter λ ∈ [0, 1]."""

    def __init__(self, mesh: Meshing, u0, x0, u1, x1, by_u: bool | None = None):
        self.mesh, self.u0, self.x0, self.du, self.dx = mesh, u0, x0, u1 - u0, x1 - x0
        self.by_u = abs(self.du) / mesh.flank.length >= abs(self.dx) if by_u is None else by_u

    def __call__(self, lam: float) -> tuple[float, float]:
        if self.by_u:
            u = self.u0 + lam * self.du
            x = float(solve_x(self.mesh, np.array([u]), np.array([self.x0 + lam * self.dx]))[0])
        else:
            x = self.x0 + lam * self.dx
            u = float(solve_u(self.mesh, np.array([x]), np.array([self.u0 + lam * self.du]))[0])
        return u, x


def classify(mesh: Meshing, cover: Cover, br: Branch, tol: float, xtol: float) -> ClassifiedBranch:
    """Validity of every root of a branch, with folds, junction folds and validity changes inserted.

    Parameters
    ----------
    tol : cover depth (mm) above which a point counts as covered
    xtol : accuracy (rad) of the located events in x
    """
    u, x = br.u.copy(), br.x.copy()
    kin, fl = mesh.kin, mesh.flank
    new_u, new_x, new_k = [], [], []

    # -- smooth folds: f_u changes sign between two roots of the same segment
    _, fu, _ = mesh.f(u, x, derivs=True)
    seg = fl.segment(u)
    at_break = np.isin(u, fl.breaks)
    for i in np.nonzero((np.sign(fu[:-1]) != np.sign(fu[1:])) & (seg[:-1] == seg[1:])
                        & ~at_break[:-1] & ~at_break[1:])[0]:
        w = _Walker(mesh, u[i], x[i], u[i + 1], x[i + 1], by_u=True)  # fold: tangent along u
        g = lambda lam: float(mesh.f(*map(np.atleast_1d, w(lam)), derivs=True)[1][0])  # noqa: E731
        if g(0.0) * g(1.0) >= 0:
            continue
        uf, xf = w(optimize.brentq(g, 0.0, 1.0, xtol=1e-14, rtol=1e-15))
        new_u.append((i, uf)), new_x.append(xf), new_k.append("fold")
    # -- reversals (f_x = 0): recorded, zone-continuous
    _, _, fx = mesh.f(u, x, derivs=True)
    reversals = []
    for i in np.nonzero(np.sign(fx[:-1]) != np.sign(fx[1:]))[0]:
        w = _Walker(mesh, u[i], x[i], u[i + 1], x[i + 1])
        h = lambda lam: float(mesh.f(*map(np.atleast_1d, w(lam)), derivs=True)[2][0])  # noqa: E731
        if h(0.0) * h(1.0) < 0:
            lam = optimize.brentq(h, 0.0, 1.0, xtol=1e-14)
            ur, xr = w(lam)
            reversals.append(Event("reversal", ur, xr))
    kinds = np.array([""] * len(u), dtype=object)
    # insert folds (descending index so earlier indices stay valid)
    for (i, uf), xf, kd in sorted(zip(new_u, new_x, new_k), key=lambda t: -t[0][0]):
        u = np.insert(u, i + 1, uf)
        x = np.insert(x, i + 1, xf)
        kinds = np.insert(kinds, i + 1, kd)
    # junction folds: x extremal at a vertex lying on a junction
    onj = np.isin(u, fl.breaks[1:-1])
    dxl = np.diff(x)
    for j in np.nonzero(onj)[0]:
        if 0 < j < len(u) - 1 and dxl[j - 1] * dxl[j] < 0:
            kinds[j] = "junction"

    # -- validity
    q = to_s2(kin(x), mesh.geometry(u)[0])
    depth, xcov = cover.depth_split(q, x, LOCAL_WINDOW)
    valid = depth <= tol
    # locate validity changes exactly
    ins = []
    for i in np.nonzero(valid[:-1] != valid[1:])[0]:
        ins.append(_locate_change(mesh, cover, u, x, i, valid, xcov, tol, xtol))
    for i, (uc, xc, kd) in sorted(zip(np.nonzero(valid[:-1] != valid[1:])[0], ins), key=lambda t: -t[0]):
        u = np.insert(u, i + 1, uc)
        x = np.insert(x, i + 1, xc)
        kinds = np.insert(kinds, i + 1, kd)
        valid = np.insert(valid, i + 1, True)
        depth = np.insert(depth, i + 1, 0.0)
    q = to_s2(kin(x), mesh.geometry(u)[0])
    # branch ends
    for j in (0, len(u) - 1):
        if not kinds[j]:
            kinds[j] = ("tip" if u[j] <= 1e-12 else "root" if u[j] >= fl.length - 1e-12
                        else "domain" if abs(abs(x[j]) - X_LIMIT) < 1e-12 else "end")
    events = [Event(str(k), float(uu), float(xx)) for k, uu, xx in zip(kinds, u, x) if k]
    events += reversals
    return ClassifiedBranch(u, x, fl.segment(u), q, depth, valid, kinds, events)


def _locate_change(mesh, cover, u, x, i, valid, xcov, tol, xtol):
    """Exact validity change between roots i and i+1: returns (u, x, kind)."""
    w = _Walker(mesh, u[i], x[i], u[i + 1], x[i + 1])
    bad = i if not valid[i] else i + 1
    xc = xcov[bad]
    far = abs(xc - x[bad]) > 2 * LOCAL_WINDOW

    win = (xc - SEARCH_WINDOW, xc + SEARCH_WINDOW)

    def g(lam):
        uu, xx = w(lam)
        qq = to_s2(mesh.kin(np.array([xx])), mesh.geometry(np.array([uu]))[0])
        if far:
            d, _ = cover.depth(qq, exclude=np.array([xx]), exclude_width=LOCAL_WINDOW, window=win)
            return float(d[0])
        d, _ = cover.depth_split(qq, np.array([xx]), LOCAL_WINDOW)
        return float(d[0]) - tol

    ga, gb = g(0.0), g(1.0)
    if ga * gb > 0:  # excluded depth not signed here: fall back to the thresholded full depth
        far = False
        ga, gb = g(0.0), g(1.0)
    lam_tol = xtol / max(abs(w.dx), 1e-300) if abs(w.dx) > 0 else 1e-12
    if ga * gb < 0:
        lam = optimize.brentq(g, 0.0, 1.0, xtol=min(1e-10, lam_tol), rtol=1e-15)
    else:  # no sign change to solve on (not met for dca160): keep the last valid root
        lam = 0.0 if valid[i] else 1.0
    uc, xcr = w(lam)
    # what covers the point just beyond: an envelope branch (flank) or the tip path
    qq = to_s2(mesh.kin(np.array([xcr])), mesh.geometry(np.array([uc]))[0])
    _, xa = cover.depth(qq, exclude=np.array([xcr]), exclude_width=LOCAL_WINDOW)
    mo = mesh.kin(xa)
    local = rotate_t(mo.beta, qq - mo.p)[0]
    kind = "tip_path" if abs(local[1] - mesh.flank.y_tip) < 1e-6 else "crossing"
    return uc, xcr, kind


def zones_of(branches: list[ClassifiedBranch], flank: str) -> list[Zone]:
    """Union of the x-intervals covered by valid roots, with the kinds of their ends."""
    pieces = []  # (x_lo, x_hi, kind_lo, kind_hi, u_lo, u_hi, segments)
    for b in branches:
        n = len(b.u)
        j = 0
        while j < n:
            if not b.valid[j]:
                j += 1
                continue
            k = j
            while k + 1 < n and b.valid[k + 1]:
                k += 1
            # split the run [j, k] at x extrema (fold, junction)
            cuts = [j] + [m for m in range(j + 1, k) if b.kind[m] in ("fold", "junction")] + [k]
            for s, e in zip(cuts[:-1], cuts[1:]):
                if e == s:
                    continue
                xs = b.x[s:e + 1]
                lo, hi = (s, e) if b.x[s] <= b.x[e] else (e, s)
                kinds = [b.kind[lo] or "validity", b.kind[hi] or "validity"]
                segs = tuple(sorted({SEGMENT_NAMES[int(v)] for v in b.segment[s:e + 1]},
                                    key=SEGMENT_NAMES.index))
                pieces.append((float(xs.min()), float(xs.max()), kinds[0], kinds[1],
                               float(b.u[s:e + 1].min()), float(b.u[s:e + 1].max()), segs))
            j = k + 1
    pieces.sort()
    zones: list[Zone] = []
    for p in pieces:
        if zones and p[0] <= zones[-1].x[1] + 1e-12:
            z = zones[-1]
            hi, khi = (p[1], p[3]) if p[1] > z.x[1] else (z.x[1], z.ends[1])
            segs = tuple(sorted(set(z.segments) | set(p[6]), key=SEGMENT_NAMES.index))
            zones[-1] = Zone(flank, (z.x[0], hi), (min(z.u[0], p[4]), max(z.u[1], p[5])), segs,
                             (z.ends[0], khi))
        else:
            zones.append(Zone(flank, (p[0], p[1]), (p[4], p[5]), p[6], (p[2], p[3])))
    return zones
