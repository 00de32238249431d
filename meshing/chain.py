"""Closed chains of exact pieces (conjugate.geometry.curves Line/Arc) in the global gear frame.

Global frame: origin at the gear centre, mm. Polar angles of teeth are measured
from +Y towards +X (the sense of ``conjugate.motion.kinematics.rotate``: R(θ)·(0, 1) =
(sin θ, cos θ)), so tooth k of a ring of z teeth sits at θ_k = 2πk/z, clockwise
seen with +X right and +Y up. Arc angles (``Arc.theta0/theta1``) keep the
conjugate.geometry.curves convention: from +X towards +Y.

A :class:`Labelled` piece carries the physical group it belongs to, its role in
the tooth (e.g. ``right_concave``) and its tooth index.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from conjugate.geometry.curves import Arc, Line
from conjugate.geometry.plane import rot

Piece = Line | Arc


@dataclass(frozen=True)
class Labelled:
    """A piece with its physical group, its role in the tooth and the tooth index."""

    piece: Piece
    group: str
    role: str
    tooth: int


def rotate_piece(pc: Piece, theta: float) -> Piece:
    """The piece turned by R(θ) about the origin (arc angles shift by −θ)."""
    if isinstance(pc, Line):
        return Line(tuple(rot(theta, pc.p0)), tuple(rot(theta, pc.p1)))
    c = rot(theta, pc.center)
    return Arc((float(c[0]), float(c[1])), pc.radius, pc.theta0 - theta, pc.theta1 - theta)


def mirror_piece(pc: Piece) -> Piece:
    """Mirror in the Y axis (x → −x)."""
    return pc.mirrored()


def arc_between(center, radius: float, p0, p1, ccw: bool | None = None) -> Arc:
    """The arc of the circle (center, radius) from p0 to p1, the shorter way unless ``ccw`` given."""
    t0 = math.atan2(p0[1] - center[1], p0[0] - center[0])
    t1 = math.atan2(p1[1] - center[1], p1[0] - center[0])
    d = (t1 - t0 + math.pi) % (2 * math.pi) - math.pi
    if ccw is True and d < 0:
        d += 2 * math.pi
    if ccw is False and d > 0:
        d -= 2 * math.pi
    return Arc((float(center[0]), float(center[1])), float(radius), t0, t0 + d)


def start(pc: Piece) -> np.ndarray:
    return np.asarray(pc.p0, dtype=float)


def end(pc: Piece) -> np.ndarray:
    return np.asarray(pc.p1, dtype=float)


def signed_area(pieces) -> float:
    """½∮(x dy − y dx) of a closed chain, exact per piece (mm²); > 0 counter-clockwise."""
    total = 0.0
    for pc in pieces:
        if isinstance(pc, Line):
            (x0, y0), (x1, y1) = pc.p0, pc.p1
            total += 0.5 * (x0 * y1 - x1 * y0)
        else:
            cx, cy = pc.center
            r, t0, t1 = pc.radius, pc.theta0, pc.theta1
            total += 0.5 * (r * cx * (math.sin(t1) - math.sin(t0)) - r * cy * (math.cos(t1) - math.cos(t0))
                            + r * r * (t1 - t0))
    return total


def closest_on_piece(pc: Piece, xy: np.ndarray) -> np.ndarray:
    """The point of the piece (segment or arc) nearest to each of the points (..., 2), exact (mm)."""
    xy = np.asarray(xy, dtype=float)
    if isinstance(pc, Line):
        p0, p1 = np.asarray(pc.p0), np.asarray(pc.p1)
        d = p1 - p0
        s = np.clip(((xy - p0) @ d) / (d @ d), 0.0, 1.0)
        return p0 + s[..., None] * d
    c = np.asarray(pc.center)
    v = xy - c
    th = np.arctan2(v[..., 1], v[..., 0])
    lo, hi = min(pc.theta0, pc.theta1), max(pc.theta0, pc.theta1)
    # angle of each point relative to the arc start, wrapped into [lo, lo + 2π)
    inside = (th - lo) % (2 * np.pi) <= (hi - lo)
    on_arc = c + pc.radius * np.stack([np.cos(th), np.sin(th)], -1)
    e0, e1 = np.asarray(pc.p0), np.asarray(pc.p1)
    end = np.where((np.linalg.norm(xy - e0, axis=-1) <= np.linalg.norm(xy - e1, axis=-1))[..., None], e0, e1)
    return np.where(inside[..., None], on_arc, end)


def distance_to_piece(pc: Piece, xy: np.ndarray) -> np.ndarray:
    """Euclidean distance from points (..., 2) to the piece (segment or arc), exact (mm)."""
    xy = np.asarray(xy, dtype=float)
    return np.linalg.norm(xy - closest_on_piece(pc, xy), axis=-1)


def closest_on_chain(pieces, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The nearest point of a chain to each point (..., 2) and its distance (mm)."""
    xy = np.asarray(xy, dtype=float)
    best, dist = np.zeros_like(xy), np.full(xy.shape[:-1], np.inf)
    for pc in pieces:
        q = closest_on_piece(pc, xy)
        d = np.linalg.norm(xy - q, axis=-1)
        better = d < dist
        best, dist = np.where(better[..., None], q, best), np.where(better, d, dist)
    return best, dist


def tangent_at_foot(pc: Piece, foot: np.ndarray) -> np.ndarray:
    """Unit tangent of the piece, in its running direction, at points ``foot`` (..., 2) on it."""
    foot = np.asarray(foot, dtype=float)
    if isinstance(pc, Line):
        d = np.subtract(pc.p1, pc.p0)
        return np.broadcast_to(d / np.linalg.norm(d), foot.shape)
    v = foot - np.asarray(pc.center)
    th = np.arctan2(v[..., 1], v[..., 0])
    sg = math.copysign(1.0, pc.theta1 - pc.theta0)
    return sg * np.stack([-np.sin(th), np.cos(th)], -1)


def signed_distance_to_chain(pieces, xy: np.ndarray, free: str = "right") -> tuple[np.ndarray, np.ndarray]:
    """The nearest point of a G1 chain to each point (..., 2) and the signed distance (mm): > 0 on the
    chain's ``free`` side ("right" or "left" of its running direction), < 0 on the other, 0 on it.

    The sign is the side of the point against the tangent at its foot, so a point on the chain is
    exactly 0 (no parity rule, no polygon), and the value is exact wherever the foot is unique. Valid
    for points whose nearest point is not an end of the chain (the chain's direction is continuous
    at its inner vertices: a G1 chain)."""
    xy = np.asarray(xy, dtype=float)
    best, dist = np.zeros_like(xy), np.full(xy.shape[:-1], np.inf)
    tan = np.zeros_like(xy)
    for pc in pieces:
        q = closest_on_piece(pc, xy)
        d = np.linalg.norm(xy - q, axis=-1)
        better = d < dist
        best, dist = np.where(better[..., None], q, best), np.where(better, d, dist)
        tan = np.where(better[..., None], tangent_at_foot(pc, q), tan)
    v = xy - best
    cross = tan[..., 0] * v[..., 1] - tan[..., 1] * v[..., 0]        # > 0: the point is left of the tangent
    sign = np.where(cross > 0, 1.0, -1.0) * (1.0 if free == "left" else -1.0)
    return best, np.where(dist > 0, sign * dist, 0.0)


def distance_to_chain(pieces, xy: np.ndarray) -> np.ndarray:
    """Distance from points to the nearest piece of a chain (mm)."""
    xy = np.asarray(xy, dtype=float)
    out = np.full(xy.shape[:-1], np.inf)
    for pc in pieces:
        out = np.minimum(out, distance_to_piece(pc, xy))
    return out


def check_closed(pieces, tol: float, what: str) -> None:
    """Raise ValueError if consecutive pieces do not meet (cyclically) within ``tol`` mm."""
    n = len(pieces)
    for i in range(n):
        gap = float(np.linalg.norm(end(pieces[i]) - start(pieces[(i + 1) % n])))
        if gap > tol:
            raise ValueError(f"{what}: piece {i} ends {gap:.3e} mm away from the start of piece "
                             f"{(i + 1) % n} (must meet within {tol:g} mm)")


def polar_angle(xy) -> np.ndarray:
    """Polar angle from +Y towards +X (rad), in (−π, π]."""
    xy = np.asarray(xy, dtype=float)
    return np.arctan2(xy[..., 0], xy[..., 1])


