"""Contact patches known before the FEA: where the FS tooth tips meet the CS at assembly.

Under load the FS flanks touch the CS flanks at the top of the FS flank, on the tip round (or
the tip corner) — a contact patch a few micrometres wide (``docs/fem.md``, "Mesh
convergence"), far below the engaged-flank element size. Where it lands is known before
any FEA: FS tooth k sits at its assembly pose (β_k, p_k) (:func:`meshing.interference.assembly_poses`,
the WG at φ2 = 0), so the top of each convex flank arc (where the tip round starts), mapped by
that pose, is where it meets the CS — if it comes close to it. Each tip whose assembled point lies within
``mesh.patch_gap_um`` of the CS outline gets two gmsh Ball refinements of radius
``mesh.patch_radius`` and size ``h_patch``: one in the FS about the tip's undeformed
(meshed) position, one in the CS about the point of its outline nearest to the assembled tip. The elastic motion of the tip
under load (µm) is far below the patch radius (30 µm by default).

Frames: global gear frame of :mod:`meshing.chain` (mm); the FS is meshed undeformed, the CS
in place, so the FS patch centres are reference positions and the CS ones assembled.
"""
from __future__ import annotations

import numpy as np

from casefile import Case

from .cs_geometry import CSRing
from .fs_geometry import FSTooth
from .interference import assembled, cs_depth
from .sizes import CALIBRATION_MODULE, MeshSizes


def tip_points_s1(fs: FSTooth) -> np.ndarray:
    """(2, 2) right and left tip points, tooth frame S1 (mm): where the convex arc ends at the tip —
    its tangent point with the tip round, or the sharp corner. The loaded contact's pressure
    peaks there (the curvature jumps from 1/ρa to 1/r_t; measured on dca160 at r = 25.674 mm, the
    tangent point's radius)."""
    q = np.asarray(fs.convex.p0, float) - np.array([0.0, fs.r_m])
    return np.array([q, q * [-1.0, 1.0]])


def _nearest_cs(case: Case, fs: FSTooth, cs: CSRing, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tooth-frame points q (n, 2) (S1) on every FS tooth: their reference positions, the points of
    the CS outline nearest to their assembled positions (zf, n, 2), and those distances (zf, n),
    signed like :func:`meshing.interference.overlap` (> 0 inside the CS material), mm."""
    ang = 2 * np.pi * np.arange(fs.zf) / fs.zf
    c, s = np.cos(ang)[:, None], np.sin(ang)[:, None]
    p = q + [0.0, fs.r_m]
    ref = np.stack([c * p[:, 0] + s * p[:, 1], -s * p[:, 0] + c * p[:, 1]], -1)     # rot(2πk/zf, p)
    j, _, near, depth = cs_depth(assembled(case, fs.zf, q), cs)
    a = -j * (2 * np.pi / cs.zc)                         # back from the tooth-space frame
    ca, sa = np.cos(a), np.sin(a)
    on_cs = np.stack([ca * near[..., 0] - sa * near[..., 1], sa * near[..., 0] + ca * near[..., 1]], -1)
    return ref, on_cs, depth


def tip_gaps(case: Case, fs: FSTooth, cs: CSRing) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per FS tooth and side: the tip point's reference position, the point of the CS outline
    nearest to its assembled position (zf, 2, 2), and that distance (zf, 2), signed like
    :func:`meshing.interference.overlap` (> 0 inside the CS material), mm."""
    return _nearest_cs(case, fs, cs, tip_points_s1(fs))


def flank_gaps(case: Case, fs: FSTooth, cs: CSRing, ds: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per FS tooth and side, the point of its flank (tip round, convex arc, line, concave arc)
    closest to the CS at assembly — where a flank that is not touching at its tip closes first
    under load: its reference position and the CS point nearest to it (zf, 2, 2), and the signed
    distance (zf, 2) as :func:`tip_gaps`. Flanks sampled every ``ds`` (mm; default 0.5 µm on dca160,
    in proportion to the module: ``sizes.CALIBRATION_MODULE``); the clearance of conjugate flanks
    varies slowly along them (≈ s²/2R with R of mm), so the sampling moves the point by ≤ ds/2 and its
    gap by ≪ 1 nm."""
    from conjugate.geometry.curves import sample_chain

    ds = 5e-4 * case.gear.m / CALIBRATION_MODULE if ds is None else ds
    right = sample_chain(tuple(fs.right()[:-1]), ds) - [0.0, fs.r_m]       # tip end first, no fillet
    out = []
    for q in (right, right * [-1.0, 1.0]):
        ref, on_cs, g = _nearest_cs(case, fs, cs, q)
        k = np.argmax(g, axis=1)                          # least clearance (or deepest overlap)
        i = np.arange(fs.zf)
        out.append((ref[i, k], on_cs[i, k], g[i, k]))
    return tuple(np.stack([o[n] for o in out], axis=1) for n in range(3))


def tip_contact_patches(case: Case, fs: FSTooth, cs: CSRing, sizes: MeshSizes) -> dict[str, list[tuple]]:
    """Refinements about the FS tips and flank points that come close to the CS at assembly (mm).

    ``"fs"``, ``"cs"``: Balls (x, y, radius, size) for every tip within ``mesh.patch_gap_um``
    (none when ``mesh.patch_radius`` or ``h_patch`` is 0). ``"fs_surface"``, ``"cs_surface"``:
    resolved cores (x, y, radius, size) for every tip within ``mesh.tip_core_gap_um`` (size
    ``h_tip``, radius ``mesh.tip_core_radius``), then for every flank whose closest point
    (:func:`flank_gaps`) is within ``mesh.flank_core_gap_um`` (size ``h_flank_core``, radius
    ``mesh.flank_core_radius``; where that point is at the tip, the two nest: the finer size wins
    where they overlap, and the flank core carries the contact's tail down the flank): size h on the body's
    outline within the radius of the centre, growing away from the outline and from the centre
    (:func:`meshing.model.build_and_mesh`), so that a contact a few micrometres wide is resolved
    without a disc of tiny elements (none when the radius or the size is 0). ``"n_tip_cores"``:
    how many of the cores are tip cores (the first ones)."""
    mk = case.mesh
    out: dict[str, list[tuple]] = {"fs": [], "cs": [], "fs_surface": [], "cs_surface": []}
    radius, core = mk.patch_radius, mk.tip_core_radius
    balls, cores = radius > 0 and sizes.h_patch > 0, core > 0 and sizes.h_tip > 0
    flanks = mk.flank_core_radius > 0 and sizes.h_flank_core > 0
    out["n_tip_cores"] = 0
    if not (balls or cores or flanks):
        return out
    ref, on_cs, gap = tip_gaps(case, fs, cs)
    if balls:
        near = np.abs(gap) <= mk.patch_gap_um * 1e-3
        out["fs"] = [(float(x), float(y), radius, sizes.h_patch) for x, y in ref[near]]
        out["cs"] = [(float(x), float(y), radius, sizes.h_patch) for x, y in on_cs[near]]
    tip_core = (np.abs(gap) <= mk.tip_core_gap_um * 1e-3) if cores else np.zeros(gap.shape, bool)
    out["fs_surface"] = [(float(x), float(y), core, sizes.h_tip) for x, y in ref[tip_core]]
    out["cs_surface"] = [(float(x), float(y), core, sizes.h_tip) for x, y in on_cs[tip_core]]
    out["n_tip_cores"] = int(tip_core.sum())
    if flanks:
        fref, fcs, fgap = flank_gaps(case, fs, cs)
        near = np.abs(fgap) <= mk.flank_core_gap_um * 1e-3
        r, h = mk.flank_core_radius, sizes.h_flank_core
        out["fs_surface"] += [(float(x), float(y), r, h) for x, y in fref[near]]
        out["cs_surface"] += [(float(x), float(y), r, h) for x, y in fcs[near]]
    return out
