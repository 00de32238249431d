"""The gmsh model: exact curves, the three surfaces, physical groups, size fields, the mesh.

Geometry uses gmsh's built-in kernel: every Line piece is a gmsh line, every Arc a gmsh
circle arc (start, centre, end); only the cam contour is a set of interpolating splines
through densely sampled exact points (viewing and the rigid-cam option; contact uses the
analytic contour). Consecutive pieces share their end point, so each ring is one closed
curve loop.

Sizes come only from fields (points, curvature and boundary extension are switched off):
per body, a Min of Distance+Threshold fields (engaged flanks, engaged fillets, all tooth
curves, and sagitta-limited sizes per arc radius), a constant cap (FS: h_rim; CS: h_cs_max),
restricted to that body's surface so the overlapping bodies do not refine each other.
One thread, fixed options: the same input gives a byte-identical file.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from conjugate.curves import Arc

from .chain import Labelled
from .sizes import MeshSizes

PHYSICAL_SURFACES = ("fs", "cs", "cam")
PHYSICAL_CURVES = ("fs_bore", "fs_flanks", "fs_root_fillets", "fs_tips", "fs_roots", "cs_flanks", "cs_fillets",
                   "cs_tips", "cs_bottoms", "cs_outer", "cam_contour")


@dataclass
class Built:
    """Tags of what was built: curve tag per labelled piece, per physical group, per surface."""

    fs_curves: list[int] = field(default_factory=list)
    cs_curves: list[int] = field(default_factory=list)
    groups: dict[str, list[int]] = field(default_factory=dict)
    group_tags: dict[str, int] = field(default_factory=dict)
    surfaces: dict[str, int] = field(default_factory=dict)


def _options(gmsh) -> None:
    opt = gmsh.option.setNumber
    opt("General.Terminal", 0)
    opt("General.Verbosity", 1)
    opt("General.NumThreads", 1)
    for k in ("Mesh.MaxNumThreads1D", "Mesh.MaxNumThreads2D", "Mesh.MaxNumThreads3D"):
        opt(k, 1)
    opt("Mesh.MeshSizeExtendFromBoundary", 0)
    opt("Mesh.MeshSizeFromPoints", 0)
    opt("Mesh.MeshSizeFromCurvature", 0)
    opt("Mesh.Algorithm", 6)          # Frontal-Delaunay
    opt("Mesh.ElementOrder", 1)
    opt("Mesh.MshFileVersion", 4.1)
    opt("Mesh.Binary", 0)
    opt("Mesh.SaveAll", 0)
    opt("Mesh.RandomSeed", 1)


class _Geo:
    """Points and curves in gmsh.model.geo, one shared centre per distinct centre coordinate."""

    def __init__(self, gmsh):
        self.geo = gmsh.model.geo
        self.centres: dict[tuple[float, float], int] = {}

    def point(self, xy) -> int:
        return self.geo.addPoint(float(xy[0]), float(xy[1]), 0.0)

    def centre(self, c) -> int:
        key = (float(c[0]), float(c[1]))
        if key not in self.centres:
            self.centres[key] = self.point(key)
        return self.centres[key]

    def closed_chain(self, pieces: list) -> list[int]:
        """Curves of a closed chain of pieces; vertex i is the start of piece i."""
        verts = [self.point(p.p0) for p in pieces]
        n = len(pieces)
        tags = []
        for i, p in enumerate(pieces):
            a, b = verts[i], verts[(i + 1) % n]
            if isinstance(p, Arc):
                tags.append(self.geo.addCircleArc(a, self.centre(p.center), b))
            else:
                tags.append(self.geo.addLine(a, b))
        return tags

    def circle(self, radius: float) -> list[int]:
        """A full circle about the origin as four quarter arcs (counter-clockwise from +X)."""
        c = self.centre((0.0, 0.0))
        pts = [self.point((radius * math.cos(k * math.pi / 2), radius * math.sin(k * math.pi / 2)))
               for k in range(4)]
        return [self.geo.addCircleArc(pts[k], c, pts[(k + 1) % 4]) for k in range(4)]


def _threshold(fld, curves: list[int], lengths: list[float], h_min: float, h_max: float,
               growth: float) -> int:
    """Distance to ``curves`` → size h_min on them growing by ``growth`` per mm up to h_max."""
    d = fld.add("Distance")
    fld.setNumbers(d, "CurvesList", curves)
    spacing = h_min / 2.0
    fld.setNumber(d, "Sampling", int(min(2000, max(20, math.ceil(max(lengths) / spacing) + 1))))
    th = fld.add("Threshold")
    fld.setNumber(th, "InField", d)
    fld.setNumber(th, "SizeMin", h_min)
    fld.setNumber(th, "SizeMax", max(h_max, h_min))
    fld.setNumber(th, "DistMin", spacing)
    fld.setNumber(th, "DistMax", spacing + max(h_max - h_min, 0.0) / growth)
    return th


def _body_field(gmsh, surface: int, items: list[tuple[Labelled, int]], engaged, fine_groups: tuple[str, ...],
                fillet_groups: tuple[str, ...], sizes: MeshSizes, h_cap: float) -> int:
    """Min of the body's fields, restricted to its surface (and its boundary)."""
    fld = gmsh.model.mesh.field
    parts = []

    def add(sel, h):
        if sel:
            parts.append(_threshold(fld, [t for _, t in sel], [lp.piece.length for lp, _ in sel], h, h_cap,
                                    sizes.growth))

    teeth = [(lp, t) for lp, t in items]
    add(teeth, sizes.h_tooth)
    add([(lp, t) for lp, t in items if lp.group in fine_groups and engaged(lp)], sizes.h_flank)
    add([(lp, t) for lp, t in items if lp.group in fillet_groups and engaged(lp)], sizes.h_fillet)
    # sagitta limit on every small arc, grouped by radius (all teeth are copies)
    by_r: dict[float, list] = {}
    for lp, t in items:
        if isinstance(lp.piece, Arc):
            by_r.setdefault(round(lp.piece.radius, 9), []).append((lp, t))
    for r, sel in sorted(by_r.items()):
        h = math.sqrt(8.0 * r * sizes.sag)
        if h < min(h_cap, sizes.h_tooth):
            add(sel, h)
    cap = fld.add("MathEval")
    fld.setString(cap, "F", repr(float(h_cap)))
    parts.append(cap)
    mn = fld.add("Min")
    fld.setNumbers(mn, "FieldsList", parts)
    rs = fld.add("Restrict")
    fld.setNumber(rs, "InField", mn)
    fld.setNumbers(rs, "SurfacesList", [surface])
    fld.setNumber(rs, "IncludeBoundary", 1)
    return rs


def build_and_mesh(path: str, fs_ring: list[Labelled], r_bore: float, cs_ring: list[Labelled], r_outer: float,
                   cam_points: list[np.ndarray], sizes: MeshSizes, engaged) -> Built:
    """Build the three bodies in gmsh, mesh them (linear triangles) and write ``path`` (MSH 4.1).

    ``cam_points``: the cam contour as a list of open point arrays (mm), consecutive arrays
    sharing end points, the last ending at the first's start; one spline each.
    ``engaged(lp) -> bool`` tells which tooth curves are refined.
    """
    import gmsh

    gmsh.initialize(interruptible=False)
    try:
        _options(gmsh)
        gmsh.model.add("swg")
        g = _Geo(gmsh)
        geo = gmsh.model.geo
        b = Built()
        b.fs_curves = g.closed_chain([lp.piece for lp in fs_ring])
        bore = g.circle(r_bore)
        b.cs_curves = g.closed_chain([lp.piece for lp in cs_ring])
        outer = g.circle(r_outer)
        # cam: splines through exact points
        first = g.point(cam_points[0][0])
        prev = first
        cam = []
        for k, pts in enumerate(cam_points):
            tags = [prev] + [g.point(q) for q in pts[1:-1]]
            last = first if k == len(cam_points) - 1 else g.point(pts[-1])
            cam.append(geo.addSpline(tags + [last]))
            prev = last
        s_fs = geo.addPlaneSurface([geo.addCurveLoop(b.fs_curves), geo.addCurveLoop(bore)])
        s_cs = geo.addPlaneSurface([geo.addCurveLoop(outer), geo.addCurveLoop(b.cs_curves)])
        s_cam = geo.addPlaneSurface([geo.addCurveLoop(cam)])
        geo.synchronize()

        groups: dict[str, list[int]] = {name: [] for name in PHYSICAL_CURVES}
        for lp, t in zip(fs_ring, b.fs_curves):
            groups[lp.group].append(t)
        for lp, t in zip(cs_ring, b.cs_curves):
            groups[lp.group].append(t)
        groups["fs_bore"], groups["cs_outer"], groups["cam_contour"] = bore, outer, cam
        for name, tags in groups.items():
            if not tags:
                raise ValueError(f"physical group {name!r} would be empty")
        b.surfaces = {"fs": s_fs, "cs": s_cs, "cam": s_cam}
        for name in PHYSICAL_SURFACES:
            b.group_tags[name] = gmsh.model.addPhysicalGroup(2, [b.surfaces[name]], name=name)
        for name in PHYSICAL_CURVES:
            b.group_tags[name] = gmsh.model.addPhysicalGroup(1, groups[name], name=name)
        b.groups = groups

        f_fs = _body_field(gmsh, s_fs, list(zip(fs_ring, b.fs_curves)), engaged, ("fs_flanks",),
                           ("fs_root_fillets",), sizes, sizes.h_rim)
        f_cs = _body_field(gmsh, s_cs, list(zip(cs_ring, b.cs_curves)), engaged, ("cs_flanks",),
                           ("cs_fillets",), sizes, sizes.h_cs_max)
        fld = gmsh.model.mesh.field
        cam_c = fld.add("MathEval")
        fld.setString(cam_c, "F", repr(float(sizes.h_cam)))
        f_cam = fld.add("Restrict")
        fld.setNumber(f_cam, "InField", cam_c)
        fld.setNumbers(f_cam, "SurfacesList", [s_cam])
        fld.setNumber(f_cam, "IncludeBoundary", 1)
        top = fld.add("Min")
        fld.setNumbers(top, "FieldsList", [f_fs, f_cs, f_cam])
        fld.setAsBackgroundMesh(top)
        gmsh.model.mesh.generate(2)
        gmsh.write(str(path))
        return b
    finally:
        gmsh.finalize()
