"""No-load backlash through the wave-generator cycle (precise kinematics for every design).

Tooth placement (``spec/conjugate.md``, precise kinematics). FS tooth k has undeformed angle
2πk/zf from tooth 0. At WG rotation φ2, tooth 0's undeformed angle in the WG frame is
φ0 = (zc/zf)·φ2 (inverting φ2 = (zf/zc)·s(φ1)/r_m), so tooth k sits where

    s(φ1_k) / r_m = (zc/zf)·φ2 + 2πk/zf,

and its pose in S2 is γ = φ1_k − φ2, μ = −atan(ṙ/r), β = γ + μ, p = r(φ1_k)(sin γ, cos γ).
The tooth faces the CS tooth space j nearest in angle, j = round(γ·zc/2π) (S2 angle 2πj/zc),
and the pair's gap is evaluated in the frame of space 0 by rotating the pose by −2πj/zc.
Near the first major axis j = k and the relative pose is exactly the single-tooth pose
Kinematics(φ1_k) (because (zf/zc)·s(φ1_k)/r_m = φ2 + 2πk/zc); each half WG turn the FS slips
by (zc − zf)/2 CS pitches, so at the second major axis j = k + (zc − zf)/2.
s(φ1) is extended beyond ±90° with s(φ1 + nπ) = s(φ1) + n·π·r_m (half the perimeter).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from conjugate.geometry.curves import Piece
from conjugate.geometry.dca import DCAFlank
from conjugate.geometry.distance import Chain, chain_gap
from conjugate.geometry.neutral import NeutralCurve as Ellipse  # any neutral curve (the name is historical)
from conjugate.geometry.plane import reversed_piece
from conjugate.motion.kinematics import polar_pose


# ---------------------------------------------------------------------------- FS tooth chain
def fs_tooth_pieces(flank: DCAFlank) -> tuple[Piece, ...]:
    """The FS tooth boundary in S1: left flank root → tip, tip line (the tip-circle arc between
    the rounds for a rounded tooth), right flank tip → root.

    Walking it in this order the tooth material is on the right (free side left).
    """
    from conjugate.geometry.curves import Line

    right = flank.pieces()
    left = tuple(reversed_piece(p.mirrored()) for p in reversed(right))
    if flank.rounded:      # the tip rounds, joined by the tip-circle arc between them
        return left + (flank.tip_piece(),) + tuple(right)
    tl, tr = left[-1].p1, right[0].p0
    return left + (Line(tuple(map(float, tl)), tuple(map(float, tr))),) + tuple(right)


# ---------------------------------------------------------------------------- placement
def arc_length(ell: Ellipse, phi1: np.ndarray) -> np.ndarray:
    """s(φ1) for any φ1 (mm), from the closed form on [−π/2, π/2] and half-perimeter periodicity."""
    n = np.round(np.asarray(phi1) / np.pi)
    return ell.arc_length(phi1 - n * np.pi) + n * (0.5 * ell.perimeter())


@dataclass(frozen=True)
class Poses:
    """Tooth poses for a grid of (tooth k, WG angle φ2): φ1 (rad, WG frame) and the pose
    relative to the tooth's own CS space (β_rel, p_rel in the frame of space 0, mm)."""

    k: np.ndarray
    phi2: np.ndarray
    phi1: np.ndarray
    beta: np.ndarray
    p: np.ndarray
    space: np.ndarray   # index of the CS tooth space the tooth faces (nearest in angle)


def tooth_poses(ell: Ellipse, zf: int, zc: int, k: np.ndarray, phi2: np.ndarray) -> Poses:
    """Precise-kinematics poses of FS teeth k at WG angles φ2 (broadcast together), relative to
    CS tooth space k (see the module docstring)."""
    k, phi2 = np.broadcast_arrays(np.asarray(k), np.asarray(phi2, dtype=float))
    phi = (zc / zf) * phi2 + 2 * np.pi * k / zf
    phi1 = ell.phi_of_arc_length(ell.r_m * phi)      # s(φ1) = r_m·φ
    r, rd = ell.radius(phi1, 1)
    gamma0 = phi1 - phi2                               # polar angle of O1 in S2
    space = np.round(gamma0 * zc / (2 * np.pi)).astype(int)
    gamma = gamma0 - 2 * np.pi * space / zc            # polar angle in the frame of that space
    beta, p = polar_pose(gamma, -np.arctan(rd / r), r)
    return Poses(k, phi2, phi1, beta, p, space % zc)


def wrap_pi(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


# ---------------------------------------------------------------------------- the cycle
@dataclass(frozen=True)
class BacklashMap:
    """Backlash of every FS tooth over the WG cycle (µm; > 0 clearance, < 0 interference)."""

    phi2_deg: np.ndarray     # (n_angle,)
    k: np.ndarray            # (zf,)
    phi1_deg: np.ndarray     # (zf, n_angle) tooth's polar angle in the WG frame
    backlash_um: np.ndarray  # (zf, n_angle)
    space: np.ndarray        # (zf, n_angle) CS tooth space met
    exact: np.ndarray        # (zf, n_angle) False where only an upper bound was available (far apart)
    rejected: int


def backlash_map(fs_chain: Chain, cs_chain: Chain, ell: Ellipse, zf: int, zc: int,
                 step_deg: float) -> BacklashMap:
    """Gap between every FS tooth and its CS tooth space for φ2 over a full cycle [0°, 360°)."""
    n = int(round(360.0 / step_deg))
    phi2 = np.radians(np.arange(n) * step_deg)
    k = np.arange(zf)
    ps = tooth_poses(ell, zf, zc, k[:, None], phi2[None, :])
    g = chain_gap(fs_chain, cs_chain, ps.beta.ravel(), ps.p.reshape(-1, 2))
    return BacklashMap(np.degrees(phi2), k, np.degrees(ps.phi1), g.gap.reshape(zf, n) * 1e3, ps.space,
                       ~g.fallback.reshape(zf, n), g.rejected)


def engaged_mask(phi1_deg: np.ndarray, zones_deg: list[tuple[float, float]], side: int = +1,
                 axis: int = 0) -> np.ndarray:
    """Pairs whose tooth lies in a conjugate zone, on one side (+1: φ1 > 0) of major axis 0 or 1.

    ``zones_deg`` are the right-flank zones (φ1 intervals, deg) of the true (precise) kinematics;
    side −1 mirrors them, axis 1 shifts them by 180°.
    """
    rel = np.degrees(wrap_pi(np.radians(phi1_deg - 180.0 * axis)))
    m = np.zeros(np.shape(phi1_deg), bool)
    for lo, hi in zones_deg:
        if side > 0:
            m |= (rel >= lo) & (rel <= hi)
        else:
            m |= (rel >= -hi) & (rel <= -lo)
    return m


def statistics(b_um: np.ndarray, contact_tol_um: float, interference_tol_um: float = 0.0) -> dict:
    """Mean, max, min, std (µm), contact count (|b| ≤ contact tol), interference counts (b < 0 and
    b < −interference tol) of a sample."""
    b = np.asarray(b_um, dtype=float)
    if b.size == 0:
        raise ValueError("no engaged pairs to summarise")
    return {"n_pairs": int(b.size), "mean_um": float(b.mean()), "max_um": float(b.max()),
            "min_um": float(b.min()), "std_um": float(b.std()),
            "n_contact": int(np.sum(np.abs(b) <= contact_tol_um)),
            "n_interference": int(np.sum(b < 0)),
            "n_interference_beyond_tol": int(np.sum(b < -interference_tol_um)),
            "interference_tol_um": interference_tol_um,
            "max_interference_um": float(max(-b.min(), 0.0))}
