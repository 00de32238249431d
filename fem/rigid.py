"""Analytic rigid master surfaces: signed gap, outward normal and gap Hessian.

Every master offers ``gap(x) -> (g, n, c)`` for points x (2, n) in mm: g the signed distance
(> 0 outside the rigid body, i.e. open), n the master's outward unit normal at the foot point
(∂g/∂x = n) and c the curvature coefficient of the Hessian, ∂²g/∂x² = c·t⊗t with t ⟂ n.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from conjugate.kinematics import Ellipse


@dataclass(frozen=True)
class RigidPlane:
    """Half-plane {(x − point)·normal < 0} is rigid; ``normal`` points to the free side."""

    point: tuple[float, float]
    normal: tuple[float, float]

    def gap(self, x: np.ndarray):
        n = np.asarray(self.normal, float) / np.hypot(*self.normal)
        g = (x[0] - self.point[0]) * n[0] + (x[1] - self.point[1]) * n[1]
        return g, np.repeat(n[:, None], x.shape[1], axis=1), np.zeros_like(g)


@dataclass(frozen=True)
class RigidDisk:
    """Rigid disk of radius R about ``center``; the slave lies outside."""

    center: tuple[float, float]
    radius: float

    def gap(self, x: np.ndarray):
        d = x - np.asarray(self.center, float)[:, None]
        r = np.hypot(d[0], d[1])
        return r - self.radius, d / r, 1.0 / r


@dataclass(frozen=True)
class CamContour:
    """Rigid cam: the inward parallel curve at ``offset`` of the ellipse (a on +Y, b on X), mm.

    Signed distance from the analytic curve: foot point on the ellipse by Newton in the parametric
    angle τ, P(τ) = (b sin τ, a cos τ); g = (x − P)·n + offset. Exact while |g − offset| stays below
    the smallest radius of curvature b²/a (the cam radius here is ~25 mm, gaps are µm).
    """

    a: float
    b: float
    offset: float

    @classmethod
    def grown(cls, r_m: float, a: float, offset: float, lam: float) -> "CamContour":
        """Cam of the assembly at growth λ ∈ [0, 1]: a_λ = r_m + λ(a − r_m), b_λ by inextensibility."""
        a_l = r_m + lam * (a - r_m)
        if a_l <= r_m * (1 + 1e-14):
            return cls(r_m, r_m, offset)
        return cls(a_l, Ellipse.inextensible(r_m, a_l).b, offset)

    def foot(self, x: np.ndarray, tol: float = 1e-15, maxit: int = 50) -> np.ndarray:
        """Parametric angle τ of the foot point on the ellipse of every point x (2, n)."""
        a, b = self.a, self.b
        tau = np.arctan2(x[0] / b, x[1] / a)
        if a == b:
            return tau
        for _ in range(maxit):
            s, c = np.sin(tau), np.cos(tau)
            P = np.stack([b * s, a * c])
            dP = np.stack([b * c, -a * s])
            f = np.sum((P - x) * dP, axis=0)
            df = np.sum(dP * dP, axis=0) - np.sum((P - x) * P, axis=0)
            step = f / df
            tau = tau - step
            if np.max(np.abs(step)) < tol:
                break
        return tau

    def point(self, tau: np.ndarray) -> np.ndarray:
        """Contour point at parametric angle τ of the ellipse (2, n)."""
        a, b = self.a, self.b
        s, c = np.sin(tau), np.cos(tau)
        n = np.stack([s / b, c / a])
        n /= np.hypot(n[0], n[1])
        return np.stack([b * s, a * c]) - self.offset * n

    def gap(self, x: np.ndarray):
        a, b = self.a, self.b
        tau = self.foot(x)
        s, c = np.sin(tau), np.cos(tau)
        P = np.stack([b * s, a * c])
        n = np.stack([s / b, c / a])
        n /= np.hypot(n[0], n[1])
        g = np.sum((x - P) * n, axis=0) + self.offset
        kappa = a * b / (b**2 * c**2 + a**2 * s**2) ** 1.5     # ellipse curvature
        kc = 1.0 / (1.0 / kappa - self.offset)                  # contour curvature
        return g, n, kc / (1.0 + kc * g)

    @property
    def area(self) -> float:
        """Area enclosed by the contour (Steiner: A − offset·P + π·offset²), mm²."""
        e = Ellipse(self.a, self.b, 0.0)
        per = 2 * math.pi * self.a if self.a == self.b else e.perimeter()
        return math.pi * self.a * self.b - self.offset * per + math.pi * self.offset**2
