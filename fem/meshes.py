"""Small gmsh meshes for the validation problems (rings, half disc on a flat, plates, sectors), mm.

Each builder writes a gmsh 4.1 ``.msh`` (linear triangles, physical groups) and reads it back with
:func:`fem.model.load_msh`, so the validation also exercises the loader used for the gear model.
"""
from __future__ import annotations

import math
import tempfile
from pathlib import Path

import gmsh
import numpy as np

from .model import Model, from_arrays, load_msh


def _start(name: str):
    if not gmsh.isInitialized():
        gmsh.initialize(interruptible=False)
    gmsh.clear()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.option.setNumber("Mesh.MaxNumThreads1D", 1)
    gmsh.option.setNumber("Mesh.MaxNumThreads2D", 1)
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    gmsh.model.add(name)


def _finish(bodies: tuple[str, ...]) -> Model:
    gmsh.model.mesh.generate(2)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "m.msh"
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.write(str(path))
        gmsh.clear()
        return load_msh(path, bodies)


def _ring_entities(r_in: float, r_out: float, h: float, cx: float = 0.0, cy: float = 0.0):
    occ = gmsh.model.occ
    outer = occ.addDisk(cx, cy, 0, r_out, r_out)
    inner = occ.addDisk(cx, cy, 0, r_in, r_in)
    out, _ = occ.cut([(2, outer)], [(2, inner)])
    occ.synchronize()
    s = out[0][1]
    curves = [c[1] for c in gmsh.model.getBoundary([(2, s)], oriented=False)]
    radii = {}
    for c in curves:
        bb = gmsh.model.getBoundingBox(1, c)
        radii[c] = 0.5 * (bb[3] - bb[0])
    cin = [c for c in curves if abs(radii[c] - r_in) < 1e-6 * r_out]
    cout = [c for c in curves if abs(radii[c] - r_out) < 1e-6 * r_out]
    return s, cin, cout


def ring(r_in: float, r_out: float, h: float, name: str = "ring", h_in: float | None = None) -> Model:
    """Annulus r_in < r < r_out with element size h (h_in on the bore); groups: body ``name``,
    curves ``{name}_in`` and ``{name}_out``."""
    _start(name)
    s, cin, cout = _ring_entities(r_in, r_out, h)
    gmsh.model.addPhysicalGroup(2, [s], name=name)
    gmsh.model.addPhysicalGroup(1, cin, name=f"{name}_in")
    gmsh.model.addPhysicalGroup(1, cout, name=f"{name}_out")
    gmsh.option.setNumber("Mesh.MeshSizeMax", h)
    if h_in is not None:
        f = gmsh.model.mesh.field
        d = f.add("Distance")
        f.setNumbers(d, "CurvesList", cin)
        f.setNumber(d, "Sampling", 2000)
        th = f.add("Threshold")
        f.setNumber(th, "InField", d)
        f.setNumber(th, "SizeMin", h_in)
        f.setNumber(th, "SizeMax", h)
        f.setNumber(th, "DistMin", 0.0)
        f.setNumber(th, "DistMax", r_out - r_in)
        f.setAsBackgroundMesh(th)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    return _finish((name,))


def two_rings(a: float, b_in: float, b_out: float, c: float, h: float, h_fit: float | None = None) -> Model:
    """Inner ring a < r < b_out and outer ring b_in < r < c (b_out > b_in: interference);
    bodies ``inner``, ``outer``; curves ``inner_in``, ``inner_out``, ``outer_in``, ``outer_out``.
    Element size h, h_fit on the fitted surfaces."""
    _start("shrink")
    s1, i1, o1 = _ring_entities(a, b_out, h)
    s2, i2, o2 = _ring_entities(b_in, c, h)
    gmsh.model.addPhysicalGroup(2, [s1], name="inner")
    gmsh.model.addPhysicalGroup(2, [s2], name="outer")
    for n, cs in (("inner_in", i1), ("inner_out", o1), ("outer_in", i2), ("outer_out", o2)):
        gmsh.model.addPhysicalGroup(1, cs, name=n)
    gmsh.option.setNumber("Mesh.MeshSizeMax", h)
    if h_fit is not None:
        f = gmsh.model.mesh.field
        d = f.add("Distance")
        f.setNumbers(d, "CurvesList", o1 + i2)
        f.setNumber(d, "Sampling", 2000)
        th = f.add("Threshold")
        f.setNumber(th, "InField", d)
        f.setNumber(th, "SizeMin", h_fit)
        f.setNumber(th, "SizeMax", h)
        f.setNumber(th, "DistMin", 0.0)
        f.setNumber(th, "DistMax", 0.5 * (c - a))
        f.setAsBackgroundMesh(th)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    return _finish(("inner", "outer"))


def half_disc(R: float, h_far: float, h_contact: float, zone: float) -> Model:
    """Lower half disc of radius R centred at (0, R) (touches y = 0 at the origin); flat top on
    y = R. Element size h_contact within ``zone`` of the bottom point. Groups: ``disc``,
    ``disc_arc``, ``disc_top``."""
    _start("hertz")
    occ = gmsh.model.occ
    c = occ.addPoint(0, R, 0)
    p1 = occ.addPoint(-R, R, 0)
    p0 = occ.addPoint(0, 0, 0)
    p2 = occ.addPoint(R, R, 0)
    a1 = occ.addCircleArc(p1, c, p0)
    a2 = occ.addCircleArc(p0, c, p2)
    top = occ.addLine(p2, p1)
    loop = occ.addCurveLoop([a1, a2, top])
    s = occ.addPlaneSurface([loop])
    occ.synchronize()
    gmsh.model.addPhysicalGroup(2, [s], name="disc")
    gmsh.model.addPhysicalGroup(1, [a1, a2], name="disc_arc")
    gmsh.model.addPhysicalGroup(1, [top], name="disc_top")
    f = gmsh.model.mesh.field
    d = f.add("Distance")
    f.setNumbers(d, "PointsList", [p0])
    th = f.add("Threshold")
    f.setNumber(th, "InField", d)
    f.setNumber(th, "SizeMin", h_contact)
    f.setNumber(th, "SizeMax", h_far)
    f.setNumber(th, "DistMin", zone)
    f.setNumber(th, "DistMax", zone + 4 * h_far)
    f.setAsBackgroundMesh(th)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    return _finish(("disc",))


def rectangle(w: float, h: float, size: float) -> Model:
    """Rectangle [0, w]×[0, h], unstructured; groups ``plate``, ``plate_boundary``."""
    _start("rect")
    occ = gmsh.model.occ
    s = occ.addRectangle(0, 0, 0, w, h)
    occ.synchronize()
    gmsh.model.addPhysicalGroup(2, [s], name="plate")
    gmsh.model.addPhysicalGroup(1, [c[1] for c in gmsh.model.getBoundary([(2, s)], oriented=False)],
                                name="plate_boundary")
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)
    return _finish(("plate",))


def sectors(dalpha: float, r_cs_out: float = 12.0, h: float = 0.25) -> Model:
    """Two annular sectors: 'fs' over 10 < r < 12 mm and polar angles [0, 0.3] rad, 'cs' over
    10 < r < r_cs_out and [−0.3, −dalpha]. Their facing radial edges ('fs_flank', 'cs_flank') are
    dalpha apart (a gap r·sin(dalpha) at radius r; dalpha < 0: overlap); curves 'fs_in', 'fs_outer',
    'cs_in', 'cs_outer' are the arcs. Element size h."""
    _start("sectors")
    geo = gmsh.model.geo
    c = geo.addPoint(0, 0, 0)
    groups = {}
    for name, a0, a1, r1 in (("fs", 0.0, 0.3, 12.0), ("cs", -0.3, -dalpha, r_cs_out)):
        p = [geo.addPoint(r * math.cos(a), r * math.sin(a), 0, h) for r, a in
             ((10.0, a0), (r1, a0), (r1, a1), (10.0, a1))]
        lines = [geo.addLine(p[0], p[1]), geo.addCircleArc(p[1], c, p[2]),
                 geo.addLine(p[2], p[3]), geo.addCircleArc(p[3], c, p[0])]
        s = geo.addPlaneSurface([geo.addCurveLoop(lines)])
        groups[name] = (s, lines[0] if name == "fs" else lines[2], lines[1], lines[3])
    geo.synchronize()
    for name, (s, flank, outer, inner) in groups.items():
        gmsh.model.addPhysicalGroup(2, [s], name=name)
        gmsh.model.addPhysicalGroup(1, [flank], name=f"{name}_flank")
        gmsh.model.addPhysicalGroup(1, [outer], name=f"{name}_outer")
        gmsh.model.addPhysicalGroup(1, [inner], name=f"{name}_in")
    gmsh.option.setNumber("Mesh.MeshSizeMax", h)
    return _finish(("fs", "cs"))


def polar_ring(r_in: float, r_out: float, n_r: int, n_t: int, name: str = "fs") -> Model:
    """A structured annulus: n_r layers of n_t cells, each cut into two triangles; the nodes on
    circles, node k of a circle at polar angle 2πk/n_t from +Y towards +X (n_t even: point-
    symmetric up to sin/cos round-off, n_t a multiple of 4: nodes on both axes). Groups: body
    ``name``, curves ``{name}_in`` and ``{name}_out``; no gmsh (the node positions are exact)."""
    r = np.linspace(r_in, r_out, n_r + 1)
    t = 2 * np.pi * np.arange(n_t) / n_t
    R, TH = np.meshgrid(r, t, indexing="ij")
    p = np.stack([R.ravel() * np.sin(TH.ravel()), R.ravel() * np.cos(TH.ravel())])
    i, k = np.meshgrid(np.arange(n_r), np.arange(n_t), indexing="ij")
    i, k = i.ravel(), k.ravel()
    a, b = i * n_t + k, i * n_t + (k + 1) % n_t
    c, d = (i + 1) * n_t + (k + 1) % n_t, (i + 1) * n_t + k
    tri = np.concatenate([np.stack([a, b, c]), np.stack([a, c, d])], axis=1)
    kk = np.arange(n_t)
    ring_in = np.stack([kk, (kk + 1) % n_t])
    ring_out = n_r * n_t + ring_in
    return from_arrays(p, tri, np.zeros(tri.shape[1]), (name,), {f"{name}_in": ring_in, f"{name}_out": ring_out})


def strip(length: float, height: float, nx: int, ny: int, name: str = "beam") -> Model:
    """A structured rectangle [0, length] × [0, height] of nx × ny cells, each cut into two
    triangles (no gmsh). Groups: body ``name``, curves ``{name}_left`` (x = 0) and ``{name}_right``
    (x = length)."""
    x = np.linspace(0.0, length, nx + 1)
    y = np.linspace(0.0, height, ny + 1)
    X, Y = np.meshgrid(x, y, indexing="ij")
    p = np.stack([X.ravel(), Y.ravel()])
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    i, j = i.ravel(), j.ravel()
    a, b = i * (ny + 1) + j, (i + 1) * (ny + 1) + j
    c, d = b + 1, a + 1
    tri = np.concatenate([np.stack([a, b, c]), np.stack([a, c, d])], axis=1)
    jj = np.arange(ny)
    left = np.stack([jj, jj + 1])
    right = nx * (ny + 1) + left
    return from_arrays(p, tri, np.zeros(tri.shape[1]), (name,), {f"{name}_left": left, f"{name}_right": right})
