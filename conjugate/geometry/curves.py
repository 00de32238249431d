"""Exact plane curve pieces: straight segments and circular arcs.

These are the common language of the geometry: the DCA flank is a chain of
them, the fitted CS profile is another chain, and the mesher turns each piece
into a gmsh line or circle arc. Coordinates are millimetres in whatever frame
the owner states; angles are radians, measured from +X towards +Y.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Line:
    """Segment from ``p0`` to ``p1`` (mm)."""

    p0: tuple[float, float]
    p1: tuple[float, float]

    @property
    def length(self) -> float:
        return float(np.hypot(self.p1[0] - self.p0[0], self.p1[1] - self.p0[1]))

    def point(self, s: np.ndarray) -> np.ndarray:
        """Points at arc length ``s`` from ``p0``; shape (..., 2)."""
        p0, p1 = np.asarray(self.p0), np.asarray(self.p1)
        d = (p1 - p0) / self.length
        return p0 + np.asarray(s)[..., None] * d

    def mirrored(self) -> "Line":
        """Mirror image in the Y axis (x → −x)."""
        return Line((-self.p0[0], self.p0[1]), (-self.p1[0], self.p1[1]))


@dataclass(frozen=True)
class Arc:
    """Circular arc ``center + radius·(cos θ, sin θ)`` for θ from ``theta0`` to ``theta1``.

    ``theta1 < theta0`` means the arc runs clockwise. Angles in radians.
    """

    center: tuple[float, float]
    radius: float
    theta0: float
    theta1: float

    @property
    def length(self) -> float:
        return abs(self.theta1 - self.theta0) * self.radius

    def point(self, s: np.ndarray) -> np.ndarray:
        """Points at arc length ``s`` from the start; shape (..., 2)."""
        th = self.theta0 + np.sign(self.theta1 - self.theta0) * np.asarray(s) / self.radius
        return np.stack([self.center[0] + self.radius * np.cos(th),
                         self.center[1] + self.radius * np.sin(th)], axis=-1)

    @property
    def p0(self) -> tuple[float, float]:
        return tuple(self.point(np.array(0.0)))

    @property
    def p1(self) -> tuple[float, float]:
        return tuple(self.point(np.array(self.length)))

    def mirrored(self) -> "Arc":
        """Mirror image in the Y axis: θ → π − θ."""
        return Arc((-self.center[0], self.center[1]), self.radius,
                   np.pi - self.theta0, np.pi - self.theta1)


Piece = Line | Arc


def sample_chain(pieces: tuple[Piece, ...], ds: float) -> np.ndarray:
    """Points along a chain of pieces, spacing at most ``ds`` (mm), ends included."""
    out = []
    for k, pc in enumerate(pieces):
        n = max(2, int(np.ceil(pc.length / ds)) + 1)
        s = np.linspace(0.0, pc.length, n)
        pts = pc.point(s)
        out.append(pts if k == 0 else pts[1:])
    return np.concatenate(out)
