"""Flexspline-tooth kinematics on a neutral curve (``spec/conjugate.md``, ``docs/cams.md``).

Frames: S2 fixed to the CS (Y2 on the tooth-space axis), S fixed to the wave
generator (Y on the major axis), S1 fixed to one FS tooth. A tooth point r1
maps to S2 as r2 = R(β)·r1 + p. Lengths in mm, angles in radians.

Two kinematics share one interface, :class:`Motion`, evaluated at the
independent variable x (an array):

- ``precise``: x = φ1, the polar angle of O1 on the deformed neutral curve;
- ``approximate``: x = φ, the undeformed angle, with the classical first-order
  relations (w at the undeformed angle, linearised inextensibility and tilt).

Every quantity comes with its first and second derivative in x, in closed form. The neutral
curve is any :mod:`conjugate.geometry.neutral` shape (the ellipse by default). Where its curvature jumps
(the joins of a four-arc cam) β' and so the meshing function jump in x: ``breaks`` lists those x
in (−π/2, π/2), and ``piece`` fixes the formulas of one smooth piece of the curve (their analytic
continuation beyond it), which the root tracer uses on each side of a jump.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from conjugate.geometry.neutral import Ellipse, NeutralCurve
from conjugate.geometry.neutral import from_case as curve_from_case
from conjugate.geometry.plane import vec2, rotate, rotate_t  # noqa: F401 (rotate, rotate_t: re-exported for the callers)

__all__ = ["Ellipse", "Kinematics", "Motion", "polar_pose", "rotate", "rotate_t"]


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

def polar_pose(gamma: np.ndarray, mu: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pose kernel: (β, p) of a tooth whose origin O1 lies at distance ``r`` (mm) from the WG axis at
    polar angle ``gamma`` in S2 (rad, from +Y2 towards +X2) and whose axis is tilted by ``mu`` from the
    radius (rad): β = γ + μ, p = r·(sin γ, cos γ). Every pose of the package is built by it."""
    return gamma + mu, vec2(r * np.sin(gamma), r * np.cos(gamma))


def _pose(x, phi1, phi2, gamma, g1, g2, mu, m1, m2, r, r1, r2) -> Motion:
    """Assemble β, p and their derivatives from γ, μ, r and theirs."""
    sn, cs = np.sin(gamma), np.cos(gamma)          # e_r = (sin γ, cos γ), e_t = (cos γ, −sin γ)
    a1, b1 = r * g1, r2 - r * g1**2
    b2 = 2 * r1 * g1 + r * g2
    beta, p = polar_pose(gamma, mu, r)
    p1 = vec2(r1 * sn + a1 * cs, r1 * cs + a1 * -sn)
    p2 = vec2(b1 * sn + b2 * cs, b1 * cs + b2 * -sn)
    return Motion(x=x, phi1=phi1, phi2=phi2, gamma=gamma, mu=mu, beta=beta, beta1=g1 + m1,
                  beta2=g2 + m2, p=p, p1=p1, p2=p2, r=r)


@dataclass(frozen=True)
class Kinematics:
    """Tooth kinematics of one method for one gear.

    Parameters
    ----------
    curve : the neutral curve (any :mod:`conjugate.geometry.neutral` shape, r_m its undeformed radius), mm
    ratio : zf / zc
    method : "precise" (x = φ1) or "approximate" (x = φ)
    deformation : for "approximate": "ellipse" (w = ρ(φ) − r_m of the neutral curve, whatever its
        shape; default) or "cos2" (w = w0 cos 2φ with w0 = ρ(0) − r_m)
    piece : None (the curve as it is) or one smooth piece whose formulas are used at every x
    """

    curve: NeutralCurve
    ratio: float
    method: str = "precise"
    deformation: str = "ellipse"
    piece: int | None = None

    def __post_init__(self):
        if self.method not in ("precise", "approximate"):
            raise ValueError(f"method must be 'precise' or 'approximate', got {self.method!r}")
        if self.deformation not in ("ellipse", "cos2"):
            raise ValueError(f"deformation must be 'ellipse' or 'cos2', got {self.deformation!r}")

    @classmethod
    def from_case(cls, case, method: str) -> "Kinematics":
        curve = case.neutral if hasattr(case, "neutral") else curve_from_case(case)
        return cls(curve, case.gear.zf / case.gear.zc, method, case.conjugate.approx_deformation)

    @property
    def ellipse(self) -> NeutralCurve:
        """The neutral curve (the name is kept from when it was always an ellipse)."""
        return self.curve

    @property
    def breaks(self) -> tuple[float, ...]:
        """x in (−π/2, π/2) where β' jumps, ascending: ±φj of the curve's joins in both methods
        (φ1 = φj, or w evaluated at the undeformed φ = φj); none for the "cos2" deformation."""
        if self.method == "approximate" and self.deformation == "cos2":
            return ()
        j = self.curve.joins
        return tuple(sorted([-p for p in j] + list(j)))

    def piece_at(self, x: np.ndarray) -> np.ndarray:
        """Smooth piece of the curve at each x (0 everywhere for a smooth motion)."""
        if not self.breaks:
            return np.zeros(np.shape(x), dtype=int)
        return self.curve.piece_of(x)

    def on_piece(self, piece: int | None) -> "Kinematics":
        """The same kinematics evaluated with the formulas of one smooth piece of the curve."""
        if piece == self.piece or not self.breaks:
            return self
        return dataclasses.replace(self, piece=piece)

    def __call__(self, x: np.ndarray) -> Motion:
        x = np.asarray(x, dtype=float)
        return self._precise(x) if self.method == "precise" else self._approximate(x)

    def pose(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(β, p) only, by the same operations as the full :class:`Motion` (bitwise equal) at about
        half the cost: what the cover test evaluates at its many trial positions."""
        x = np.asarray(x, dtype=float)
        cv = self.curve
        if self.method == "precise":
            r, r1 = cv.radius(x, 1, self.piece)
            gamma = x - self.ratio * cv.arc_length(x, self.piece) / cv.r_m
            mu = -np.arctan(r1 / r)
        else:
            rm = cv.r_m
            if self.deformation == "ellipse":
                rr = cv.radius(x, 1, self.piece)
                w, w1 = rr[0] - rm, rr[1]
                v = rm * x - cv.radius_integral(x)
            else:
                w0 = cv.major_radius - rm
                w, w1 = w0 * np.cos(2 * x), -2 * w0 * np.sin(2 * x)
                v = -0.5 * w0 * np.sin(2 * x)
            gamma = (x + v / rm) - self.ratio * x
            mu = -w1 / rm
            r = rm + w
        return polar_pose(gamma, mu, r)

    # ------------------------------------------------------------ precise
    def _precise(self, phi1: np.ndarray) -> Motion:
        cv, k = self.curve, self.ratio
        r, r1, r2, r3 = cv.radius(phi1, 3, self.piece)
        D = r**2 + r1**2
        sq = np.sqrt(D)
        phi2 = k * cv.arc_length(phi1, self.piece) / cv.r_m
        dphi2 = k * sq / cv.r_m
        ddphi2 = k * (r * r1 + r1 * r2) / (sq * cv.r_m)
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
        cv = self.curve
        if self.deformation == "ellipse":
            r = cv.radius(phi, 3, self.piece)
            w = np.concatenate([(r[0] - cv.r_m)[None], r[1:]])
            v = cv.r_m * phi - cv.radius_integral(phi)
        else:
            w0 = cv.major_radius - cv.r_m
            c, s = np.cos(2 * phi), np.sin(2 * phi)
            w = np.stack([w0 * c, -2 * w0 * s, -4 * w0 * c, 8 * w0 * s])
            v = -0.5 * w0 * s
        return w, v

    def _approximate(self, phi: np.ndarray) -> Motion:
        k = self.ratio
        (w, w1, w2, w3), v = self._deflection(phi)
        rm = self.curve.r_m
        psi = phi + v / rm
        phi2 = k * phi
        gamma = psi - phi2
        g1 = 1.0 - w / rm - k
        g2 = -w1 / rm
        mu, m1, m2 = -w1 / rm, -w2 / rm, -w3 / rm
        return _pose(phi, psi, phi2, gamma, g1, g2, mu, m1, m2, rm + w, w1, w2)
