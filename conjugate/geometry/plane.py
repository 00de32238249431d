"""Plane geometry shared by the conjugate, profile, backlash and meshing code (mm, rad).

Rotations use R(θ) = [[cos θ, sin θ], [−sin θ, cos θ]], which turns +Y towards +X by θ (the sense
of the wave-generator and tooth angles throughout). Pieces are the exact ``conjugate.geometry.curves``
``Line`` and ``Arc``.
"""
from __future__ import annotations

import math

import numpy as np

from conjugate.geometry.curves import Arc, Line

Piece = Line | Arc


def vec2(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(..., 2) array from two components (cheaper than np.stack for small arrays)."""
    out = np.empty(np.shape(x) + (2,))
    out[..., 0], out[..., 1] = x, y
    return out


def rotate(beta: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """R(β)·xy; broadcasts over leading axes (one angle per point, or one for all)."""
    c, s = np.cos(beta), np.sin(beta)
    return vec2(c * xy[..., 0] + s * xy[..., 1], -s * xy[..., 0] + c * xy[..., 1])


def rotate_t(beta: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """R(β)ᵀ·xy (the inverse rotation)."""
    c, s = np.cos(beta), np.sin(beta)
    return vec2(c * xy[..., 0] - s * xy[..., 1], s * xy[..., 0] + c * xy[..., 1])


def rot(theta: float, xy) -> np.ndarray:
    """R(θ)·xy for one angle and any point-like ``xy`` (tuple, list or array)."""
    return rotate(theta, np.asarray(xy, dtype=float))


def short_arc(center, radius, p_from, p_to) -> Arc:
    """The shorter arc of the circle (center, radius) from the direction of p_from to that of p_to."""
    c = np.asarray(center, dtype=float)
    a0 = math.atan2(p_from[1] - c[1], p_from[0] - c[0])
    d = math.atan2(p_to[1] - c[1], p_to[0] - c[0]) - a0
    a1 = a0 + (d + math.pi) % (2 * math.pi) - math.pi
    return Arc((float(c[0]), float(c[1])), float(radius), a0, a1)


def tangent_at(pc: Piece, end: int) -> np.ndarray:
    """Unit tangent in the piece's running direction at its start (end=0) or end (end=1)."""
    if isinstance(pc, Line):
        d = np.subtract(pc.p1, pc.p0)
        return d / np.linalg.norm(d)
    th = pc.theta0 if end == 0 else pc.theta1
    s = np.sign(pc.theta1 - pc.theta0)
    return s * np.array([-math.sin(th), math.cos(th)])


def reversed_piece(pc: Piece) -> Piece:
    """The same piece run the other way."""
    if isinstance(pc, Line):
        return Line(pc.p1, pc.p0)
    return Arc(pc.center, pc.radius, pc.theta1, pc.theta0)


def circle_intersections(c0, r0: float, c1, r1: float) -> np.ndarray:
    """The intersection points of two circles, shape (k, 2) with k = 0 or 2 (a tangency gives
    two equal points)."""
    c0, c1 = np.asarray(c0, float), np.asarray(c1, float)
    d = float(np.linalg.norm(c1 - c0))
    if d == 0 or d > r0 + r1 or d < abs(r0 - r1):
        return np.zeros((0, 2))
    a = (r0 * r0 - r1 * r1 + d * d) / (2 * d)
    h = math.sqrt(max(r0 * r0 - a * a, 0.0))
    e = (c1 - c0) / d
    m = c0 + a * e
    n = np.array([-e[1], e[0]])
    return np.array([m + h * n, m - h * n])


def nearest_by_angle(points: np.ndarray, center, angle: float) -> np.ndarray:
    """Of ``points`` (k, 2), the one whose polar angle about ``center`` (from +X towards +Y, rad) is
    nearest ``angle`` (rad, modulo 2π): which of two circle intersections a construction means.
    ValueError if there are no points."""
    ang = np.arctan2(points[:, 1] - center[1], points[:, 0] - center[0])
    return points[int(np.argmin(np.abs((ang - angle + np.pi) % (2 * np.pi) - np.pi)))]


def fillet_between(c1, r1: float, s1: int, c2, r2: float, s2: int, rf: float, near) -> tuple | None:
    """A fillet circle of radius ``rf`` tangent to two circles.

    ``s = +1``: the fillet lies outside that circle (external tangency, centre at distance r + rf);
    ``s = −1``: inside it (internal tangency, distance r − rf). Of the two solutions the one
    whose centre is nearest the point ``near`` is taken. Returns (centre, tangent point on circle 1,
    tangent point on circle 2), or None if no such circle exists.
    """
    c1, c2 = np.asarray(c1, float), np.asarray(c2, float)
    d1, d2 = r1 + s1 * rf, r2 + s2 * rf
    if d1 <= 0 or d2 <= 0:
        return None
    pts = circle_intersections(c1, d1, c2, d2)
    if len(pts) == 0:
        return None
    c = pts[int(np.argmin(np.linalg.norm(pts - np.asarray(near, float), axis=1)))]
    t1 = c1 + r1 * (c - c1) / np.linalg.norm(c - c1)
    t2 = c2 + r2 * (c - c2) / np.linalg.norm(c - c2)
    return c, t1, t2
