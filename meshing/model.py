"""The gmsh model: exact curves, the three surfaces, physical groups, size fields, the mesh.

Geometry uses gmsh's built-in kernel: every Line piece is a gmsh line, every Arc a gmsh
circle arc (start, centre, end); only the cam contour is made of splines through densely
sampled exact points, spaced so that a chord between them deviates by at most the level's
``sag`` (viewing and the rigid-cam option; contact uses the analytic contour). Consecutive pieces share their end point, so each ring is one closed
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

from conjugate.geometry.curves import Arc

from . import halfturn as ht
from .chain import Labelled, closest_on_piece
from .sizes import MeshSizes, curve_size

PHYSICAL_SURFACES = ("fs", "cs", "cam")
CAM_SPLINES = 8
PHYSICAL_CURVES = ("fs_bore", "fs_flanks", "fs_root_fillets", "fs_tips", "fs_roots", "cs_flanks", "cs_fillets",
                   "cs_tips", "cs_bottoms", "cs_outer", "cam_contour")


@dataclass
class Built:
    """Tags of what was built: curve tag per labelled piece, per physical group, per surface."""

    fs_curves: list[int] = field(default_factory=list)
    cs_curves: list[int] = field(default_factory=list)
    fs_pieces: list[Labelled] = field(default_factory=list)   # the labelled piece of each fs_curves tag
    cs_pieces: list[Labelled] = field(default_factory=list)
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
    opt("Mesh.Algorithm", 5)          # Delaunay: here faster than Frontal-Delaunay and better angles
    opt("Mesh.ElementOrder", 1)
    opt("Mesh.MshFileVersion", 4.1)
    opt("Mesh.Binary", 0)
    opt("Mesh.SaveAll", 0)
    opt("Mesh.RandomSeed", 1)
    opt("Mesh.LcIntegrationPrecision", 1e-3)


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

    def half_ring(self, pieces: list, radius: float, angle: float) -> tuple[list[int], list[int], int, int, int]:
        """One half of a ring between polar angles ``angle`` and ``angle + π`` (from +Y towards +X):
        the open chain ``pieces`` from the cut at ``angle`` to the cut at ``angle + π``, the two
        radial cut lines to the circle of ``radius`` about the origin, and that circle's half as two
        quarter arcs. The second cut's points are set exactly to −(the first's), so that the second
        cut line is the first turned by π. Returns (chain curves, circle curves, cut at ``angle``
        (circle → chain), cut at ``angle + π`` (circle → chain), curve loop)."""
        p_start = np.asarray(pieces[0].p0, float)
        verts = [self.point(p.p0) for p in pieces] + [self.point(-p_start)]
        tags = []
        for i, p in enumerate(pieces):
            a, b = verts[i], verts[i + 1]
            tags.append(self.geo.addCircleArc(a, self.centre(p.center), b) if isinstance(p, Arc)
                        else self.geo.addLine(a, b))
        c = self.centre((0.0, 0.0))
        q = radius * np.array([math.sin(angle), math.cos(angle)])
        qm = radius * np.array([math.sin(angle + math.pi / 2), math.cos(angle + math.pi / 2)])
        b1, b2, bm = self.point(q), self.point(-q), self.point(qm)
        cut1, cut2 = self.geo.addLine(b1, verts[0]), self.geo.addLine(b2, verts[-1])
        arcs = [self.geo.addCircleArc(b2, c, bm), self.geo.addCircleArc(bm, c, b1)]
        loop = self.geo.addCurveLoop(tags + [-cut2] + arcs + [cut1])
        return tags, arcs, cut1, cut2, loop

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


def _ball(fld, x: float, y: float, radius: float, h_in: float, h_cap: float, growth: float) -> int:
    """Size h_in within ``radius`` of (x, y), growing linearly by ``growth`` per mm to h_cap (a
    contact patch refinement; beyond the transition layer the value is the cap, so it never
    coarsens or refines anything else in a Min)."""
    b = fld.add("Ball")
    for k, v in (("XCenter", x), ("YCenter", y), ("ZCenter", 0.0), ("Radius", radius), ("VIn", h_in),
                 ("VOut", h_cap), ("Thickness", max(h_cap - h_in, 0.0) / growth)):
        fld.setNumber(b, k, float(v))
    return b


def _surface_cores(fld, cores: list[tuple[float, float, float, float]], ring: list[tuple[int, object]],
                   h_cap: float, growth: float) -> int:
    """Size h on the outline within radius of each centre (x, y, radius, h), growing by ``growth``
    per mm away from the outline and away from the disc: Max(Min of the cores' Balls, Threshold
    on the distance to the outline curves that pass through a disc). ``ring``: (tag, piece)."""
    xy = np.array([c[:2] for c in cores], float)
    rad = np.array([c[2] for c in cores], float)
    h_min = min(c[3] for c in cores)
    near = [(t, pc.length) for t, pc in ring
            if np.any(np.linalg.norm(xy - closest_on_piece(pc, xy), axis=1) <= rad)]
    if not near:
        raise ValueError("a resolved tip-contact core touches no outline curve of its body")
    d = fld.add("Distance")
    fld.setNumbers(d, "CurvesList", [t for t, _ in near])
    # samples h_min/2 apart: a point of the outline is within h_min/4 of one, where the size is h_min
    # (capped at 20 000 per curve: on a curve longer than 10⁴·h_min the outline size grows by ≤ growth·spacing/2)
    fld.setNumber(d, "Sampling", int(min(20000, math.ceil(max(L for _, L in near) / (h_min / 2)) + 1)))
    th = fld.add("Threshold")
    fld.setNumber(th, "InField", d)
    fld.setNumber(th, "SizeMin", h_min)
    fld.setNumber(th, "SizeMax", h_cap)
    fld.setNumber(th, "DistMin", h_min / 4)
    fld.setNumber(th, "DistMax", h_min / 4 + (h_cap - h_min) / growth)
    mn = fld.add("Min")
    fld.setNumbers(mn, "FieldsList", [_ball(fld, x, y, r, h, h_cap, growth) for x, y, r, h in cores])
    mx = fld.add("Max")
    fld.setNumbers(mx, "FieldsList", [mn, th])
    return mx


def _body_field(gmsh, surface: int, curves: list[tuple[int, float, float]], sizes: MeshSizes, h_cap: float,
                patches: list[tuple[float, float, float, float]] = (),
                cores: list[tuple[float, float, float, float]] = (), ring: list[tuple[int, object]] = ()) -> int:
    """Min of Distance+Threshold fields (one per distinct curve size below the cap), the cap,
    optional contact-patch balls (x, y, radius, size) and resolved surface cores (see
    :func:`_surface_cores`; ``ring``: (tag, piece) of the body's outline), restricted to the
    body's surface and its boundary. ``curves``: (tag, length, size)."""
    fld = gmsh.model.mesh.field
    by_h: dict[float, list[tuple[int, float]]] = {}
    for tag, length, h in curves:
        if h < h_cap * (1 - 1e-9):
            by_h.setdefault(round(h, 12), []).append((tag, length))
    parts = [_threshold(fld, [t for t, _ in sel], [L for _, L in sel], h, h_cap, sizes.growth)
             for h, sel in sorted(by_h.items())]
    cap = fld.add("MathEval")
    fld.setString(cap, "F", repr(float(h_cap)))
    parts.append(cap)
    parts += [_ball(fld, x, y, r, h, h_cap, sizes.growth) for x, y, r, h in patches]
    if cores:
        parts.append(_surface_cores(fld, list(cores), list(ring), h_cap, sizes.growth))
    mn = fld.add("Min")
    fld.setNumbers(mn, "FieldsList", parts)
    rs = fld.add("Restrict")
    fld.setNumber(rs, "InField", mn)
    fld.setNumbers(rs, "SurfacesList", [surface])
    fld.setNumber(rs, "IncludeBoundary", 1)
    return rs


def build_and_mesh(path: str, fs_ring: list[Labelled], r_bore: float, cs_ring: list[Labelled], r_outer: float,
                   cam_points: np.ndarray, sizes: MeshSizes, engaged, patches: dict | None = None,
                   half: tuple[int, int] | None = None) -> Built:
    """Build the three bodies in gmsh, mesh them (linear triangles) and write ``path`` (MSH 4.1).

    ``cam_points``: (n, 2) exact points of the cam contour (mm), in order, not repeating the
    first (a multiple of CAM_SPLINES); the cam boundary is CAM_SPLINES interpolating splines
    through them.
    ``engaged(lp) -> bool`` tells which tooth curves are refined. ``patches``: optional
    {"fs": [(x, y, radius, size)], "cs": [...]} contact-patch refinements (mm), FS in its reference
    (meshed, undeformed) frame, CS in the assembled frame (see pipeline/studies/refine.py), and optional
    resolved surface cores "fs_surface", "cs_surface" of the same form (see :func:`_surface_cores`).
    ``half = (zf, zc)``: mesh one half of each ring and add its copy turned by π
    (:mod:`meshing.halfturn`), a point-symmetric mesh; None: mesh the whole rings.
    """
    import gmsh

    gmsh.initialize(interruptible=False)
    try:
        _options(gmsh)
        gmsh.model.add("swg")
        g = _Geo(gmsh)
        geo = gmsh.model.geo
        b = Built()
        fs_m, cs_m, bore, outer, cuts, loops = _ring_curves(g, b, fs_ring, r_bore, cs_ring, r_outer, half)
        cam, cut = _cam_curves(g, geo, cam_points)
        if half is None:
            s_fs = geo.addPlaneSurface([geo.addCurveLoop(b.fs_curves), geo.addCurveLoop(bore)])
            s_cs = geo.addPlaneSurface([geo.addCurveLoop(outer), geo.addCurveLoop(b.cs_curves)])
        else:
            s_fs, s_cs = geo.addPlaneSurface([loops[0]]), geo.addPlaneSurface([loops[1]])
        s_cam = geo.addPlaneSurface([geo.addCurveLoop(cam)])
        geo.synchronize()
        for c1, c2 in cuts:    # the second cut line's mesh: the first's turned by π
            gmsh.model.mesh.setPeriodic(1, [c2], [c1], ht.TURN)

        groups: dict[str, list[int]] = {name: [] for name in PHYSICAL_CURVES}
        for lp, t in zip(fs_m, b.fs_curves):
            groups[lp.group].append(t)
        for lp, t in zip(cs_m, b.cs_curves):
            groups[lp.group].append(t)
        groups["fs_bore"], groups["cs_outer"], groups["cam_contour"] = list(bore), list(outer), cam
        for name, tags in groups.items():
            if not tags:
                raise ValueError(f"physical group {name!r} would be empty")
        b.surfaces = {"fs": s_fs, "cs": s_cs, "cam": s_cam}
        b.fs_pieces, b.cs_pieces = list(fs_m), list(cs_m)
        _size_fields(gmsh, b, fs_m, cs_m, bore, r_bore, outer, r_outer, cam, cut, cam_points, sizes, engaged,
                     patches or {})
        gmsh.model.mesh.generate(2)
        surfaces = {k: [v] for k, v in b.surfaces.items()}
        if half is not None:
            _add_turned_half(gmsh, b, groups, surfaces, cuts, fs_m, cs_m, half)
        # physical tags unique across dimensions (1-3 surfaces, 4-14 curves): loaders may key by tag alone
        for i, name in enumerate(PHYSICAL_SURFACES):
            b.group_tags[name] = gmsh.model.addPhysicalGroup(2, surfaces[name], tag=1 + i, name=name)
        for i, name in enumerate(PHYSICAL_CURVES):
            b.group_tags[name] = gmsh.model.addPhysicalGroup(1, groups[name], tag=1 + len(PHYSICAL_SURFACES) + i,
                                                             name=name)
        b.groups = groups
        gmsh.write(str(path))
        return b
    finally:
        gmsh.finalize()


def _ring_curves(g: "_Geo", b: Built, fs_ring: list[Labelled], r_bore: float, cs_ring: list[Labelled],
                 r_outer: float, half: tuple[int, int] | None):
    """The FS and CS ring curves (whole rings, or one half of each cut on their cut angles), set on
    ``b``; returns (FS pieces meshed, CS pieces meshed, bore curves, outer curves, cut line pairs,
    the half rings' curve loops)."""
    if half is None:
        b.fs_curves = g.closed_chain([lp.piece for lp in fs_ring])
        bore = g.circle(r_bore)
        b.cs_curves = g.closed_chain([lp.piece for lp in cs_ring])
        outer = g.circle(r_outer)
        return fs_ring, cs_ring, bore, outer, [], ()
    zf, zc = half
    a_fs, a_cs = ht.fs_cut_angle(zf), ht.cs_cut_angle(zc)
    fs_m, cs_m = ht.half_chain(fs_ring, a_fs, zf), ht.half_chain(cs_ring, a_cs, zc)
    b.fs_curves, bore, c1, c2, fs_loop = g.half_ring([lp.piece for lp in fs_m], r_bore, a_fs)
    cuts = [(c1, c2)]
    b.cs_curves, outer, c1, c2, cs_loop = g.half_ring([lp.piece for lp in cs_m], r_outer, a_cs)
    cuts.append((c1, c2))
    return fs_m, cs_m, bore, outer, cuts, (fs_loop, cs_loop)


def _cam_curves(g: "_Geo", geo, cam_points: np.ndarray) -> tuple[list[int], list[int]]:
    """The cam contour: CAM_SPLINES interpolating splines through the exact contour points (viewing /
    rigid option only; one gmsh line per point would cost ~8 ms each in the 1D meshing). Returns
    (spline tags, index of each spline's first point, then n)."""
    cam_v = [g.point(q) for q in cam_points]
    n_v = len(cam_v)
    cut = [k * n_v // CAM_SPLINES for k in range(CAM_SPLINES)] + [n_v]
    cam = [geo.addSpline([cam_v[i % n_v] for i in range(cut[k], cut[k + 1] + 1)]) for k in range(CAM_SPLINES)]
    return cam, cut


def _size_fields(gmsh, b: Built, fs_m, cs_m, bore, r_bore: float, outer, r_outer: float, cam, cut,
                 cam_points: np.ndarray, sizes: MeshSizes, engaged, patches: dict) -> None:
    """The background size field: the minimum of the three bodies' fields (:func:`_body_field`), each
    curve's size from its group, radius and engagement (never longer than the curve itself), the
    cam's one element per contour-point spacing."""
    def sized(ring, tags, cap):
        # a curve never gets elements longer than itself (tiny root arcs between fillets)
        return [(t, lp.piece.length, min(lp.piece.length,
                                         curve_size(lp.group, getattr(lp.piece, "radius", None), engaged(lp),
                                                    sizes, cap))) for lp, t in zip(ring, tags)]

    def circle_sized(tags, group, radius, cap):
        return [(t, math.pi * radius / 2, curve_size(group, radius, False, sizes, cap)) for t in tags]

    s = b.surfaces
    f_fs = _body_field(gmsh, s["fs"], sized(fs_m, b.fs_curves, sizes.h_rim)
                       + circle_sized(bore, "fs_bore", r_bore, sizes.h_rim), sizes, sizes.h_rim,
                       patches.get("fs", ()), patches.get("fs_surface", ()),
                       [(t, lp.piece) for lp, t in zip(fs_m, b.fs_curves)])
    f_cs = _body_field(gmsh, s["cs"], sized(cs_m, b.cs_curves, sizes.h_cs_max)
                       + circle_sized(outer, "cs_outer", r_outer, sizes.h_cs_max), sizes, sizes.h_cs_max,
                       patches.get("cs", ()), patches.get("cs_surface", ()),
                       [(t, lp.piece) for lp, t in zip(cs_m, b.cs_curves)])
    seg = np.linalg.norm(np.roll(cam_points, -1, axis=0) - cam_points, axis=1)
    h_c = min(float(seg.max()), sizes.h_cam)           # one element per point spacing
    f_cam = _body_field(gmsh, s["cam"], [(t, float(seg[cut[k]:cut[k + 1]].sum()), h_c) for k, t in enumerate(cam)],
                        sizes, sizes.h_cam)
    fld = gmsh.model.mesh.field
    top = fld.add("Min")
    fld.setNumbers(top, "FieldsList", [f_fs, f_cs, f_cam])
    fld.setAsBackgroundMesh(top)


def _add_turned_half(gmsh, b: Built, groups: dict, surfaces: dict, cuts, fs_m, cs_m, half: tuple[int, int]) -> None:
    """The meshed half rings' copies turned by π (:func:`meshing.halfturn.turn_copy`), added to the
    surfaces, the physical groups, ``b``'s curves and pieces."""
    zf, zc = half
    s_fs, s_cs = b.surfaces["fs"], b.surfaces["cs"]
    ring_curves = [t for name, tags in groups.items() if name != "cam_contour" for t in tags]
    s_map, c_map = ht.turn_copy(gmsh, [s_fs, s_cs], ring_curves, cuts)
    surfaces["fs"].append(s_map[s_fs])
    surfaces["cs"].append(s_map[s_cs])
    for name in groups:
        groups[name] = groups[name] + [c_map[t] for t in groups[name] if t in c_map]
    b.fs_curves = b.fs_curves + [c_map[t] for t in b.fs_curves]
    b.cs_curves = b.cs_curves + [c_map[t] for t in b.cs_curves]
    b.fs_pieces += [ht.turned(lp, zf) for lp in fs_m]
    b.cs_pieces += [ht.turned(lp, zc) for lp in cs_m]
