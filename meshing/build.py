"""Mesh one design: checks, gmsh, statistics, side files, pictures.

``mesh_design(case, tooth_space, out_dir)`` writes into ``out_dir`` (normally
``results/<case>/<method>/mesh/``): ``model.msh`` (gmsh 4.1, linear triangles),
``teeth.json`` (tooth index → angle and curve tags), ``assembly.png``, ``closeup.png`` and
last ``quality.json`` (its presence means the stage finished). Every geometric check runs
before gmsh is called; the quality thresholds (``mesh.min_angle_deg``, ``mesh.max_aspect``)
are checked before the mesh file is put in place.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from casefile import Case
from casefile.output import atomic_path, provenance, write_json
from conjugate.geometry.curves import sample_chain

from . import quality as q
from .cs_geometry import CSRing
from .fs_geometry import FSTooth, fs_tooth
from .halfturn import use_half
from .interference import assembly_poses, check_interference
from .loader import load
from .model import build_and_mesh
from .patches import tip_contact_patches, tip_points_s1
from .sizes import MeshSizes, sizes_for


class MeshQualityError(ValueError):
    """The mesh breaks a quality threshold."""


def cam_points(case: Case, sag: float) -> np.ndarray:
    """(n, 2) exact points of the cam contour (inward parallel curve of the case's neutral curve at
    t/2), equally spaced in the curve's polar angle, n (a multiple of 8, so both axes are vertices)
    such that the polygon's chord sagitta is at most ``sag`` (mm)."""
    cv = case.neutral
    step = math.sqrt(8.0 * cam_min_radius(case) * sag)
    n = 8 * math.ceil(cv.perimeter() / step / 8)
    phi = 2 * np.pi * np.arange(n) / n
    return cv.contour(phi, offset=case.gear.t / 2.0)


def cam_area(case: Case) -> float:
    """Exact area of the cam (mm²): parallel curve at inward distance d of a convex curve whose
    curvature radius exceeds d encloses A − d·P + π·d² (Steiner; A = π·a·b for the ellipse)."""
    cv = case.neutral
    d = case.gear.t / 2.0
    return cv.area() - d * cv.perimeter() + math.pi * d * d


def cam_min_radius(case: Case) -> float:
    """Smallest curvature radius of the cam contour (mm): the neutral curve's minus t/2 (b²/a − t/2
    for the ellipse, at the major axis)."""
    return case.neutral.min_curvature_radius() - case.gear.t / 2.0


def sector_distance(theta: float) -> float:
    """Angular distance (rad) from the nearer major-axis direction (+Y or −Y)."""
    return abs((theta + math.pi / 2) % math.pi - math.pi / 2)


def engaged_predicate(case: Case):
    lim = math.radians(case.mesh.engagement_deg)
    z = {"fs": case.gear.zf, "cs": case.gear.zc}

    def engaged(lp) -> bool:
        return sector_distance(2 * math.pi * lp.tooth / z[lp.group[:2]]) <= lim + 1e-12
    return engaged


def prepare(case: Case, tooth_space, what: str = "") -> tuple[FSTooth, CSRing, dict]:
    """All geometric checks (before gmsh): FS tooth, CS ring, assembly overlap."""
    fs = fs_tooth(case)
    cs = CSRing.from_tooth_space(tooth_space, case)
    ov = check_interference(case, fs, cs, what)
    return fs, cs, {"max_depth_um": ov.max_depth_mm * 1e3, "fs_tooth": ov.fs_tooth, "cs_space": ov.cs_space}


def _teeth_json(case, fs_ring, fs_tags, cs_ring, cs_tags, engaged, built) -> dict:
    def teeth(ring, tags, z):
        out = {}
        for lp, tag in zip(ring, tags):
            d = out.setdefault(lp.tooth, {"index": lp.tooth, "angle_deg": 360.0 * lp.tooth / z,
                                          "engaged": engaged(lp), "curves": {}})
            c = d["curves"].setdefault(lp.role, {"tag": int(tag), "group": lp.group, "tags": []})
            c["tags"].append(int(tag))     # two for a root arc cut by the half-turn mesh's cut line
        return [out[k] for k in sorted(out)]

    return {
        "convention": ("global frame: gear centre at the origin, mm; WG angle φ2 = 0: cam major axis, FS "
                       "tooth 0 axis and CS tooth-space 0 axis on +Y. Tooth k axis at polar angle "
                       "angle_deg = 360·k/z measured from +Y towards +X (clockwise seen with X right, Y up; "
                       "the sense of conjugate.geometry.plane.rotate). FS roles: left_*/right_* with x < 0 / "
                       "x > 0 in the tooth frame; 'root' is the root-circle arc after tooth k (towards "
                       "tooth k+1). CS roles: piece names of the tooth-space chain (left tip middle → "
                       "right tip middle)."),
        "fs": {"z": case.gear.zf, "teeth": teeth(fs_ring, fs_tags, case.gear.zf)},
        "cs": {"z": case.gear.zc, "spaces": teeth(cs_ring, cs_tags, case.gear.zc)},
        "physical_groups": built.group_tags,
        "surfaces": built.surfaces,
    }


def mesh_design(case: Case, tooth_space, out_dir: str | Path, method: str = "", level: str | None = None,
                pictures: bool = True, patches: dict | None = None) -> dict:
    """Mesh the FS, CS and cam of one design into ``out_dir``; returns the quality summary.
    ``patches``: optional contact-patch refinements (see :func:`meshing.model.build_and_mesh`)."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    fs, cs, overlap = prepare(case, tooth_space, f"{method}: " if method else "")
    sizes: MeshSizes = sizes_for(case, fs.root_fillet.length, level)
    engaged = engaged_predicate(case)
    fs_ring, cs_ring = fs.ring(), cs.ring()
    tips = tip_contact_patches(case, fs, cs, sizes)
    balls = {b: tips[b] + list((patches or {}).get(b, ())) for b in ("fs", "cs", "fs_surface", "cs_surface")}
    t1 = time.perf_counter()
    with atomic_path(out_dir / "model.msh") as tmp:
        half = (case.gear.zf, case.gear.zc) if use_half(case) else None
        built = build_and_mesh(str(tmp), fs_ring, fs.r_bore, cs_ring, cs.outer_radius,
                               cam_points(case, sizes.sag), sizes, engaged, balls, half=half)
        t2 = time.perf_counter()
        mesh, _ = load(tmp)
        summary = summarize(case, mesh, fs, cs, sizes)
        bad = [f"{b}: min angle {s['min_angle_deg']:.2f}° < mesh.min_angle_deg = {case.mesh.min_angle_deg}°"
               for b, s in summary["bodies"].items() if s["min_angle_deg"] < case.mesh.min_angle_deg]
        bad += [f"{b}: aspect ratio {s['max_aspect']:.2f} > mesh.max_aspect = {case.mesh.max_aspect}"
                for b, s in summary["bodies"].items() if s["max_aspect"] > case.mesh.max_aspect]
        if summary["rim_min_elements"] < 4:
            bad.append(f"fs: only {summary['rim_min_elements']} elements through the rim (need >= 4)")
        if bad:
            raise MeshQualityError("mesh quality check failed (" + (method or "design") + ", level "
                                   + sizes.level + "): " + "; ".join(bad))
    t3 = time.perf_counter()
    teeth = _teeth_json(case, built.fs_pieces, built.fs_curves, built.cs_pieces, built.cs_curves, engaged, built)
    teeth["symmetry"] = "half" if use_half(case) else "full"
    teeth["fs"]["tip_points_s1_mm"] = tip_points_s1(fs).tolist()   # right, left tip points (the FEA's tip zones)
    write_json(out_dir / "teeth.json", teeth)
    if pictures:
        from .plots import assembly_png, closeup_png

        assembly_png(mesh, out_dir / "assembly.png", f"{case.name} {method}: FS, CS and cam meshes "
                     f"({sizes.level})")
        beta, p = assembly_poses(case, fs.zf)
        outline = sample_chain(tuple(fs.outline_s1()), 0.0157 * case.gear.m)
        c, s = math.cos(beta[0]), math.sin(beta[0])
        ass = np.stack([c * outline[:, 0] + s * outline[:, 1], -s * outline[:, 0] + c * outline[:, 1]], -1) + p[0]
        m = case.gear.m               # the frame follows the gear: ±4.1·m about the axis (±1.3 mm on dca160)
        y0 = fs.r_bore - 0.315 * m
        closeup_png(mesh, out_dir / "closeup.png", (-4.094 * m, 4.094 * m, y0, cs.radii()[1] + 1.89 * m), ass,
                    f"{case.name} {method}: FS tooth 0 / CS tooth space 0 on the major axis (as meshed)")
    t4 = time.perf_counter()
    summary["assembly_overlap"] = overlap
    summary["timings_s"] = {"checks": t1 - t0, "gmsh": t2 - t1, "statistics": t3 - t2, "pictures": t4 - t3,
                            "total": t4 - t0}
    summary["method"] = method
    summary["symmetry"] = "half" if half else "full"     # half: the half-turn mesh (meshing.halfturn)
    summary["tip_contact_patches"] = {"count": len(tips["cs"]), "radius_mm": case.mesh.patch_radius,
                                      "size_mm": sizes.h_patch, "gap_um": case.mesh.patch_gap_um}
    nt = tips["n_tip_cores"]
    summary["tip_contact_cores"] = {"count": nt, "radius_mm": case.mesh.tip_core_radius,
                                    "size_mm": sizes.h_tip, "gap_um": case.mesh.tip_core_gap_um}
    summary["flank_contact_cores"] = {"count": len(tips["cs_surface"]) - nt, "radius_mm": case.mesh.flank_core_radius,
                                      "size_mm": sizes.h_flank_core, "gap_um": case.mesh.flank_core_gap_um}
    if patches:
        summary["contact_patches"] = {k: len(v) for k, v in patches.items()}
    summary["provenance"] = provenance(case)
    write_json(out_dir / "quality.json", summary)
    return summary


def summarize(case: Case, mesh, fs: FSTooth, cs: CSRing, sizes: MeshSizes) -> dict:
    """Counts, angles, aspect ratios, exact vs meshed areas, node-on-curve distances, rim layers."""
    bodies = {n: q.body_stats(mesh, n) for n in ("fs", "cs", "cam")}
    exact = {"fs": fs.area(), "cs": cs.area(), "cam": cam_area(case)}
    for n, b in bodies.items():
        b["exact_area_mm2"] = exact[n]
        b["area_rel_error"] = (b["area_mm2"] - exact[n]) / exact[n]
    fs_pitch = [pc for pc, _, _ in fs.pitch()]
    on_curve = {}
    for grp, pieces, z in (("fs_flanks", fs_pitch, fs.zf), ("fs_root_fillets", fs_pitch, fs.zf),
                           ("fs_tips", fs_pitch, fs.zf), ("fs_roots", fs_pitch, fs.zf),
                           ("cs_flanks", cs.pieces, cs.zc), ("cs_fillets", cs.pieces, cs.zc),
                           ("cs_tips", cs.pieces, cs.zc), ("cs_bottoms", cs.pieces, cs.zc)):
        nodes = q.boundary_nodes(mesh, grp)
        on_curve[grp] = {"max_node_distance_mm": float(q.node_distance_to_ring(mesh.p[:, nodes].T, pieces, z).max()),
                         "max_sagitta_mm": q.max_sagitta(mesh, grp, pieces, z),
                         "facets": int(len(mesh.boundaries[grp]))}
    for grp, r in (("fs_bore", fs.r_bore), ("cs_outer", cs.outer_radius)):
        nodes = q.boundary_nodes(mesh, grp)
        on_curve[grp] = {"max_node_distance_mm": float(np.abs(np.hypot(*mesh.p[:, nodes]) - r).max()),
                         "facets": int(len(mesh.boundaries[grp]))}
    return {
        "level": sizes.level,
        "sizes_mm": sizes.to_dict(),
        "engagement_deg": case.mesh.engagement_deg,
        "bodies": bodies,
        "total": {"elements": int(mesh.t.shape[1]), "nodes": int(mesh.p.shape[1])},
        "boundary_on_exact_curves": on_curve,
        "rim_min_elements": q.rim_elements(mesh, fs.r_bore, fs.r_root),
        "thresholds": {"min_angle_deg": case.mesh.min_angle_deg, "max_aspect": case.mesh.max_aspect},
        "fs_geometry": {"r_bore": fs.r_bore, "r_root": fs.r_root, "r_tip": fs.r_tip, "root_fillet": fs.fillet,
                        "tip_half_angle_deg": math.degrees(fs.tip_half_angle),
                        "root_half_angle_deg": math.degrees(fs.root_half_angle)},
        "cs_geometry": {"r_min": cs.radii()[0], "r_max": cs.radii()[1], "outer_radius": cs.outer_radius},
    }
