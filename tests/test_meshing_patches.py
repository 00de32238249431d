"""A-priori tip-contact patches (meshing/patches.py): where they go, and what they do to the mesh.

Independent checks: the tip point from the round's own circle; the assembled gap against
shapely distances to a dense polyline of the CS tooth space (not the analytic per-piece
distance the module uses); the meshed edge lengths inside the patches against the size asked.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import shapely

from casefile import load_case
from conjugate.geometry.curves import sample_chain
from meshing import load
from meshing.build import mesh_design, prepare
from meshing.fs_geometry import fs_tooth
from conjugate.geometry.plane import rot
from meshing.chain import polar_angle
from meshing.interference import assembly_poses
from meshing.patches import tip_contact_patches, tip_gaps, tip_points_s1
from meshing.sizes import sizes_for

from cs_fixture import fixture_tooth_space

CASE = Path(__file__).resolve().parent.parent / "cases" / "dca160.toml"
GAP = 0.03    # fixture CS offset from the FS flank at the major axis (mm): the smallest of 0.01…0.05 that
#              does not overlap the FS at assembly; its nearest tips come within 10 µm of the CS


@pytest.fixture(scope="module")
def case():
    return load_case(CASE)


@pytest.fixture(scope="module")
def rings(case):
    fs, cs, _ = prepare(case, fixture_tooth_space(case, gap=GAP))
    return fs, cs


def test_tip_point_is_where_the_round_meets_the_convex_arc(case, rings):
    fs, _ = rings
    assert fs.tip_round is not None                      # dca160 has a tip round
    q = tip_points_s1(fs) + [0.0, fs.r_m]
    r, cv = fs.tip_round, fs.convex
    assert abs(np.linalg.norm(q[0] - r.center) - r.radius) < 1e-12          # on the round
    assert abs(np.linalg.norm(q[0] - cv.center) - cv.radius) < 1e-12        # and on the convex circle
    assert np.allclose(q[1], q[0] * [-1, 1])             # the left flank's is its mirror
    sharp = fs_tooth(dataclasses.replace(case, dca=dataclasses.replace(case.dca, tip_round=0.0)))
    t = tip_points_s1(sharp)[0] + [0, fs.r_m]
    assert abs(np.linalg.norm(t) - sharp.r_tip) < 1e-12                     # the corner, on the tip circle


def test_gaps_against_dense_polygon_distance(case, rings):
    """The signed gap of every assembled tip point vs shapely's distance to a 0.2 µm polygon of the
    CS tooth space (chord sagitta ≤ 0.2² / 8ρ ≈ 2e-7 mm on the 20 µm fillets), point folded into
    its tooth space; the reference points are the S1 points turned to each tooth's angle."""
    fs, cs = rings
    ref, on_cs, gap = tip_gaps(case, fs, cs)
    beta, p = assembly_poses(case, fs.zf)
    q = tip_points_s1(fs)
    c, s = np.cos(beta)[:, None], np.sin(beta)[:, None]
    g = np.stack([c * q[:, 0] + s * q[:, 1], -s * q[:, 0] + c * q[:, 1]], -1) + p[:, None, :]
    # the CS point is at the gap's distance from the assembled tip point
    assert np.allclose(np.linalg.norm(on_cs - g, axis=-1), np.abs(gap), atol=1e-12)
    k = 7
    assert np.allclose(ref[k], rot(2 * math.pi * k / fs.zf, q + [0, fs.r_m]), atol=1e-12)
    pitch = 2 * math.pi / cs.zc
    th = np.rint(polar_angle(g) / pitch) * pitch
    loc = np.stack([rot(-t, x) for t, x in zip(th.ravel(), g.reshape(-1, 2))])
    chain = sample_chain(cs.pieces, 0.0002)
    poly = shapely.Polygon(np.vstack([[0.0, 0.0], chain]))          # the tooth-space air, for the sign
    d = shapely.distance(shapely.LineString(chain), shapely.points(loc))
    sign = np.where(shapely.contains_xy(poly, loc[:, 0], loc[:, 1]), -1.0, 1.0)
    near = np.abs(gap.ravel()) < 0.2          # the tips near the CS; far ones meet its outer circle side
    assert np.allclose((sign * d)[near], gap.ravel()[near], atol=1e-6)
    assert np.abs(gap).min() < 0.015          # measured 9.8 µm: the nearest tips get patches


def test_patches_refine_the_mesh_there(case, rings, tmp_path):
    """Coarse mesh with the fixture CS: one patch per tip within mesh.patch_gap_um; every CS and FS
    boundary facet inside a patch (its centre more than one size inside the ball) is no longer
    than the patch size (5 %: gmsh rounds a curve's edge count to an integer, as in
    test_meshing_mesh); with patch_radius = 0 there are none. The threshold is taken 1 µm below GAP:
    tooth 0's tip lies exactly GAP from the fixture CS (it is built so), and at patch_gap_um = GAP·1e3
    whether that tip gets a patch is decided by the last bit of the tip point."""
    fs, cs = rings
    case = dataclasses.replace(case, mesh=dataclasses.replace(case.mesh, patch_gap_um=GAP * 1e3 - 1.0))
    sizes = sizes_for(case, fs.root_fillet.length, "coarse")
    pt = tip_contact_patches(case, fs, cs, sizes)
    _, _, gap = tip_gaps(case, fs, cs)
    assert len(pt["cs"]) == len(pt["fs"]) == int((np.abs(gap) <= case.mesh.patch_gap_um * 1e-3).sum()) > 0
    none = dataclasses.replace(case, mesh=dataclasses.replace(case.mesh, patch_radius=0.0))
    assert not any(tip_contact_patches(none, fs, cs, sizes).values())   # coarse: no cores either

    s = mesh_design(case, fixture_tooth_space(case, gap=GAP), tmp_path, "fixture", "coarse", pictures=False)
    assert s["tip_contact_patches"]["count"] == len(pt["cs"])
    m, _ = load(tmp_path / "model.msh")
    h = sizes.h_patch
    for body, groups in (("fs", ("fs_flanks", "fs_tips")), ("cs", ("cs_flanks", "cs_fillets", "cs_bottoms"))):
        f = m.facets[:, np.concatenate([m.boundaries[gp] for gp in groups])]
        mid = 0.5 * (m.p[:, f[0]] + m.p[:, f[1]]).T
        L = np.linalg.norm(m.p[:, f[0]] - m.p[:, f[1]], axis=0)
        c = np.array([b[:2] for b in pt[body]])
        dist = np.min(np.linalg.norm(mid[:, None, :] - c[None], axis=-1), axis=1)
        inside = dist < case.mesh.patch_radius - h
        assert inside.sum() >= len(c)                     # every patch holds boundary facets
        assert L[inside].max() <= 1.05 * h, (body, L[inside].max(), h)


def test_resolved_cores_refine_only_the_surface(case, rings, tmp_path):
    """Coarse mesh, fixture CS, resolved cores asked for (h_tip = 1 µm on tips within 12 µm; the
    fixture's nearest tips are 9.8 µm away): one core per such tip in each body; every outline
    facet within the core radius (less one size) is no longer than h_tip (5 %, as above); the
    core refines the surface, not the disc: triangles deeper than 6 µm under the outline in a
    core are larger than 2·h_tip (the size grows at g = 0.5/mm away from the outline, so at 6 µm
    it is ≈ 4 µm); the triangles added stay within twice the estimate of a graded strip, per core
    and body ∫ 2r dy / (√3/4·(h + g·y)²) = 2r / (√3/4·g·h) plus two graded end fans
    π/(√3/4·g²)·ln(r/h) — a disc filled at h_tip would cost (r/h)·π/4·g times more, growing with r/h."""
    fs, cs = rings
    mk = dataclasses.replace(case.mesh, h_tip=0.001, tip_core_gap_um=12.0, tip_core_radius=0.012)
    c2 = dataclasses.replace(case, mesh=mk)
    sizes = sizes_for(c2, fs.root_fillet.length, "coarse")
    assert sizes_for(case, fs.root_fillet.length, "coarse").h_tip == 0.0      # coarse: no cores by default
    pt = tip_contact_patches(c2, fs, cs, sizes)
    _, _, gap = tip_gaps(c2, fs, cs)
    n = int((np.abs(gap) <= 12e-3).sum())
    assert len(pt["fs_surface"]) == len(pt["cs_surface"]) == n > 0
    s0 = mesh_design(case, fixture_tooth_space(case, gap=GAP), tmp_path / "a", "fixture", "coarse",
                     pictures=False)
    s = mesh_design(c2, fixture_tooth_space(case, gap=GAP), tmp_path / "b", "fixture", "coarse", pictures=False)
    assert s["tip_contact_cores"]["count"] == n
    m, _ = load(tmp_path / "b" / "model.msh")
    h, r = sizes.h_tip, mk.tip_core_radius
    for body, groups in (("fs", ("fs_flanks", "fs_tips")), ("cs", ("cs_flanks", "cs_fillets", "cs_bottoms"))):
        f = m.facets[:, np.concatenate([m.boundaries[gp] for gp in groups])]
        mid = 0.5 * (m.p[:, f[0]] + m.p[:, f[1]]).T
        L = np.linalg.norm(m.p[:, f[0]] - m.p[:, f[1]], axis=0)
        c = np.array([b[:2] for b in pt[body + "_surface"]])
        inside = np.min(np.linalg.norm(mid[:, None, :] - c[None], axis=-1), axis=1) < r - h
        assert inside.sum() >= len(c) * (r / h)           # ≥ r/h fine facets per core (a core spans ≥ r of outline)
        assert L[inside].max() <= 1.05 * h, (body, L[inside].max(), h)
        t = m.t[:, m.subdomains[body]]
        cen = m.p[:, t].mean(axis=1).T
        in_core = np.min(np.linalg.norm(cen[:, None, :] - c[None], axis=-1), axis=1) < r
        depth = np.linalg.norm(mid[None, inside] - cen[in_core, None], axis=-1).min(axis=1)
        edge = np.max([np.linalg.norm(m.p[:, t[i, in_core]] - m.p[:, t[(i + 1) % 3, in_core]], axis=0)
                       for i in range(3)], axis=0)
        deep = depth > 0.006
        assert deep.any() and edge[deep].min() > 2 * h, (body, edge[deep].min())
    added = s["total"]["elements"] - s0["total"]["elements"]
    g, a = sizes.growth, math.sqrt(3) / 4
    est = 2 * n * (2 * r / (a * g * h) + math.pi / (a * g**2) * math.log(r / h))
    assert 0 < added < 2 * est, (added, est)


def test_flank_gaps_against_dense_polygon_distance(case, rings):
    """The closest flank point of every tooth side (0.5 µm sampling) against a brute force: the
    same flank pieces sampled every 0.25 µm, placed by the assembly poses, and shapely's signed
    distance to a 0.2 µm polygon of the CS tooth space; the least clearance agrees within 2 nm
    (the clearance varies as s²/2R near its minimum, R ≥ the 0.03 mm tip round: ≤ 1 nm for the
    0.25 µm sampling offset, plus the polygon's 0.2 nm sagitta), and the point returned lies on the
    FS flank and is the CS point's distance away from it once assembled."""
    from meshing.chain import closest_on_chain
    from meshing.patches import flank_gaps

    fs, cs = rings
    ref, on_cs, gap = flank_gaps(case, fs, cs)
    assert ref.shape == on_cs.shape == (fs.zf, 2, 2) and gap.shape == (fs.zf, 2)
    right = sample_chain(tuple(fs.right()[:-1]), 0.00025) - [0.0, fs.r_m]
    beta, p = assembly_poses(case, fs.zf)
    chain = sample_chain(cs.pieces, 0.0002)
    poly = shapely.Polygon(np.vstack([[0.0, 0.0], chain]))
    line = shapely.LineString(chain)
    pitch = 2 * math.pi / cs.zc
    checked = 0
    for k in list(range(0, 24)) + list(range(fs.zf - 24, fs.zf)):
        for side, q in enumerate((right, right * [-1.0, 1.0])):
            if abs(gap[k, side]) > 0.05:
                continue
            c, s = math.cos(beta[k]), math.sin(beta[k])
            g = np.stack([c * q[:, 0] + s * q[:, 1], -s * q[:, 0] + c * q[:, 1]], -1) + p[k]
            th = np.rint(polar_angle(g) / pitch) * pitch
            loc = np.stack([rot(-t, x) for t, x in zip(th, g)])
            d = shapely.distance(line, shapely.points(loc))
            signed = np.where(shapely.contains_xy(poly, loc[:, 0], loc[:, 1]), -d, d)
            assert abs(signed.max() - gap[k, side]) < 2e-6, (k, side, signed.max(), gap[k, side])
            checked += 1
    assert checked >= 20
    _, d_fs = closest_on_chain([lp.piece for lp in fs.ring()], ref.reshape(-1, 2))
    assert np.abs(d_fs).max() < 1e-9                               # on the FS outline (reference)


def test_flank_cores_go_where_tips_do_not_and_refine_the_surface(case, rings, tmp_path):
    """Flank cores (fixture CS, coarse, h_flank_core = 2 µm on flank points within 12 µm): one per
    tooth side whose closest flank point is near, after the tip cores (nested where that point is
    at the tip); each FS core centre on the FS outline, each CS one on the CS outline; every
    outline facet within a flank core (less one size) is no longer than h_flank_core (5 %, as
    above), and within a tip core no longer than h_tip (the finer size wins)."""
    from meshing.chain import closest_on_chain
    from meshing.patches import flank_gaps

    fs, cs = rings
    mk = dataclasses.replace(case.mesh, h_tip=0.001, tip_core_gap_um=12.0, tip_core_radius=0.012,
                             h_flank_core=0.002, flank_core_gap_um=12.0, flank_core_radius=0.02)
    c2 = dataclasses.replace(case, mesh=mk)
    sizes = sizes_for(c2, fs.root_fillet.length, "coarse")
    pt = tip_contact_patches(c2, fs, cs, sizes)
    _, _, tgap = tip_gaps(c2, fs, cs)
    _, _, fgap = flank_gaps(c2, fs, cs)
    tip = np.abs(tgap) <= 12e-3
    want = np.abs(fgap) <= 12e-3
    nt = pt["n_tip_cores"]
    assert nt == tip.sum() and len(pt["fs_surface"]) - nt == len(pt["cs_surface"]) - nt == want.sum() > 0
    fc = np.array([c[:2] for c in pt["fs_surface"][nt:]])
    cc = np.array([c[:2] for c in pt["cs_surface"][nt:]])
    assert all(c[2:] == (0.02, 0.002) for c in pt["fs_surface"][nt:])
    assert np.abs(closest_on_chain([lp.piece for lp in fs.ring()], fc)[1]).max() < 1e-9
    assert np.abs(closest_on_chain([lp.piece for lp in cs.ring()], cc)[1]).max() < 1e-9
    s = mesh_design(c2, fixture_tooth_space(case, gap=GAP), tmp_path, "fixture", "coarse", pictures=False)
    assert s["flank_contact_cores"]["count"] == want.sum() and s["tip_contact_cores"]["count"] == nt
    m, _ = load(tmp_path / "model.msh")
    h, r = 0.002, 0.02
    for body, groups, c in (("fs", ("fs_flanks", "fs_tips"), fc), ("cs", ("cs_flanks", "cs_fillets", "cs_bottoms"), cc)):
        f = m.facets[:, np.concatenate([m.boundaries[gp] for gp in groups])]
        mid = 0.5 * (m.p[:, f[0]] + m.p[:, f[1]]).T
        L = np.linalg.norm(m.p[:, f[0]] - m.p[:, f[1]], axis=0)
        inside = np.min(np.linalg.norm(mid[:, None, :] - c[None], axis=-1), axis=1) < r - h
        assert inside.sum() >= len(c) * (r / h)
        assert L[inside].max() <= 1.05 * h, (body, L[inside].max(), h)
        t = np.array([c[:2] for c in pt[body + "_surface"][:nt]])
        in_tip = np.min(np.linalg.norm(mid[:, None, :] - t[None], axis=-1), axis=1) < 0.012 - 0.001
        assert in_tip.sum() > 0 and L[in_tip].max() <= 1.05 * 0.001, (body, L[in_tip].max())
