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
- ``domain``: the branch leaves the computed range |x| ≤ 90°;
- ``cam_join``: x is extremal on a connector along a cam join (x = ±φj, where
  the curvature of a four-arc cam jumps): the branch arrives at the join and
  turns back;
- ``stall``: the tracer could not continue the branch (recorded, see
  ``branches.TraceReport``).

Where a branch reverses along the flank (f_x = 0, the contact point on the
FS turns back) the zone is continuous; such points are recorded as
``reversal`` events but never end a zone; so are the ends of connectors a
branch runs through (``join_connector``).

A validity change is located by Brent's method on the cover depth; where
that function has no sign change between two roots of opposite validity, by
bisection on the validity test itself (which always brackets); an event that
still cannot be located is recorded as ``unlocated`` (and labels the zone
end), never replaced by the last valid root.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from conjugate.envelope.branches import X_LIMIT, Branch, solve_u, solve_x
from conjugate.geometry.dca import ALL_SEGMENT_NAMES, SEGMENT_NAMES
from conjugate.envelope.meshing import Cover, Meshing, to_s2
from conjugate.motion.kinematics import rotate_t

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
    connector: np.ndarray | None = None   # per step: runs along a cam join
    piece: np.ndarray | None = None       # per step: cam piece
    segment_names: tuple[str, ...] = SEGMENT_NAMES   # the flank's names of the segment ids
    breaks: np.ndarray | None = None                  # the flank's segment ends (u, mm)


@dataclass(frozen=True)
class Zone:
    """A conjugate zone of one flank, in the method's independent variable x (rad)."""

    flank: str
    x: tuple[float, float]
    u: tuple[float, float]
    segments: tuple[str, ...]
    ends: tuple[str, str]


class _Walker:
    """Exact points between two consecutive roots of a branch, by a local parameter λ ∈ [0, 1].

    ``mesh`` is the meshing function of the step's cam piece; on a connector (x fixed at a cam
    join) the points are (u0 + λ·du, x0).
    """

    def __init__(self, mesh: Meshing, u0, x0, u1, x1, by_u: bool | None = None, connector: bool = False):
        self.mesh, self.u0, self.x0, self.du, self.dx = mesh, u0, x0, u1 - u0, x1 - x0
        self.connector = connector
        self.by_u = abs(self.du) / mesh.flank.length >= abs(self.dx) if by_u is None else by_u

    def __call__(self, lam: float) -> tuple[float, float]:
        if self.connector:
            return self.u0 + lam * self.du, self.x0
        L = self.mesh.flank.length
        span = max(abs(self.dx), abs(self.du) / L)
        if self.by_u:
            u = self.u0 + lam * self.du
            x = float(solve_x(self.mesh, np.array([u]), np.array([self.x0 + lam * self.dx]))[0])
            off = abs(x - (self.x0 + lam * self.dx))
        else:
            x = self.x0 + lam * self.dx
            u = float(solve_u(self.mesh, np.array([x]), np.array([self.u0 + lam * self.du]))[0])
            off = abs(u - (self.u0 + lam * self.du)) / L
        if not off <= span + 1e-9:   # Newton left the step: it would be a point of another branch
            raise RuntimeError(f"root between ({self.u0:.9g} mm, {np.degrees(self.x0):.9g}°) and the next root "
                               f"of its branch not found within the step (Newton moved {off:.3g} away)")
        return u, x


def _per_step(mesh: Meshing, u, x, piece, what: int):
    """Partial ``what`` (1: f_u, 2: f_x) at both ends of every step, with the step's cam piece:
    (value at the step's start, value at its end)."""
    a, b = np.empty(len(u) - 1), np.empty(len(u) - 1)
    for p in np.unique(piece):
        m = piece == p
        mp = mesh.cell(None, int(p)) if mesh.kin.breaks else mesh
        i = np.nonzero(m)[0]
        a[i] = mp.f(u[i], x[i], derivs=True)[what]
        b[i] = mp.f(u[i + 1], x[i + 1], derivs=True)[what]
    return a, b


def classify(mesh: Meshing, cover: Cover, br: Branch, tol: float, xtol: float) -> ClassifiedBranch:
    """Validity of every root of a branch, with folds, junction folds and validity changes inserted.

    Parameters
    ----------
    tol : cover depth (mm) above which a point counts as covered
    xtol : accuracy (rad) of the located events in x
    """
    u, x = br.u.copy(), br.x.copy()
    conn, pce = br.connector.copy(), br.piece.copy()
    kin, fl = mesh.kin, mesh.flank
    cellmesh = (lambda p: mesh) if not kin.breaks else (lambda p: mesh.cell(None, int(p)))  # noqa: E731
    recorded: list[Event] = [Event(k, float(uu), float(xx)) for k, uu, xx in br.events]
    folds = _folds(mesh, cellmesh, u, x, pce, conn, recorded)
    reversals = _reversals(mesh, cellmesh, u, x, pce, conn, recorded)
    kinds = np.array([""] * len(u), dtype=object)
    u, x, kinds, conn, pce = _insert_folds(folds, u, x, kinds, conn, pce)
    _mark_junctions_and_joins(fl, u, x, conn, kinds, recorded)
    u, x, kinds, valid, depth, conn, pce = _validity(mesh, cover, cellmesh, u, x, kinds, conn, pce, tol, xtol)
    q = to_s2(kin(x), mesh.geometry(u)[0])
    _mark_ends(fl, u, x, kinds, recorded)
    events = [Event(str(k), float(uu), float(xx)) for k, uu, xx in zip(kinds, u, x) if k]
    events += reversals + recorded
    return ClassifiedBranch(u, x, fl.segment(u), q, depth, valid, kinds, events, conn, pce, fl.segment_names,
                            np.asarray(fl.breaks))


def _folds(mesh: Meshing, cellmesh, u, x, pce, conn, recorded: list) -> list[tuple[int, float, float]]:
    """Smooth folds: f_u changes sign between two roots of the same segment (not on a connector);
    (step index, u, x) of each located fold, an unlocated one recorded as an event."""
    out = []
    if len(u) < 2:
        return out
    fl = mesh.flank
    fu0, fu1 = _per_step(mesh, u, x, pce, 1)
    seg = fl.segment(u)
    at_break = np.isin(u, fl.breaks)
    cand = ((np.sign(fu0) != np.sign(fu1)) & (seg[:-1] == seg[1:]) & ~at_break[:-1] & ~at_break[1:]
            & ~conn)
    for i in np.nonzero(cand)[0]:
        mi = cellmesh(pce[i])
        w = _Walker(mi, u[i], x[i], u[i + 1], x[i + 1], by_u=True)  # fold: tangent along u
        g = lambda lam: float(mi.f(*map(np.atleast_1d, w(lam)), derivs=True)[1][0])  # noqa: E731
        if g(0.0) * g(1.0) >= 0:
            recorded.append(Event("fold_unlocated", float(u[i]), float(x[i])))
            continue
        uf, xf = w(optimize.brentq(g, 0.0, 1.0, xtol=1e-14, rtol=1e-15))
        out.append((i, uf, xf))
    return out


def _reversals(mesh: Meshing, cellmesh, u, x, pce, conn, recorded: list) -> list[Event]:
    """Reversals (f_x = 0 between two roots, not on a connector): recorded, zone-continuous."""
    out = []
    if len(u) < 2:
        return out
    fx0, fx1 = _per_step(mesh, u, x, pce, 2)
    for i in np.nonzero((np.sign(fx0) != np.sign(fx1)) & ~conn)[0]:
        mi = cellmesh(pce[i])
        w = _Walker(mi, u[i], x[i], u[i + 1], x[i + 1])
        h = lambda lam: float(mi.f(*map(np.atleast_1d, w(lam)), derivs=True)[2][0])  # noqa: E731
        if h(0.0) * h(1.0) < 0:
            lam = optimize.brentq(h, 0.0, 1.0, xtol=1e-14)
            ur, xr = w(lam)
            out.append(Event("reversal", ur, xr))
        else:
            recorded.append(Event("reversal_unlocated", float(u[i]), float(x[i])))
    return out


def _insert_folds(folds, u, x, kinds, conn, pce):
    """The branch with the folds inserted after their steps (descending index, so that earlier
    indices stay valid)."""
    for i, uf, xf in sorted(folds, key=lambda t: -t[0]):
        u = np.insert(u, i + 1, uf)
        x = np.insert(x, i + 1, xf)
        kinds = np.insert(kinds, i + 1, "fold")
        conn = np.insert(conn, i, conn[i])
        pce = np.insert(pce, i, pce[i])
    return u, x, kinds, conn, pce


def _mark_junctions_and_joins(fl, u, x, conn, kinds, recorded: list) -> None:
    """Junction folds (x extremal at a vertex on a flank junction) and cam joins (a run of connector
    steps, x extremal there when the branch comes back), marked in ``kinds``."""
    onj = np.isin(u, fl.breaks[1:-1])
    dxl = np.diff(x)
    for j in np.nonzero(onj)[0]:
        if 0 < j < len(u) - 1 and dxl[j - 1] * dxl[j] < 0:
            kinds[j] = "junction"
    j = 0
    while j < len(conn):
        if not conn[j]:
            j += 1
            continue
        k = j
        while k + 1 < len(conn) and conn[k + 1]:
            k += 1
        a, b = j, k + 1                       # vertices a..b lie on the join
        recorded.append(Event("join_connector", float(u[a]), float(x[a])))
        recorded.append(Event("join_connector", float(u[b]), float(x[b])))
        if 0 < a and b < len(u) - 1 and (x[a] - x[a - 1]) * (x[b + 1] - x[b]) < 0:
            kinds[a] = "cam_join"
        j = k + 1


def _validity(mesh: Meshing, cover: Cover, cellmesh, u, x, kinds, conn, pce, tol: float, xtol: float):
    """Cover depth and validity (depth ≤ tol) of every root, the validity changes located exactly and
    inserted; returns (u, x, kinds, valid, depth, connector, piece)."""
    q = to_s2(mesh.kin(x), mesh.geometry(u)[0])
    depth, xcov = cover.depth_split(q, x, LOCAL_WINDOW)
    valid = depth <= tol
    chg = np.nonzero(valid[:-1] != valid[1:])[0]
    ins = [_locate_change(mesh, cover, u, x, i, valid, xcov, tol, xtol, bool(conn[i]), cellmesh(pce[i]))
           for i in chg]
    for i, (uc, xc, kd) in sorted(zip(chg, ins), key=lambda t: -t[0]):
        u = np.insert(u, i + 1, uc)
        x = np.insert(x, i + 1, xc)
        kinds = np.insert(kinds, i + 1, kd)
        valid = np.insert(valid, i + 1, True)
        depth = np.insert(depth, i + 1, 0.0)
        conn = np.insert(conn, i, conn[i])
        pce = np.insert(pce, i, pce[i])
    return u, x, kinds, valid, depth, conn, pce


def _mark_ends(fl, u, x, kinds, recorded: list) -> None:
    """The kind of the branch's two ends, unless an event already marks them: stall, tip, root,
    domain (|x| at X_LIMIT) or end."""
    stalls = {(round(e.u, 12), round(e.x, 12)) for e in recorded if e.kind == "stall"}
    for j in (0, len(u) - 1):
        if not kinds[j]:
            kinds[j] = ("stall" if (round(float(u[j]), 12), round(float(x[j]), 12)) in stalls
                        else "tip" if u[j] <= 1e-12 else "root" if u[j] >= fl.length - 1e-12
                        else "domain" if abs(abs(x[j]) - X_LIMIT) < 1e-12 else "end")


def _locate_change(mesh, cover, u, x, i, valid, xcov, tol, xtol, connector=False, step_mesh=None):
    """Exact validity change between roots i and i+1: returns (u, x, kind).

    Brent's method on the cover depth where it changes sign over the step; otherwise bisection on
    the validity test (valid at one end, covered at the other: it always brackets) to the same
    accuracy; if even that test disagrees with the ends' validity, the change is returned at the
    step's middle with kind ``unlocated``.
    """
    step_mesh = mesh if step_mesh is None else step_mesh
    w = _Walker(step_mesh, u[i], x[i], u[i + 1], x[i + 1], connector=connector)
    bad = i if not valid[i] else i + 1
    xc = xcov[bad]
    far = abs(xc - x[bad]) > 2 * LOCAL_WINDOW

    win = (xc - SEARCH_WINDOW, xc + SEARCH_WINDOW)

    def point(lam):
        uu, xx = w(lam)
        return uu, xx, to_s2(mesh.kin(np.array([xx])), mesh.geometry(np.array([uu]))[0])

    def g(lam):
        uu, xx, qq = point(lam)
        if far:
            d, _ = cover.depth(qq, exclude=np.array([xx]), exclude_width=LOCAL_WINDOW, window=win)
            return float(d[0])
        d, _ = cover.depth_split(qq, np.array([xx]), LOCAL_WINDOW)
        return float(d[0]) - tol

    ga, gb = g(0.0), g(1.0)
    if ga * gb > 0:  # excluded depth not signed here: fall back to the thresholded full depth
        far = False
        ga, gb = g(0.0), g(1.0)
    span = max(abs(w.dx), abs(w.du) / mesh.flank.length)
    lam_tol = min(1e-3, xtol / span) if span > 0 else 1e-12   # λ to the zone-bound accuracy xtol (≤ 1e-3 of the step)
    kind = None
    if ga * gb < 0:
        lam = optimize.brentq(g, 0.0, 1.0, xtol=lam_tol, rtol=1e-15)
    else:   # bisection on the validity test itself
        def is_valid(lam):
            _, xx, qq = point(lam)
            d, _ = cover.depth_split(qq, np.array([xx]), LOCAL_WINDOW)
            return bool(d[0] <= tol)

        lo, hi = 0.0, 1.0
        if is_valid(lo) == bool(valid[i]) and is_valid(hi) == bool(valid[i + 1]):
            while hi - lo > lam_tol:
                mid = 0.5 * (lo + hi)
                if is_valid(mid) == bool(valid[i]):
                    lo = mid
                else:
                    hi = mid
            lam = lo if valid[i] else hi      # the located change, on its valid side
        else:
            lam, kind = 0.5, "unlocated"
    uc, xcr = w(lam)
    if kind is not None:
        return uc, xcr, kind
    # what covers the point just beyond: an envelope branch (flank) or the tip path
    qq = to_s2(mesh.kin(np.array([xcr])), mesh.geometry(np.array([uc]))[0])
    _, xa = cover.depth(qq, exclude=np.array([xcr]), exclude_width=LOCAL_WINDOW)
    mo = mesh.kin(xa)
    local = rotate_t(mo.beta, qq - mo.p)[0]
    kind = "tip_path" if bool(mesh.flank.on_tip(local)) else "crossing"
    return uc, xcr, kind


EDGE_SEGMENTS = ("tip_round", "root_fillet")


def _edge_class(b: ClassifiedBranch) -> tuple[np.ndarray, np.ndarray] | None:
    """Per point: whether it lies on an edge break (tip round, root fillet) and whether on the flank
    proper; a point exactly on a junction between the two belongs to both. None: no edge segments."""
    names = b.segment_names
    is_edge = np.array([nm in EDGE_SEGMENTS for nm in names])
    if not is_edge.any():
        return None
    br = np.asarray(b.breaks)
    last = len(br) - 2
    right = np.clip(np.searchsorted(br, b.u, side="right") - 1, 0, last)
    left = np.clip(np.searchsorted(br, b.u, side="left") - 1, 0, last)
    return is_edge[right] | is_edge[left], ~is_edge[right] | ~is_edge[left]


def zones_of(branches: list[ClassifiedBranch], flank: str, edge: bool = False) -> list[Zone]:
    """Union of the x-intervals covered by valid roots, with the kinds of their ends.

    On a flank with edge breaks (tip round, root fillet) the zones of the flank proper (``edge``
    False) and of the edge breaks (``edge`` True: their envelopes, which bound the swept region
    beyond the flank's zones as the sharp corner's path does) are separate; where a run passes from
    one to the other its end is named by the segment it passes onto (e.g. ``tip_round``).
    """
    pieces = []  # (x_lo, x_hi, kind_lo, kind_hi, u_lo, u_hi, segments)
    for b in branches:
        n = len(b.u)
        cls = _edge_class(b)
        if cls is None:
            if edge:
                continue
            member = b.valid
        else:
            member = b.valid & (cls[0] if edge else cls[1])
        j = 0
        while j < n:
            if not member[j]:
                j += 1
                continue
            k = j
            while k + 1 < n and member[k + 1]:
                k += 1
            # split the run [j, k] at x extrema (fold, junction)
            cuts = [j] + [m for m in range(j + 1, k) if b.kind[m] in ("fold", "junction", "cam_join")] + [k]
            for s, e in zip(cuts[:-1], cuts[1:]):
                if e == s:
                    continue
                xs = b.x[s:e + 1]
                lo, hi = (s, e) if b.x[s] <= b.x[e] else (e, s)
                kinds = [b.kind[lo] or _handover(b, lo, member) or "validity",
                         b.kind[hi] or _handover(b, hi, member) or "validity"]
                names = {b.segment_names[int(v)] for v in b.segment[s:e + 1]}
                if cls is not None:     # a junction point's segment id may name the other class
                    names = {nm for nm in names if (nm in EDGE_SEGMENTS) == edge} or names
                segs = tuple(sorted(names, key=ALL_SEGMENT_NAMES.index))
                pieces.append((float(xs.min()), float(xs.max()), kinds[0], kinds[1],
                               float(b.u[s:e + 1].min()), float(b.u[s:e + 1].max()), segs))
            j = k + 1
    pieces.sort()
    zones: list[Zone] = []
    for p in pieces:
        if zones and p[0] <= zones[-1].x[1] + 1e-12:
            z = zones[-1]
            hi, khi = (p[1], p[3]) if p[1] > z.x[1] else (z.x[1], z.ends[1])
            segs = tuple(sorted(set(z.segments) | set(p[6]), key=ALL_SEGMENT_NAMES.index))
            zones[-1] = Zone(flank, (z.x[0], hi), (min(z.u[0], p[4]), max(z.u[1], p[5])), segs,
                             (z.ends[0], khi))
        else:
            zones.append(Zone(flank, (p[0], p[1]), (p[4], p[5]), p[6], (p[2], p[3])))
    return zones


def _handover(b: ClassifiedBranch, i: int, member: np.ndarray) -> str:
    """The segment a run of valid points passes onto at its end i ("" if it does not: the run ends
    because the points stop being valid)."""
    for j in (i - 1, i + 1):
        if 0 <= j < len(b.u) and b.valid[j] and not member[j]:
            return b.segment_names[int(b.segment[j])] if b.u[j] != b.u[i] else ""
    return ""
