"""Does the CS ring overlap the flexspline in the assembled state (φ2 = 0)? Checked before gmsh.

Assembly pose of FS tooth k (precise, inextensible kinematics, WG at φ2 = 0): the tooth's
undeformed angle φ = 2πk/zf is rolled onto the neutral curve, s(φ1) = r_m·φ; its origin
is p = r(φ1)·(sin φ1, cos φ1) and its axis turned by β = φ1 + μ, μ = −atan(ṙ/r)
(``spec/conjugate.md``). A tooth point r1 (S1) sits at R(β)·r1 + p in S2.

The FS outline of every tooth (flanks, tip, fillets, sampled every 2 µm on dca160, in proportion to the module elsewhere, exact points) is
mapped so, folded into its CS tooth space, and its depth inside the CS material measured:
the signed distance to the exact tooth-space chain (analytic per piece, the side from the tangent
at the nearest point; the chain alone when it is mirror-symmetric, the profile stage's always is,
else with its two neighbours), so a point on the CS outline — an FS tip on a half-pitch line
included — has depth 0. A depth above ``mesh.interference_tol_um`` is an error.
"""
from __future__ import annotations

from dataclasses import dataclass

import math

import numpy as np

from casefile import Case
from conjugate.geometry.curves import sample_chain

from .chain import polar_angle, rotate_piece, signed_distance_to_chain
from .cs_geometry import CSRing
from .fs_geometry import FSTooth
from .sizes import CALIBRATION_MODULE


SAMPLE_MM = 0.002     # FS outline sampling of the assembly check (mm at CALIBRATION_MODULE; follows the module)


class InterferenceError(ValueError):
    """The CS profile overlaps the FS at assembly."""


@dataclass(frozen=True)
class Overlap:
    max_depth_mm: float       # > 0: deepest FS point inside CS material; ≤ 0: none inside
    fs_tooth: int
    cs_space: int
    point: tuple[float, float]


def assembly_poses(case: Case, zf: int) -> tuple[np.ndarray, np.ndarray]:
    """(β, p) of every FS tooth at φ2 = 0, shapes (zf,), (zf, 2) (rad, mm)."""
    ell = case.neutral                                    # any cam: even and π-periodic
    phi = 2 * np.pi * np.arange(zf) / zf
    phi = (phi + np.pi) % (2 * np.pi) - np.pi            # (−π, π]
    flip = np.abs(phi) > np.pi / 2                        # use the cam's symmetry under a half turn
    ph = np.where(flip, phi - np.sign(phi) * np.pi, phi)
    target = case.r_m * ph
    x = ph.copy()
    for _ in range(40):                                   # Newton on s(φ1) = r_m φ, ds/dφ1 = √(r² + ṙ²)
        r, rd = ell.radius(x, 1)
        dx = (ell.arc_length(x) - target) / np.sqrt(r * r + rd * rd)
        x -= dx
        if np.max(np.abs(dx)) < 1e-15:
            break
    r, rd = ell.radius(x, 1)
    beta = x - np.arctan(rd / r)
    p = r[:, None] * np.stack([np.sin(x), np.cos(x)], -1)
    beta = np.where(flip, beta + np.pi, beta)
    p = np.where(flip[:, None], -p, p)
    return beta, p


def assembled(case: Case, zf: int, pts1: np.ndarray) -> np.ndarray:
    """Tooth-frame points (n, 2) (S1, mm) placed on every FS tooth at its assembly pose: (zf, n, 2)."""
    beta, p = assembly_poses(case, zf)
    c, s = np.cos(beta)[:, None], np.sin(beta)[:, None]
    return np.stack([c * pts1[:, 0] + s * pts1[:, 1], -s * pts1[:, 0] + c * pts1[:, 1]], -1) + p[:, None, :]


def fold(g: np.ndarray, cs: CSRing) -> tuple[np.ndarray, np.ndarray]:
    """Global points (..., 2) turned into the frame of their nearest CS tooth space: (j, local
    points), j the tooth-space index (unreduced; a point on a half-pitch line goes to either side)."""
    pitch = 2 * np.pi / cs.zc
    j = np.rint(polar_angle(g) / pitch).astype(int)
    cth, sth = np.cos(-j * pitch), np.sin(-j * pitch)
    loc = np.stack([cth * g[..., 0] + sth * g[..., 1], -sth * g[..., 0] + cth * g[..., 1]], -1)
    return j, loc


def three_pitches(cs: CSRing) -> tuple:
    """The tooth-space chain with its two neighbours (spaces −1, 0, +1, in increasing polar angle): a
    point of space 0's sector may be nearest to a neighbour's piece across the half-pitch line."""
    pitch = 2 * math.pi / cs.zc
    return (tuple(rotate_piece(p, -pitch) for p in cs.pieces) + tuple(cs.pieces)
            + tuple(rotate_piece(p, pitch) for p in cs.pieces))


def cs_depth(g: np.ndarray, cs: CSRing) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Depth of global points (..., 2) inside the CS material (mm; > 0 inside, < 0 in a tooth space's
    air, 0 on the outline), from the exact signed distance to the tooth-space chain of the point's sector
    (:func:`meshing.chain.signed_distance_to_chain`: exact on the boundary, no point-in-polygon parity).

    If the chain is mirror-symmetric about its axis (:attr:`CSRing.mirror_symmetric`), so is the ring
    about every half-pitch line, and the chain alone is measured: a nearer outline point beyond the
    line has its mirror image in the point's own sector, at least as near. Where the nearest point
    is the chain's end (on the line) the point lies on the line or between it and the end's normal,
    on the side of the end's tangent its depth has (the ring is G1 there, or turns by less than
    ``cs_geometry.MAX_CORNER``). Otherwise the chain and its two neighbours are measured
    (:func:`three_pitches`). Returns (j, local points, nearest outline points in space j's frame,
    depth). Points beyond the outer circle count as outside the CS (negative)."""
    j, loc = fold(g, cs)
    chain = cs.pieces if cs.mirror_symmetric else three_pitches(cs)
    near, sd = signed_distance_to_chain(chain, loc, free="right")
    depth = -sd
    r = np.hypot(loc[..., 0], loc[..., 1])
    return j, loc, near, np.where(r > cs.outer_radius, -np.abs(depth), depth)


def overlap(case: Case, fs: FSTooth, cs: CSRing, ds: float | None = None) -> Overlap:
    """Deepest penetration of the assembled FS outline into the CS material (mm); the outline sampled
    every ``ds`` mm (default SAMPLE_MM·m/CALIBRATION_MODULE, 2 µm on dca160: exact points, the depth
    between them is the chord's, below (ds/2)²/(2ρ))."""
    ds = SAMPLE_MM * case.gear.m / CALIBRATION_MODULE if ds is None else ds
    g = assembled(case, fs.zf, sample_chain(tuple(fs.outline_s1()), ds))
    j, _, _, depth = cs_depth(g, cs)
    k, i = np.unravel_index(int(np.argmax(depth)), depth.shape)
    return Overlap(float(depth[k, i]), int(k), int(j[k, i] % cs.zc), (float(g[k, i, 0]), float(g[k, i, 1])))


def check_interference(case: Case, fs: FSTooth, cs: CSRing, what: str = "") -> Overlap:
    """Raise :class:`InterferenceError` if the FS overlaps the CS at assembly beyond the tolerance."""
    ov = overlap(case, fs, cs)
    tol = case.mesh.interference_tol_um * 1e-3
    if ov.max_depth_mm > tol:
        raise InterferenceError(
            f"{what}CS profile intersects the FS at assembly (φ2 = 0): FS tooth {ov.fs_tooth} lies "
            f"{ov.max_depth_mm * 1e3:.3f} µm inside CS tooth space {ov.cs_space} at "
            f"({ov.point[0]:.4f}, {ov.point[1]:.4f}) mm; accepted overlap is "
            f"mesh.interference_tol_um = {case.mesh.interference_tol_um} µm")
    return ov
