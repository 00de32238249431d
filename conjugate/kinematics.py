"""Neutral ellipse and flexspline-tooth kinematics (``spec/conjugate.md``).

Frames: S2 fixed to the CS (Y2 on the tooth-space axis), S fixed to the wave
generator (Y on the major axis), S1 fixed to one FS tooth. A tooth point r1
maps to S2 as r2 = R(β)·r1 + p. Lengths in mm, angles in radians.

Two kinematics share one interface, :class:`Motion`, evaluated at the
independent variable x (an array):

- ``precise``: x = φ1, the polar angle of O1 on the deformed neutral curve;
- ``approximate``: x = φ, the undeformed angle, with the classical first-order
  relations (w at the undeformed angle, linearised inextensibility and tilt).

Every quantity comes with its first and second derivative in x, in closed form.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, special


# ---------------------------------------------------------------------------- ellipse
@dataclass(frozen=True)
class Ellipse:
    """Neutral ellipse with semi-axes a (major, on Y) and b; r_m the undeformed radius (mm)."""

    a: float
    b: float
    r_m: float

    @classmethod
    def inextensible(cls, r_m: float, a: float) -> "Ellipse":
        """The ellipse of semi-major axis a whose perimeter equals 2π·r_m.

        Solves 4·a·E(1 − b²/a²) = 2π·r_m for b (scipy.special.ellipe) to machine precision.
        """
        if not a > r_m > 0:
            raise ValueError(f"need a > r_m > 0, got a = {a}, r_m = {r_m}")
        g = lambda b: 4.0 * a * special.ellipe(1.0 - (b / a) ** 2) - 2.0 * math.pi * r_m  # noqa: E731
        b = optimize.brentq(g, 1e-9 * a, a, xtol=1e-16 * a, rtol=4 * np.finfo(float).eps, maxiter=200)
        return cls(a=a, b=b, r_m=r_m)

    @property
    def eps2(self) -> float:
        """Second eccentricity squared ε² = a²/b² − 1."""
        return (self.a / self.b) ** 2 - 1.0

    def perimeter(self) -> float:
        return 4.0 * self.a * special.ellipe(1.0 - (self.b / self.a) ** 2)

    def radius(self, phi: np.ndarray, order: int = 0) -> np.ndarray:
        """r(φ) = a / sqrt(1 + ε² sin² φ) and its φ-derivatives up to ``order`` (≤ 3).

        Returns an array of shape (order + 1, *φ.shape): r, ṙ, r̈, r⃛.
        """
        phi = np.asarray(phi, dtype=float)
        e2, a = self.eps2, self.a
        s2 = np.sin(2 * phi)
        g = 1.0 + e2 * np.sin(phi) ** 2
        g1, g2, g3 = e2 * s2, 2 * e2 * np.cos(2 * phi), -4 * e2 * s2
        out = [a * g**-0.5]
        if order >= 1:
            out.append(-0.5 * a * g**-1.5 * g1)
        if order >= 2:
            out.append(0.75 * a * g**-2.5 * g1**2 - 0.5 * a * g**-1.5 * g2)
        if order >= 3:
            out.append(-1.875 * a * g**-3.5 * g1**3 + 2.25 * a * g**-2.5 * g1 * g2 - 0.5 * a * g**-1.5 * g3)
        return np.stack(out)

    def arc_length(self, phi: np.ndarray) -> np.ndarray:
        """s(φ) = ∫0^φ sqrt(r² + ṙ²) dφ = b·E(τ, −ε²), τ = atan2(a sin φ, b cos φ); |φ| ≤ π/2."""
        phi = np.asarray(phi, dtype=float)
        tau = np.arctan2(self.a * np.sin(phi), self.b * np.cos(phi))
        return self.b * special.ellipeinc(tau, -self.eps2)

    def radius_integral(self, phi: np.ndarray) -> np.ndarray:
        """∫0^φ r dφ = a·F(φ, −ε²)."""
        return self.a * special.ellipkinc(np.asarray(phi, dtype=float), -self.eps2)

    def contour(self, phi: np.ndarray, offset: float = 0.0) -> np.ndarray:
        """Points of the ellipse's parallel curve at inward distance ``offset`` (frame S, mm).

        φ is the polar angle of the ellipse point from Y towards X; returns (..., 2) as (X, Y).
        """
        r, rd = self.radius(phi, 1)
        er = np.stack([np.sin(phi), np.cos(phi)], -1)
        et = np.stack([np.cos(phi), -np.sin(phi)], -1)
        pt = r[..., None] * er
        tan = rd[..., None] * er + r[..., None] * et
        nrm = np.stack([-tan[..., 1], tan[..., 0]], -1)  # tangent turned +90°: outward
        nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
        return pt - offset * nrm


# ---------------------------------------------------------------------------- motion
@dataclass(frozen=True)
class Motion:
    """Tooth pose in S2 and its x-derivatives; arrays of x's shape (p has a trailing 2).

    Attributes: x (independent variable), phi1 (polar angle of O1 in S),
    phi2 (WG rotation), gamma, mu, beta (and beta1 = dβ/dx, beta2 = d²β/dx²),
    p, p1, p2 (O1 in S2 and its derivatives), r (|O1|).
    """

    x: np.ndarray
    phi1: np.ndarray
    phi2: np.ndarray
    gamma: np.ndarray
    mu: np.ndarray
    beta: np.ndarray
    beta1: np.ndarray
    beta2: np.ndarray
    p: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    r: np.ndarray


def _pose(x, phi1, phi2, gamma, g1, g2, mu, m1, m2, r, r1, r2) -> Motion:
    """Assemble β, p and their derivatives from γ, μ, r and theirs."""
    er = np.stack([np.sin(gamma), np.cos(gamma)], -1)
    et = np.stack([np.cos(gamma), -np.sin(gamma)], -1)
    p = r[..., None] * er
    p1 = r1[..., None] * er + (r * g1)[..., None] * et
    p2 = ((r2 - r * g1**2)[..., None] * er + (2 * r1 * g1 + r * g2)[..., None] * et)
    return Motion(x=x, phi1=phi1, phi2=phi2, gamma=gamma, mu=mu, beta=gamma + mu, beta1=g1 + m1,
                  beta2=g2 + m2, p=p, p1=p1, p2=p2, r=r)


@dataclass(frozen=True)
class Kinematics:
    """Tooth kinematics of one method for one gear.

    Parameters
    ----------
    ellipse : the neutral ellipse (a, b, r_m), mm
    ratio : zf / zc
    method : "precise" (x = φ1) or "approximate" (x = φ)
    deformation : for "approximate": "ellipse" (w = r(φ) − r_m, default) or "cos2" (w = w0 cos 2φ)
    """

    ellipse: Ellipse
    ratio: float
    method: str = "precise"
    deformation: str = "ellipse"

    def __post_init__(self):
        if self.method not in ("precise", "approximate"):
            raise ValueError(f"method must be 'precise' or 'approximate', got {self.method!r}")
        if self.deformation not in ("ellipse", "cos2"):
            raise ValueError(f"deformation must be 'ellipse' or 'cos2', got {self.deformation!r}")

    @classmethod
    def from_case(cls, case, method: str) -> "Kinematics":
        ell = Ellipse.inextensible(case.r_m, case.a)
        return cls(ell, case.gear.zf / case.gear.zc, method, case.conjugate.approx_deformation)

    def __call__(self, x: np.ndarray) -> Motion:
        x = np.asarray(x, dtype=float)
        return self._precise(x) if self.method == "precise" else self._approximate(x)

    # ------------------------------------------------------------ precise
    def _precise(self, phi1: np.ndarray) -> Motion:
        ell, k = self.ellipse, self.ratio
        r, r1, r2, r3 = ell.radius(phi1, 3)
        D = r**2 + r1**2
        sq = np.sqrt(D)
        phi2 = k * ell.arc_length(phi1) / ell.r_m
        dphi2 = k * sq / ell.r_m
        ddphi2 = k * (r * r1 + r1 * r2) / (sq * ell.r_m)
        gamma, g1, g2 = phi1 - phi2, 1.0 - dphi2, -ddphi2
        mu = -np.arctan(r1 / r)
        N = r2 * r - r1**2
        m1 = -N / D
        dN = r3 * r - r1 * r2
        dD = 2 * r * r1 + 2 * r1 * r2
        m2 = -(dN * D - N * dD) / D**2
        return _pose(phi1, phi1, phi2, gamma, g1, g2, mu, m1, m2, r, r1, r2)

    # ------------------------------------------------------------ approximate
    def _deflection(self, phi: np.ndarray):
        """w, w', w'', w''' and v = −∫0^φ w dφ at the undeformed angle φ."""
        ell = self.ellipse
        if self.deformation == "ellipse":
            r = ell.radius(phi, 3)
            w = np.concatenate([(r[0] - ell.r_m)[None], r[1:]])
            v = ell.r_m * phi - ell.radius_integral(phi)
        else:
            w0 = ell.a - ell.r_m
            c, s = np.cos(2 * phi), np.sin(2 * phi)
            w = np.stack([w0 * c, -2 * w0 * s, -4 * w0 * c, 8 * w0 * s])
            v = -0.5 * w0 * s
        return w, v

    def _approximate(self, phi: np.ndarray) -> Motion:
        ell, k = self.ellipse, self.ratio
        (w, w1, w2, w3), v = self._deflection(phi)
        rm = ell.r_m
        psi = phi + v / rm
        phi2 = k * phi
        gamma = psi - phi2
        g1 = 1.0 - w / rm - k
        g2 = -w1 / rm
        mu, m1, m2 = -w1 / rm, -w2 / rm, -w3 / rm
        return _pose(phi, psi, phi2, gamma, g1, g2, mu, m1, m2, rm + w, w1, w2)


def rotate(beta: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """R(β)·xy with R(θ) = [[cos θ, sin θ], [−sin θ, cos θ]]; broadcasts over leading axes."""
    c, s = np.cos(beta), np.sin(beta)
    return np.stack([c * xy[..., 0] + s * xy[..., 1], -s * xy[..., 0] + c * xy[..., 1]], -1)


def rotate_t(beta: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """R(β)ᵀ·xy (the inverse rotation)."""
    c, s = np.cos(beta), np.sin(beta)
    return np.stack([c * xy[..., 0] - s * xy[..., 1], s * xy[..., 0] + c * xy[..., 1]], -1)
