"""Neutral curves of the wave generator: the deformed flexspline's mid-rim curve (``docs/cams.md``).

A neutral curve is a closed, convex, two-lobe curve about the WG centre in polar form ρ(φ), φ the
polar angle from the major axis (+Y) towards +X (rad), lengths in mm. Every shape is even, π-periodic
and symmetric about the X axis: ρ(−φ) = ρ(φ) = ρ(π − φ). Its length equals the undeformed neutral
circle's, 2π·r_m (inextensibility), which fixes the shape's one free size parameter.

Shapes (all with the major-axis deformation set by w0 = w0*·m):

- :class:`Ellipse`: a = r_m + w0 on Y, b solved (closed forms: elliptic integrals);
- :class:`FourierCam`: ρ = r0 + Σ_k c_k cos 2kφ (k = 1…n) with given amplitudes c_k (mm), the mean
  radius r0 solved; the ``cosine`` cam is the one-term series c_1 = w0. Arc length by adaptive
  Gauss–Kronrod (G7/K15) quadrature into a quintic Hermite table with a stated error bound;
- :class:`FourArcCam`: four circular arcs with G1 joins — radius R1 through the major axis, R2
  through the minor axis, the join at normal angle α from the major axis; a = r_m + w0, and R1, R2
  in closed form from inextensibility. Closed forms for ρ, s, ∫ρ dφ; the curvature jumps at the
  joins, so the curve has two smooth *pieces* (0: major arcs, 1: minor arcs).

Common interface: ``radius(φ, order, piece)`` → (order + 1, …) array ρ, ρ', ρ'', ρ''' (exact);
``arc_length(φ, piece)`` s(φ) = ∫0^φ √(ρ² + ρ'²) dφ for any φ;
``radius_integral(φ)`` ∫0^φ ρ dφ; ``phi_of_arc_length(s)`` (the inverse); ``perimeter()``,
``area()``, ``curvature(φ)``,
``contour(φ, offset)`` (the inward parallel curve: the cam), ``joins`` (polar angles in (0, π/2)
where the curvature jumps), ``piece_of(φ)``, ``grown(λ)`` (the same family at deformation λ·w0,
λ = 0 the circle r_m), ``bending(t, E)`` and ``describe()``. ``piece`` forces the formulas of one
smooth piece (their analytic continuation beyond it), which the root tracer needs on each side of a
join.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import optimize, special

# ---------------------------------------------------------------------------- Gauss–Kronrod G7/K15
# QUADPACK qk15 abscissae (positive half, descending) and weights; the 7-point Gauss rule uses
# the odd-indexed Kronrod nodes (1, 3, 5, 7). tests/test_cams.py checks the degrees of exactness.
_XGK = np.array([0.991455371120812639206854697526329, 0.949107912342758524526189684047851,
                 0.864864423359769072789712788640926, 0.741531185599394439863864773280788,
                 0.586087235467691130294144845693013, 0.405845151377397166906606412076961,
                 0.207784955007898467600689403773245, 0.0])
_WGK = np.array([0.022935322010529224963732008058970, 0.063092092629978553290700663189204,
                 0.104790010322250183839876322541518, 0.140653259715525918745189590510238,
                 0.169004726639267902826583426598550, 0.190350578064785409913256402421014,
                 0.204432940075298892414161999234649, 0.209482141084727828012999174891714])
_WG = np.array([0.129484966168869693270611432679082, 0.279705391489276667901467771423780,
                0.381830050505118944950369775488975, 0.417959183673469387755102040816327])
GK_NODES = np.concatenate([-_XGK[:-1], _XGK[::-1]])            # 15 nodes on [−1, 1], ascending
GK_WEIGHTS = np.concatenate([_WGK[:-1], _WGK[::-1]])
G7_WEIGHTS = np.zeros(15)
G7_WEIGHTS[[1, 3, 5, 7, 9, 11, 13]] = np.concatenate([_WG[:-1], _WG[::-1]])
EPS = np.finfo(float).eps


def gk15(f, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """K15 integrals of a vectorised f over the intervals [a, b] (arrays) and |K15 − G7| (their error
    estimate: the K15 error of a smooth integrand is far below it)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    c, h = 0.5 * (a + b), 0.5 * (b - a)
    y = f(c[..., None] + h[..., None] * GK_NODES)
    k = h * (y @ GK_WEIGHTS)
    g = h * (y @ G7_WEIGHTS)
    return k, np.abs(k - g)


def adaptive_gk(f, a: float, b: float, tol: float, max_panels: int = 1 << 14):
    """Adaptive G7/K15 quadrature of f on [a, b] (bisection of every panel whose |K15 − G7| exceeds
    its share tol·width/(b − a), or 50·eps·|K15| if larger: round-off).

    Returns (panel ends (m + 1,), panel integrals (m,), panel error estimates (m,)); the stated
    error bound of the total is the sum of the estimates.
    """
    todo = np.array([[a, b]], float)
    done_ab, done_k, done_e = [], [], []
    while len(todo):
        k, e = gk15(f, todo[:, 0], todo[:, 1])
        ok = e <= np.maximum(tol * (todo[:, 1] - todo[:, 0]) / (b - a), 50 * EPS * np.abs(k))
        done_ab.append(todo[ok]), done_k.append(k[ok]), done_e.append(e[ok])
        bad = todo[~ok]
        if sum(len(d) for d in done_k) + 2 * len(bad) > max_panels:
            raise RuntimeError(f"adaptive Gauss–Kronrod: more than {max_panels} panels for tol {tol:g}")
        mid = 0.5 * (bad[:, 0] + bad[:, 1])
        todo = np.concatenate([np.column_stack([bad[:, 0], mid]), np.column_stack([mid, bad[:, 1]])])
    ab = np.concatenate(done_ab)
    order = np.argsort(ab[:, 0])
    ab, k, e = ab[order], np.concatenate(done_k)[order], np.concatenate(done_e)[order]
    return np.append(ab[:, 0], ab[-1, 1]), k, e


# ---------------------------------------------------------------------------- quintic Hermite
def _hermite5(t, y0, y1, d0, d1, s0, s1):
    """Quintic Hermite on t ∈ [0, 1] from values y, first (d) and second (s) derivatives in t."""
    t2 = t * t
    t3 = t2 * t
    t4, t5 = t3 * t, t3 * t2
    return (y0 * (1 - 10 * t3 + 15 * t4 - 6 * t5) + y1 * (10 * t3 - 15 * t4 + 6 * t5)
            + d0 * (t - 6 * t3 + 8 * t4 - 3 * t5) + d1 * (-4 * t3 + 7 * t4 - 3 * t5)
            + s0 * (0.5 * t2 - 1.5 * t3 + 1.5 * t4 - 0.5 * t5) + s1 * (0.5 * t3 - t4 + 0.5 * t5))


def _fold(phi: np.ndarray):
    """φ = n·π + σ·ψ with ψ ∈ [0, π/2], σ = ±1: returns (ψ, σ, n)."""
    phi = np.asarray(phi, dtype=float)
    n = np.round(phi / np.pi)
    r = phi - n * np.pi
    return np.abs(r), np.where(r < 0, -1.0, 1.0), n


class NeutralCurve:
    """Generic methods of a neutral curve (see the module docstring); subclasses give ``radius``,
    ``arc_length``, ``radius_integral``, ``perimeter``, ``area``, ``grown`` and ``r_m``."""

    shape = "curve"
    joins: tuple[float, ...] = ()

    # ------------------------------------------------------------ pieces
    def piece_of(self, phi: np.ndarray) -> np.ndarray:
        """Index of the smooth piece each φ lies on (0 for a smooth curve)."""
        return np.zeros(np.shape(phi), dtype=int)

    @property
    def major_radius(self) -> float:
        return float(self.radius(np.array(0.0))[0])

    @property
    def minor_radius(self) -> float:
        return float(self.radius(np.array(math.pi / 2))[0])

    # ------------------------------------------------------------ geometry
    def speed(self, phi: np.ndarray, piece: int | None = None) -> np.ndarray:
        """ds/dφ = √(ρ² + ρ'²) (mm/rad)."""
        r, rd = self.radius(phi, 1, piece)
        return np.sqrt(r * r + rd * rd)

    def curvature(self, phi: np.ndarray, piece: int | None = None) -> np.ndarray:
        """Curvature κ = (ρ² + 2ρ'² − ρρ'')/(ρ² + ρ'²)^{3/2} (1/mm), > 0 on a convex curve."""
        r, r1, r2 = self.radius(phi, 2, piece)
        return (r * r + 2 * r1 * r1 - r * r2) / (r * r + r1 * r1) ** 1.5

    def phi_of_arc_length(self, s: np.ndarray, tol: float = 1e-14) -> np.ndarray:
        """The polar angle φ with s(φ) = s (rad), any s (mm): safeguarded Newton (ds/dφ = √(ρ² + ρ'²)),
        kept inside the bracket [−π/2, π/2] of the folded target by bisection, to |Δφ| < tol."""
        s = np.asarray(s, dtype=float)
        half = 0.5 * self.perimeter()
        n = np.round(s / half)
        target = s - n * half                                    # in [−P/4, P/4] → φ in [−π/2, π/2]
        lo = np.full(s.shape, -math.pi / 2)
        hi = np.full(s.shape, math.pi / 2)
        x = np.clip(target / self.r_m, lo, hi)
        for _ in range(100):
            g = self.arc_length(x) - target
            lo = np.where(g < 0, x, lo)
            hi = np.where(g > 0, x, hi)
            xn = x - g / self.speed(x)
            xn = np.where((xn > lo) & (xn < hi), xn, 0.5 * (lo + hi))
            dx = xn - x
            x = xn
            if np.max(np.abs(dx), initial=0.0) < tol:
                break
        else:
            raise RuntimeError(f"phi_of_arc_length did not converge (last step {np.max(np.abs(dx)):.3g} rad)")
        return x + n * np.pi

    def contour(self, phi: np.ndarray, offset: float = 0.0) -> np.ndarray:
        """Points of the parallel curve at inward distance ``offset`` (frame S, mm), (..., 2) as (X, Y)."""
        phi = np.asarray(phi, dtype=float)
        r, rd = self.radius(phi, 1)
        er = np.stack([np.sin(phi), np.cos(phi)], -1)
        et = np.stack([np.cos(phi), -np.sin(phi)], -1)
        pt = r[..., None] * er
        tan = rd[..., None] * er + r[..., None] * et
        nrm = np.stack([-tan[..., 1], tan[..., 0]], -1)  # tangent turned +90°: outward
        nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
        return pt - offset * nrm

    def is_point_symmetric(self, offset: float = 0.0, n: int = 256, rel_tol: float = 1e-12) -> bool:
        """True when the parallel curve at ``offset`` satisfies c(φ + π) = −c(φ) at n polar angles
        in [0, π), to ``rel_tol`` of its radius (a two-lobe cam turned by half a turn is itself)."""
        phi = np.linspace(0.0, np.pi, n, endpoint=False)
        a, b = self.contour(phi, offset), self.contour(phi + np.pi, offset)
        return float(np.abs(a + b).max()) <= rel_tol * float(np.abs(a).max())

    def _quarter_samples(self, n: int = 4097) -> tuple[np.ndarray, np.ndarray]:
        """Polar angles on [0, π/2] (the joins included) and each one's piece."""
        phi = np.unique(np.concatenate([np.linspace(0.0, math.pi / 2, n), self.joins]))
        piece = self.piece_of(phi)
        return phi, piece

    def _sampled(self, fun, n: int = 4097) -> tuple[np.ndarray, np.ndarray]:
        """fun(φ, piece) on the quarter samples, evaluated on both sides of every join."""
        phi, piece = self._quarter_samples(n)
        vals = [fun(phi[piece == k], k) for k in np.unique(piece)]
        phis = [phi[piece == k] for k in np.unique(piece)]
        for j, pj in enumerate(self.joins):   # the other side's limit at each join
            vals.append(fun(np.array([pj]), j + 1))
            phis.append(np.array([pj]))
        return np.concatenate(phis), np.concatenate(vals)

    def curvature_range(self, n: int = 4097) -> tuple[float, float]:
        """(min, max) curvature over the curve (1/mm), from 4097 samples per quarter, the joins'
        one-sided limits included, each extreme polished by a parabola through its neighbours."""
        phi, k = self._sampled(lambda p, piece: self.curvature(p, piece), n)
        return float(k.min()), float(k.max())

    def min_curvature_radius(self) -> float:
        return 1.0 / self.curvature_range()[1]

    def max_radius_slope(self, n: int = 4097) -> float:
        """max ρ'(φ) over the open quarter (0, π/2) (mm/rad); < 0 for a two-lobe curve whose maxima
        lie on the major axis."""
        phi = np.linspace(0.0, math.pi / 2, n)[1:-1]
        return float(self.radius(phi, 1)[1].max())

    def bending(self, t: float, E: float) -> dict:
        """Peak rim bending of a flexspline of wall t (mm) and modulus E (MPa) following the curve:
        strain (t/2)·max|κ − 1/r_m|, stress E·strain (MPa), where, and the largest curvature jump."""
        phi, k = self._sampled(lambda p, piece: self.curvature(p, piece))
        dk = np.abs(k - 1.0 / self.r_m)
        i = int(np.argmax(dk >= dk.max() * (1 - 1e-12)))     # the first of equal maxima (arcs)
        jump = 0.0
        for j, pj in enumerate(self.joins):
            jump = max(jump, abs(float(self.curvature(np.array([pj]), j)[0]
                                       - self.curvature(np.array([pj]), j + 1)[0])))
        strain = 0.5 * t * float(dk[i])
        return {"dkappa_per_mm": float(dk[i]), "at_phi_deg": math.degrees(float(phi[i])),
                "strain": strain, "stress_mpa": E * strain, "curvature_jump_per_mm": jump}

    def describe(self) -> dict:
        kmin, kmax = self.curvature_range()
        return {"shape": self.shape, "r_m": self.r_m, "major_radius": self.major_radius,
                "minor_radius": self.minor_radius, "perimeter_rel_error": self.perimeter()
                / (2 * math.pi * self.r_m) - 1.0, "curvature_min_per_mm": kmin, "curvature_max_per_mm": kmax,
                "joins_deg": [math.degrees(j) for j in self.joins], **self.parameters()}

    def parameters(self) -> dict:
        return {}


# ---------------------------------------------------------------------------- ellipse
@dataclass(frozen=True)
class Ellipse(NeutralCurve):
    """Neutral ellipse with semi-axes a (major, on Y) and b; r_m the undeformed radius (mm)."""

    a: float
    b: float
    r_m: float
    shape = "ellipse"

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

    def grown(self, lam: float) -> "Ellipse":
        """The inextensible ellipse with a_λ = r_m + λ(a − r_m); λ = 0: the circle r_m."""
        a_l = self.r_m + lam * (self.a - self.r_m)
        if a_l <= self.r_m * (1 + 1e-14):
            return Ellipse(self.r_m, self.r_m, self.r_m)
        return Ellipse.inextensible(self.r_m, a_l)

    @property
    def eps2(self) -> float:
        """Second eccentricity squared ε² = a²/b² − 1."""
        return (self.a / self.b) ** 2 - 1.0

    def perimeter(self) -> float:
        if self.a == self.b:
            return 2 * math.pi * self.a
        return 4.0 * self.a * special.ellipe(1.0 - (self.b / self.a) ** 2)

    def area(self) -> float:
        return math.pi * self.a * self.b

    def radius(self, phi: np.ndarray, order: int = 0, piece: int | None = None) -> np.ndarray:
        """r(φ) = a / sqrt(1 + ε² sin² φ) and its φ-derivatives up to ``order`` (≤ 3).

        Returns an array of shape (order + 1, *φ.shape): r, ṙ, r̈, r⃛. (``piece`` is ignored: smooth.)
        """
        phi = np.asarray(phi, dtype=float)
        e2, a = self.eps2, self.a
        s2 = np.sin(2 * phi)
        g = 1.0 + e2 * np.sin(phi) ** 2
        out = np.empty((order + 1,) + phi.shape)
        gm05 = 1.0 / np.sqrt(g)            # the powers g^(−k−1/2) as products: no pow() per point
        out[0] = a * gm05
        if order >= 1:
            gi = gm05 * gm05
            g1, gm15 = e2 * s2, gm05 * gi
            out[1] = -0.5 * a * gm15 * g1
        if order >= 2:
            g2, gm25 = 2 * e2 * np.cos(2 * phi), gm15 * gi
            out[2] = 0.75 * a * gm25 * g1**2 - 0.5 * a * gm15 * g2
        if order >= 3:
            g3 = -4 * e2 * s2
            out[3] = -1.875 * a * gm25 * gi * g1**3 + 2.25 * a * gm25 * g1 * g2 - 0.5 * a * gm15 * g3
        return out

    def arc_length(self, phi: np.ndarray, piece: int | None = None) -> np.ndarray:
        """s(φ) = ∫0^φ sqrt(r² + ṙ²) dφ = b·E(τ, −ε²), τ = atan2(a sin φ, b cos φ), continuous for
        |φ| < π; beyond, s(φ + nπ) = s(φ) + n·P/2."""
        phi = np.asarray(phi, dtype=float)
        if phi.size and not (np.abs(phi) < np.pi).all():
            n = np.round(phi / np.pi)
            return self.arc_length(phi - n * np.pi) + n * (0.5 * self.perimeter())
        tau = np.arctan2(self.a * np.sin(phi), self.b * np.cos(phi))
        return self.b * special.ellipeinc(tau, -self.eps2)

    def radius_integral(self, phi: np.ndarray) -> np.ndarray:
        """∫0^φ r dφ = a·F(φ, −ε²)."""
        return self.a * special.ellipkinc(np.asarray(phi, dtype=float), -self.eps2)

    def min_curvature_radius(self) -> float:
        """b²/a, at the major axis (mm)."""
        return self.b**2 / self.a

    @property
    def major_radius(self) -> float:
        return self.a

    @property
    def minor_radius(self) -> float:
        return self.b

    def parameters(self) -> dict:
        return {"a": self.a, "b": self.b, "eps2": self.eps2}


# ---------------------------------------------------------------------------- Fourier (and cosine)
ARC_TOL = 1e-15  # relative to r_m: target of the Gauss–Kronrod arc-length table (mm per mm)


@dataclass(frozen=True)
class FourierCam(NeutralCurve):
    """ρ(φ) = r0 + Σ_k c_k cos 2kφ, k = 1…n (mm); ``shape`` "fourier" or "cosine" (n = 1)."""

    r0: float
    amplitudes: tuple[float, ...]
    r_m: float
    kind: str = "fourier"

    @property
    def shape(self) -> str:  # type: ignore[override]
        return self.kind

    @classmethod
    def inextensible(cls, r_m: float, amplitudes, kind: str = "fourier") -> "FourierCam":
        """The series with the given amplitudes (mm) whose perimeter equals 2π·r_m: r0 by Brent's method
        on the perimeter (adaptive Gauss–Kronrod, 1e-15·r_m), to 1e-15 relative."""
        c = tuple(float(x) for x in amplitudes)
        if not any(c):
            return cls(r_m, c, r_m, kind)
        k = np.arange(1, len(c) + 1)
        spread = float(np.sum((1 + 2 * k) * np.abs(c)))

        def g(r0):
            return cls(r0, c, r_m, kind).quarter_length(1e-15 * r_m) * 4 - 2 * math.pi * r_m

        lo = max(r_m - 2 * spread, 1e-6 * r_m)
        r0 = optimize.brentq(g, lo, r_m, xtol=1e-15 * r_m, rtol=4 * EPS, maxiter=200)
        return cls(r0, c, r_m, kind)

    def grown(self, lam: float) -> "FourierCam":
        """The series with amplitudes λ·c_k, r0 re-solved; λ = 0: the circle r_m."""
        if lam <= 0:
            return FourierCam(self.r_m, tuple(0.0 for _ in self.amplitudes), self.r_m, self.kind)
        return FourierCam.inextensible(self.r_m, [lam * c for c in self.amplitudes], self.kind)

    @cached_property
    def _k(self) -> np.ndarray:
        return 2.0 * np.arange(1, len(self.amplitudes) + 1)

    def radius(self, phi: np.ndarray, order: int = 0, piece: int | None = None) -> np.ndarray:
        """ρ and its φ-derivatives up to ``order`` (≤ 3), shape (order + 1, *φ.shape)."""
        phi = np.asarray(phi, dtype=float)
        c = np.asarray(self.amplitudes)
        if not len(c):
            z = np.zeros_like(phi)
            return np.stack([z + self.r0] + [z] * order)
        w = self._k
        arg = phi[..., None] * w
        cs, sn = np.cos(arg), np.sin(arg)
        out = [self.r0 + cs @ c]
        if order >= 1:
            out.append(-(sn @ (w * c)))
        if order >= 2:
            out.append(-(cs @ (w**2 * c)))
        if order >= 3:
            out.append(sn @ (w**3 * c))
        return np.stack(out)

    def radius_integral(self, phi: np.ndarray) -> np.ndarray:
        """∫0^φ ρ dφ = r0·φ + Σ c_k sin(2kφ)/(2k) (closed form)."""
        phi = np.asarray(phi, dtype=float)
        c = np.asarray(self.amplitudes)
        if not len(c):
            return self.r0 * phi
        return self.r0 * phi + np.sin(phi[..., None] * self._k) @ (c / self._k)

    def area(self) -> float:
        """½∫0^{2π} ρ² dφ = π·r0² + (π/2)·Σ c_k² (closed form)."""
        return math.pi * self.r0**2 + 0.5 * math.pi * float(np.sum(np.square(self.amplitudes)))

    def quarter_length(self, tol: float) -> float:
        """s(π/2) by adaptive Gauss–Kronrod to the error estimate ``tol`` (mm)."""
        _, k, _ = adaptive_gk(self.speed, 0.0, math.pi / 2, tol)
        return float(np.sum(k))

    @cached_property
    def _table(self) -> dict:
        """Arc-length table on [0, π/2]: panel ends φ_i, s_i, s'_i = √(ρ² + ρ'²), s''_i, and the error.

        Panels from adaptive G7/K15 (|K15 − G7| ≤ ARC_TOL·r_m in total); a panel is halved again
        until the quintic Hermite interpolant of s matches K15 at its midpoint — where the h⁶ error
        term of the interpolant peaks — to ARC_TOL·r_m. Error bound (mm): the sum of the K15
        estimates plus the largest midpoint misfit.
        """
        tol = ARC_TOL * self.r_m
        ends, k, e = adaptive_gk(self.speed, 0.0, math.pi / 2, tol)
        for _ in range(30):
            s = np.concatenate([[0.0], np.cumsum(k)])
            r, r1, r2 = self.radius(ends, 2)
            g = np.sqrt(r * r + r1 * r1)
            g1 = (r * r1 + r1 * r2) / g
            h = np.diff(ends)
            mid = ends[:-1] + 0.5 * h
            k_half, _ = gk15(self.speed, ends[:-1], mid)
            herm = _hermite5(0.5, s[:-1], s[1:], g[:-1] * h, g[1:] * h, g1[:-1] * h * h, g1[1:] * h * h)
            mis = np.abs(s[:-1] + k_half - herm)
            bad = mis > tol
            if not bad.any():
                break
            new = np.sort(np.concatenate([ends, mid[bad]]))
            k, e = gk15(self.speed, new[:-1], new[1:])
            ends = new
        else:
            raise RuntimeError("arc-length table did not reach its tolerance")
        return {"phi": ends, "s": s, "g": g, "g1": g1, "error_mm": float(np.sum(e) + mis.max()),
                "panels": len(h)}

    @property
    def arc_length_error(self) -> float:
        """Stated error bound of :meth:`arc_length` on a quarter (mm)."""
        return self._table["error_mm"]

    def _quarter_s(self, psi: np.ndarray) -> np.ndarray:
        t = self._table
        ph = t["phi"]
        i = np.clip(np.searchsorted(ph, psi, side="right") - 1, 0, len(ph) - 2)
        h = ph[i + 1] - ph[i]
        u = (psi - ph[i]) / h
        return _hermite5(u, t["s"][i], t["s"][i + 1], t["g"][i] * h, t["g"][i + 1] * h,
                         t["g1"][i] * h * h, t["g1"][i + 1] * h * h)

    def arc_length(self, phi: np.ndarray, piece: int | None = None) -> np.ndarray:
        """s(φ) for any φ (mm): the quarter table folded by the symmetries of the curve."""
        if not any(self.amplitudes):
            return self.r0 * np.asarray(phi, dtype=float)
        psi, sg, n = _fold(phi)
        return sg * self._quarter_s(psi) + n * (0.5 * self.perimeter())

    def perimeter(self) -> float:
        if not any(self.amplitudes):
            return 2 * math.pi * self.r0
        return 4.0 * float(self._table["s"][-1])

    def parameters(self) -> dict:
        return {"r0": self.r0, "amplitudes_mm": list(self.amplitudes),
                "arc_length_error_mm": self.arc_length_error if any(self.amplitudes) else 0.0}


# ---------------------------------------------------------------------------- four arcs
@dataclass(frozen=True)
class FourArcCam(NeutralCurve):
    """Four circular arcs, G1-joined: R1 through the major axis (centre (0, a − R1)), R2 through the
    minor axis (centre (∓(R2 − b), 0)); the joins at normal angle α from the major axis (mm, rad)."""

    a: float
    alpha: float
    r_m: float
    shape = "four_arc"

    @classmethod
    def inextensible(cls, r_m: float, a: float, alpha: float) -> "FourArcCam":
        """Validated construction (both radii positive, R1 < a: the major axis is the longest)."""
        cam = cls(a, alpha, r_m)
        if not 0 < alpha < math.pi / 2:
            raise ValueError(f"join angle must lie in (0°, 90°), got {math.degrees(alpha):.4g}°")
        if not 0 < cam.R1 < a:
            raise ValueError(f"no four-arc cam with a = {a:.6g} mm, join angle {math.degrees(alpha):.4g}°: "
                             f"inextensibility gives R1 = {cam.R1:.6g} mm (needs 0 < R1 < a)")
        return cam

    def grown(self, lam: float) -> "FourArcCam":
        """a_λ = r_m + λ(a − r_m), the same join angle; λ = 0: the circle r_m (R1 = R2 = r_m)."""
        return FourArcCam(self.r_m + max(lam, 0.0) * (self.a - self.r_m), self.alpha, self.r_m)

    # ------------------------------------------------------------ construction (closed forms)
    @cached_property
    def R1(self) -> float:
        """Major-arc radius: R1·α + R2·(π/2 − α) = π·r_m/2 with R2 = R1 + (a − R1)/cos α (linear in R1)."""
        al, q = self.alpha, math.pi / 2 - self.alpha
        c = math.cos(al)
        return (math.pi * self.r_m / 2 - self.a * q / c) / (al + q * (1 - 1 / c))

    @cached_property
    def R2(self) -> float:
        return self.R1 + (self.a - self.R1) / math.cos(self.alpha)

    @cached_property
    def d2(self) -> float:
        """Distance of the minor arcs' centres from the WG centre (on X)."""
        return (self.R2 - self.R1) * math.sin(self.alpha)

    @property
    def b(self) -> float:
        return self.R2 - self.d2

    @cached_property
    def join_point(self) -> tuple[float, float]:
        """The join in the first quadrant (X, Y), mm."""
        return (self.R1 * math.sin(self.alpha), self.a - self.R1 + self.R1 * math.cos(self.alpha))

    @cached_property
    def joins(self) -> tuple[float, ...]:  # type: ignore[override]
        x, y = self.join_point
        return (math.atan2(x, y),)

    def piece_of(self, phi: np.ndarray) -> np.ndarray:
        psi, _, _ = _fold(phi)
        return np.where(psi <= self.joins[0], 0, 1)

    def _circle(self, piece: int) -> tuple[float, float, float]:
        """(R, d, φc) of a piece's circle: centre at distance d, polar angle φc."""
        if piece == 0:
            return self.R1, self.a - self.R1, 0.0
        return self.R2, self.d2, -math.pi / 2

    # ------------------------------------------------------------ evaluation
    def _arc(self, psi: np.ndarray, k: int, order: int) -> list[np.ndarray]:
        """ρ and its derivatives (up to ``order``) on piece k's circle at ψ: ρ = p + q with
        p = d cos(ψ − φc), q = √(R² − d² sin²(ψ − φc)); q·q' = p·p', q·q'' + q'² = p'² − p² and
        q·q⁽³⁾ + 3q'·q'' = −4p·p' (p'' = −p)."""
        R, d, phc = self._circle(k)
        x = psi - phc
        cx, sx = np.cos(x), np.sin(x)
        p, p1 = d * cx, -d * sx
        q = np.sqrt(R * R - (d * sx) ** 2)
        vals = [p + q]
        if order >= 1:
            q1 = p * p1 / q
            vals.append(p1 + q1)
        if order >= 2:
            q2 = (p1 * p1 - p * p - q1 * q1) / q
            vals.append(-p + q2)
        if order >= 3:
            q3 = (-4 * p * p1 - 3 * q1 * q2) / q
            vals.append(-p1 + q3)
        return vals

    def radius(self, phi: np.ndarray, order: int = 0, piece: int | None = None) -> np.ndarray:
        """ρ and derivatives (up to 3) of the ray–circle intersection (:meth:`_arc`), evaluated at
        the fold ψ = |φ − nπ| of φ (odd derivatives change sign with φ − nπ); ``piece`` forces one
        circle's formulas."""
        psi, sg, _ = _fold(phi)
        if piece is not None:
            out = np.stack(self._arc(psi, piece, order))
        else:
            on0 = psi <= self.joins[0]
            out = np.where(on0, np.stack(self._arc(psi, 0, order)), np.stack(self._arc(psi, 1, order)))
        out[1::2] *= sg
        return out

    def _theta(self, psi: np.ndarray, k: int) -> np.ndarray:
        """Normal angle (from +Y towards +X) on piece k's circle of the curve point at polar angle ψ:
        θ = ψ + asin((d/R)·sin(ψ − φc)), since P − C = q·e(ψ) + d·sin(ψ − φc)·e⊥(ψ)."""
        R, d, phc = self._circle(k)
        return psi + np.arcsin((d / R) * np.sin(psi - phc))

    def arc_length(self, phi: np.ndarray, piece: int | None = None) -> np.ndarray:
        """s(φ) in closed form: R1·θ on the major arc, R1·α + R2·(θ − α) on the minor arc (θ the
        normal angle of the point), folded by the symmetries; ``piece`` forces one arc's formula."""
        psi, sg, n = _fold(phi)
        if piece is None or piece == 0:
            s0 = self.R1 * self._theta(psi, 0)
        if piece is None or piece == 1:
            s1 = self.R1 * self.alpha + self.R2 * (self._theta(psi, 1) - self.alpha)
        if piece is None:
            s = np.where(psi <= self.joins[0], s0, s1)
        else:
            s = s0 if piece == 0 else s1
        return sg * s + n * (math.pi * self.r_m)

    def _prim(self, x, k: int):
        """Antiderivative of ρ on piece k's circle: d·sin(x − φc) + R·E(x − φc | d²/R²)."""
        R, d, phc = self._circle(k)
        y = x - phc
        return d * np.sin(y) + R * special.ellipeinc(y, (d / R) ** 2)

    @cached_property
    def _prim_consts(self) -> tuple[float, float, float, float]:
        """(primitive at 0 on the major arc, ∫0^φj ρ, primitive at φj on the minor arc, ∫0^{π/2} ρ)."""
        pj = self.joins[0]
        p00 = float(self._prim(0.0, 0))
        i_join = float(self._prim(pj, 0)) - p00
        p1j = float(self._prim(pj, 1))
        return p00, i_join, p1j, i_join + float(self._prim(math.pi / 2, 1)) - p1j

    def radius_integral(self, phi: np.ndarray) -> np.ndarray:
        """∫0^φ ρ dφ in closed form: ∫(p + q) dψ = d·sin ψ + R·E(ψ | d²/R²) on each arc."""
        psi, sg, n = _fold(phi)
        p00, i_join, p1j, quarter = self._prim_consts
        on0 = psi <= self.joins[0]
        val = np.empty(psi.shape)
        val[on0] = self._prim(psi[on0], 0) - p00
        val[~on0] = i_join + self._prim(psi[~on0], 1) - p1j
        return sg * val + n * (2 * quarter)

    def perimeter(self) -> float:
        return 4 * (self.R1 * self.alpha + self.R2 * (math.pi / 2 - self.alpha))

    def area(self) -> float:
        """Rectangle through the four joins plus the four circular segments (closed form)."""
        x, y = self.join_point
        t1, t2 = 2 * self.alpha, math.pi - 2 * self.alpha
        return 4 * x * y + self.R1**2 * (t1 - math.sin(t1)) + self.R2**2 * (t2 - math.sin(t2))

    def curvature_range(self, n: int = 4097) -> tuple[float, float]:
        return 1.0 / self.R2, 1.0 / self.R1

    def min_curvature_radius(self) -> float:
        return self.R1

    @property
    def major_radius(self) -> float:
        return self.a

    @property
    def minor_radius(self) -> float:
        return self.b

    def parameters(self) -> dict:
        return {"a": self.a, "b": self.b, "join_normal_deg": math.degrees(self.alpha), "R1": self.R1,
                "R2": self.R2, "join_polar_deg": math.degrees(self.joins[0])}


# ---------------------------------------------------------------------------- from a case
def from_case(case) -> NeutralCurve:
    """The case's neutral curve ([cam] section; major-axis deformation w0 = w0*·m)."""
    cam = getattr(case, "cam", None)
    shape = cam.shape if cam is not None else "ellipse"
    r_m, w0 = case.r_m, case.gear.w0_star * case.gear.m
    if shape == "ellipse":
        return Ellipse.inextensible(r_m, case.a)
    if shape == "cosine":
        return FourierCam.inextensible(r_m, [w0], "cosine")
    if shape == "fourier":
        return FourierCam.inextensible(r_m, [w0 * c for c in cam.fourier], "fourier")
    if shape == "four_arc":
        return FourArcCam.inextensible(r_m, case.a, math.radians(cam.join_deg))
    raise ValueError(f"unknown cam shape {shape!r}")
