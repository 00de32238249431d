"""Analytic rigid master surfaces: signed gap, outward normal and gap Hessian.

Every master offers ``gap(x) -> (g, n, c)`` for points x (2, n) in mm: g the signed distance
(> 0 outside the rigid body, i.e. open), n the master's outward unit normal at the foot point
(∂g/∂x = n) and c the curvature coefficient of the Hessian, ∂²g/∂x² = c·t⊗t with t ⟂ n.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from conjugate.geometry.neutral import Ellipse, NeutralCurve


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
class CamContour:
    """Rigid cam: the inward parallel curve at ``offset`` of the neutral curve, mm.

    ``curve`` None: the ellipse (a on +Y, b on X) — signed distance from the analytic curve with the
    foot point on the ellipse by Newton in the parametric angle τ, P(τ) = (b sin τ, a cos τ).
    ``curve`` a :mod:`conjugate.geometry.neutral` curve (any shape; a, b then hold its major and minor radii):
    the foot point by safeguarded Newton in the polar angle φ of P(φ) = ρ(φ)(sin φ, cos φ) — kept in
    a bracket by bisection, so it also converges across the curvature jump of a four-arc cam.
    Either way g = (x − P)·n + offset, exact while |g − offset| stays below the smallest radius of
    curvature (the cam radius here is ~25 mm, gaps are µm).

    Construction: ``CamContour.grown(r_m, a, offset, λ)`` (the ellipse) or, for any cam,
    ``CamContour.from_curve(case.neutral, case.gear.t / 2, λ)``.
    """

    a: float
    b: float
    offset: float
    curve: NeutralCurve | None = None

    @classmethod
    def grown(cls, r_m: float, a: float, offset: float, lam: float) -> "CamContour":
        """Cam of the assembly at growth λ ∈ [0, 1]: a_λ = r_m + λ(a − r_m), b_λ by inextensibility."""
        a_l = r_m + lam * (a - r_m)
        if a_l <= r_m * (1 + 1e-14):
            return cls(r_m, r_m, offset)
        return cls(a_l, Ellipse.inextensible(r_m, a_l).b, offset)

    @classmethod
    def from_curve(cls, curve: NeutralCurve, offset: float, lam: float = 1.0) -> "CamContour":
        """Cam of the assembly at growth λ ∈ [0, 1] of any neutral curve: ``curve.grown(λ)`` (the same
        shape at deformation λ·w0, inextensible; λ = 0 the circle r_m, the bore at offset t/2).
        An ellipse gives exactly :meth:`grown`."""
        if isinstance(curve, Ellipse):
            return cls.grown(curve.r_m, curve.a, offset, lam)
        c = curve if lam == 1.0 else curve.grown(lam)
        return cls(c.major_radius, c.minor_radius, offset, c)

    def foot(self, x: np.ndarray, tol: float = 1e-15, maxit: int = 50) -> np.ndarray:
        """Foot-point parameter on the neutral curve of every point x (2, n): the ellipse's parametric
        angle τ, or a generic curve's polar angle φ."""
        if self.curve is not None:
            return self._foot_polar(x, tol)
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

    def _frame(self, phi: np.ndarray):
        """P, P', P'' of the neutral curve at polar angles φ, each (2, n)."""
        r, r1, r2 = self.curve.radius(phi, 2)
        er = np.stack([np.sin(phi), np.cos(phi)])
        et = np.stack([np.cos(phi), -np.sin(phi)])
        return r * er, r1 * er + r * et, (r2 - r) * er + 2 * r1 * et

    def _foot_polar(self, x: np.ndarray, tol: float, half: float = 0.05) -> np.ndarray:
        """Safeguarded Newton on h(φ) = (P − x)·P' = 0 in the bracket φ0 ± ``half`` (φ0 the point's
        polar angle; h < 0 below the foot, > 0 above it for points near a convex curve)."""
        phi0 = np.arctan2(x[0], x[1])
        lo, hi = phi0 - half, phi0 + half
        phi = phi0.copy()
        for _ in range(200):
            P, P1, P2 = self._frame(phi)
            d = P - x
            h = np.sum(d * P1, axis=0)
            dh = np.sum(P1 * P1, axis=0) + np.sum(d * P2, axis=0)
            lo = np.where(h < 0, phi, lo)
            hi = np.where(h > 0, phi, hi)
            new = phi - h / np.where(dh > 0, dh, 1.0)
            new = np.where((dh > 0) & (new > lo) & (new < hi), new, 0.5 * (lo + hi))
            step = new - phi
            phi = new
            if np.max(np.abs(step), initial=0.0) < tol:
                break
        else:
            raise RuntimeError(f"cam foot point did not converge (last step {np.max(np.abs(step)):.3g} rad)")
        return phi

    def point(self, tau: np.ndarray) -> np.ndarray:
        """Contour point (2, n) at the foot parameter of :meth:`foot` (τ of the ellipse, φ otherwise)."""
        if self.curve is not None:
            return self.curve.contour(np.asarray(tau, float), self.offset).T
        a, b = self.a, self.b
        s, c = np.sin(tau), np.cos(tau)
        n = np.stack([s / b, c / a])
        n /= np.hypot(n[0], n[1])
        return np.stack([b * s, a * c]) - self.offset * n

    def gap(self, x: np.ndarray):
        if self.curve is not None:
            phi = self.foot(x)
            P, P1, _ = self._frame(phi)
            sp = np.hypot(P1[0], P1[1])
            n = np.stack([-P1[1], P1[0]]) / sp                   # tangent turned +90°: outward
            g = np.sum((x - P) * n, axis=0) + self.offset
            kappa = self.curve.curvature(phi)                     # neutral-curve curvature
            kc = 1.0 / (1.0 / kappa - self.offset)
            return g, n, kc / (1.0 + kc * g)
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
        if self.curve is not None:
            c = self.curve
            return c.area() - self.offset * c.perimeter() + math.pi * self.offset**2
        e = Ellipse(self.a, self.b, 0.0)
        per = 2 * math.pi * self.a if self.a == self.b else e.perimeter()
        return math.pi * self.a * self.b - self.offset * per + math.pi * self.offset**2
