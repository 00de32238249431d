"""No-load backlash as a function of one angle, over the engagement sector only.

Under the precise kinematics the pose of FS tooth k relative to the CS tooth space it faces
depends on the tooth's polar angle φ1 alone (``conjugate.backlash.cycle``: γ0 = φ1 − φ2 and
φ2 = (zf/zc)·φ − 2πk/zc with φ = s(φ1)/r_m, so γ0 modulo one CS pitch is a function of φ1).
The tooth × WG-angle map of the backlash stage is therefore the samples of one function

    g(φ1) = gap between the FS tooth posed by Kinematics(φ1) and CS tooth space 0,

taken at the undeformed angles φ = (zc/zf)·φ2 + 2πk/zf of its grid; by the cam's symmetry
φ1 ∈ [0°, 90°] covers the whole cycle (the stage checks the four quarters agree). Near the
minor axis the tooth also faces the next CS tooth (its tip is half a CS pitch off the space
axis at φ1 = 90°), so the gap there is the smaller of the gaps to spaces 0 and +1: the pose
relative to space j is (β − 2πj/zc, R(−2πj/zc)·p).

- :func:`lattice_step_deg`: the spacing of the stage's samples in φ, gcd(zc, n)·360°/(zf·n) for
  n = 360°/step WG angles, each φ met gcd(zc, n) times: statistics over a uniform φ grid with
  that spacing equal the stage's.
- :func:`engaged_backlash`: g at those φ whose φ1 lies in the conjugate zones (one side of one
  major axis, the stage's engagement rule).
- :func:`continuous_min`: the minimum of g over a φ1 interval, sampled then refined at every
  sampled local minimum near the lowest one (vectorised grid zooming to 1e-9 rad), so that
  interference between samples is found, not only at them.

Lengths mm (returned gaps in µm where named ``_um``), angles as named.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from conjugate.geometry.curves import Arc, Line
from conjugate.geometry.distance import Chain, chain_gap
from conjugate.motion.kinematics import Kinematics
from conjugate.zoom import zoom


@dataclass(frozen=True)
class SectorGap:
    """The gap function g(φ1) of one design: FS chain (S1), CS chain (S2), precise kinematics."""

    fs: Chain
    cs: Chain
    kin: Kinematics

    def __post_init__(self):
        if self.kin.method != "precise":
            raise ValueError("the sector gap is a function of φ1 under the precise kinematics only")

    def pose(self, phi1: np.ndarray):
        """(β, p) of the tooth at φ1 (rad) relative to CS tooth space 0."""
        return self.kin.pose(np.asarray(phi1, dtype=float))

    def gap(self, phi1: np.ndarray) -> np.ndarray:
        """g(φ1) (mm) for an array of φ1 (rad), the CS chain in the frame of space 0."""
        phi1 = np.atleast_1d(np.asarray(phi1, dtype=float))
        b, p = self.pose(phi1.ravel())
        return chain_gap(self.fs, self.cs, b, p).gap.reshape(phi1.shape)


def rotated_piece(pc, th: float):
    """A piece turned about the origin by th from +Y towards +X (the CS's space-to-space turn)."""
    c, s = math.cos(th), math.sin(th)

    def rot(x):
        return (c * x[0] + s * x[1], -s * x[0] + c * x[1])
    if isinstance(pc, Arc):
        return Arc(rot(pc.center), pc.radius, pc.theta0 - th, pc.theta1 - th)
    return Line(rot(pc.p0), rot(pc.p1))


def two_space_pieces(pieces: tuple, zc: int) -> tuple:
    """The CS tooth-space chain of space 0 followed by space +1 (S2 angles −π/zc … 3π/zc): the
    boundary an FS tooth meets for 0 ≤ φ1 ≤ 90°, including the CS tooth it faces at the minor axis."""
    return tuple(pieces) + tuple(rotated_piece(p, 2 * math.pi / zc) for p in pieces)


def lattice_step_deg(zf: int, zc: int, step_deg: float) -> float:
    """Spacing (deg) of the undeformed angles φ met by the stage's tooth × WG-angle grid."""
    n = int(round(360.0 / step_deg))
    return math.gcd(zc, n) * 360.0 / (zf * n)


def engaged_phi1(kin: Kinematics, zones_phi1_deg, spacing_deg: float) -> np.ndarray:
    """φ1 (rad) of the uniform φ grid (multiples of ``spacing_deg``) whose φ1 lies in a zone."""
    ell = kin.ellipse
    out = []
    for lo, hi in zones_phi1_deg:
        f_lo, f_hi = (float(ell.arc_length(np.radians(v)) / ell.r_m) for v in (lo, hi))
        i = np.arange(math.floor(math.degrees(f_lo) / spacing_deg) - 1,
                      math.ceil(math.degrees(f_hi) / spacing_deg) + 2)
        phi1 = ell.phi_of_arc_length(ell.r_m * np.radians(i * spacing_deg))
        d = np.degrees(phi1)
        out.append(phi1[(d >= lo) & (d <= hi)])
    return np.unique(np.concatenate(out)) if out else np.zeros(0)


def engaged_backlash(sg: SectorGap, zones_phi1_deg, spacing_deg: float) -> np.ndarray:
    """Backlash (µm) of the engaged samples (space 0, as the backlash stage)."""
    phi1 = engaged_phi1(sg.kin, zones_phi1_deg, spacing_deg)
    if len(phi1) == 0:
        return np.zeros(0)
    return sg.gap(phi1) * 1e3


def _zoom_min(fun, lo: np.ndarray, hi: np.ndarray, tol: float, n: int = 33, maxlev: int = 60):
    """Vectorised minimisation on brackets [lo, hi] by grid zooming (:func:`conjugate.zoom.zoom`);
    ``fun`` takes a flat array of x."""
    return zoom(lambda xs: fun(xs.ravel()).reshape(xs.shape), lo, hi, tol, n, maxlev, "min")


@dataclass(frozen=True)
class GapMin:
    """Minimum of g over an interval: value (µm), where (φ1 deg), samples taken (count)."""

    min_um: float
    phi1_deg: float
    n_poses: int


def continuous_min(sg: SectorGap, lo_deg: float, hi_deg: float, step_deg: float,
                   band_um: float = 0.02, max_lanes: int = 12, tol_rad: float = 1e-9) -> GapMin:
    """Minimum of g(φ1) over [lo, hi] (deg): samples every ``step_deg``, then every sampled local
    minimum within ``band_um`` of the lowest (at most ``max_lanes``, lowest first) refined on its
    two neighbouring cells."""
    n = max(3, int(math.ceil((hi_deg - lo_deg) / step_deg)) + 1)
    x = np.radians(np.linspace(lo_deg, hi_deg, n))
    g = sg.gap(x) * 1e3
    left = np.concatenate([[np.inf], g[:-1]])
    right = np.concatenate([g[1:], [np.inf]])
    loc = np.nonzero((g <= left) & (g <= right) & (g <= g.min() + band_um))[0]
    loc = loc[np.argsort(g[loc])][:max_lanes]
    lo = x[np.maximum(loc - 1, 0)]
    hi = x[np.minimum(loc + 1, n - 1)]
    count = [n]

    def fun(xx):
        count[0] += xx.size
        return sg.gap(xx) * 1e3

    xb, fb = _zoom_min(fun, lo, hi, tol_rad)
    k = int(np.argmin(fb))
    if fb[k] <= g[loc[k]]:
        return GapMin(float(fb[k]), float(np.degrees(xb[k])), count[0])
    i = int(np.argmin(g))
    return GapMin(float(g[i]), float(np.degrees(x[i])), count[0])


@dataclass(frozen=True)
class QuarterCheck:
    """Minimum gap over a quarter cycle and the tip clearance near the minor axis (µm, φ1 deg)."""

    min_um: float
    min_phi1_deg: float
    tip_clearance_um: float
    tip_clearance_phi1_deg: float
    n_poses: int


def quarter_check(near: SectorGap, far: SectorGap, step_deg: float, split_deg: float = 60.0,
                  minor_window_deg: float = 10.0, band_um: float = 0.02, max_lanes: int = 4,
                  tol_rad: float = 1e-7) -> QuarterCheck:
    """:func:`continuous_min` over φ1 ∈ [0°, 90°] (g of ``near`` below ``split_deg``, of ``far`` —
    the chain of two CS spaces — above it) and over the last ``minor_window_deg`` before the minor
    axis (the tip clearance), with all refinements in one vectorised zoom per chain."""
    xa = np.radians(np.linspace(0.0, split_deg, max(3, int(math.ceil(split_deg / step_deg)) + 1)))
    xb = np.radians(np.linspace(split_deg, 90.0, max(3, int(math.ceil((90.0 - split_deg) / step_deg)) + 1)))
    ga, gb = near.gap(xa) * 1e3, far.gap(xb) * 1e3
    g0 = min(ga.min(), gb.min())

    def lanes(x, g, band, cap, mask=None):
        left = np.concatenate([[np.inf], g[:-1]])
        right = np.concatenate([g[1:], [np.inf]])
        ok = (g <= left) & (g <= right)
        if mask is not None:
            ok &= mask
            band_ref = g[mask].min()
        else:
            band_ref = g0
        loc = np.nonzero(ok & (g <= band_ref + band))[0]
        loc = loc[np.argsort(g[loc])][:cap]
        return x[np.maximum(loc - 1, 0)], x[np.minimum(loc + 1, len(x) - 1)], g[loc]

    la = lanes(xa, ga, band_um, max_lanes)
    lb = lanes(xb, gb, band_um, max_lanes)
    tip_mask = xb >= np.radians(90.0 - minor_window_deg)
    # the tip clearance: its own lowest sampled minimum in the window (a window end is a minimum too)
    gt = np.where(tip_mask, gb, np.inf)
    it = int(np.argmin(gt))
    w0 = np.radians(90.0 - minor_window_deg)
    lo_b = np.concatenate([lb[0], [max(xb[max(it - 1, 0)], w0)]])
    hi_b = np.concatenate([lb[1], [xb[min(it + 1, len(xb) - 1)]]])
    count = [len(xa) + len(xb)]

    def zoom(sg, lo, hi):
        if len(lo) == 0:
            return np.zeros(0), np.zeros(0)

        def fun(xx):
            count[0] += xx.size
            return sg.gap(xx) * 1e3
        return _zoom_min(fun, lo, hi, tol_rad)

    xza, gza = zoom(near, la[0], la[1])
    xzb, gzb = zoom(far, lo_b, hi_b)
    cand_x = np.concatenate([xa, xb, xza, xzb])
    cand_g = np.concatenate([ga, gb, gza, gzb])
    k = int(np.argmin(cand_g))
    # tip clearance: min over the window's samples and its refined lane
    wt = np.concatenate([np.where(tip_mask, gb, np.inf), gzb[-1:]])
    wx = np.concatenate([xb, xzb[-1:]])
    kt = int(np.argmin(wt))
    return QuarterCheck(float(cand_g[k]), float(np.degrees(cand_x[k])), float(wt[kt]),
                        float(np.degrees(wx[kt])), count[0])
