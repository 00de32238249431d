"""Load ``model.msh`` into scikit-fem with named subdomains and boundaries.

``load(path)`` reads the MSH 4.1 file with meshio, keeps the linear triangles (the FEA
uses ElementVector(ElementTriP2()) on them), drops nodes no triangle uses, and attaches
every physical group by name: surfaces as ``mesh.subdomains[name]`` (element indices),
curves as ``mesh.boundaries[name]`` (facet indices, matched exactly by their node pair).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .model import PHYSICAL_CURVES, PHYSICAL_SURFACES


def _read(path: Path):
    import meshio

    m = meshio.read(str(path))
    phys = m.cell_data.get("gmsh:physical")
    if phys is None:
        raise ValueError(f"{path}: no gmsh:physical cell data (not a gmsh mesh with physical groups)")
    names = {(int(v[1]), int(v[0])): k for k, v in m.field_data.items()}   # (dim, tag) → name
    tri, tri_tag, lin, lin_tag = [], [], [], []
    for block, tags in zip(m.cells, phys):
        if block.type == "triangle":
            tri.append(block.data), tri_tag.append(tags)
        elif block.type == "line":
            lin.append(block.data), lin_tag.append(tags)
        elif block.type not in ("vertex",):
            raise ValueError(f"{path}: unexpected cell type {block.type!r} (the mesh must be linear triangles)")
    if not tri:
        raise ValueError(f"{path}: no triangles")
    return (m.points[:, :2], np.concatenate(tri), np.concatenate(tri_tag),
            np.concatenate(lin) if lin else np.zeros((0, 2), int),
            np.concatenate(lin_tag) if lin_tag else np.zeros(0, int), names)


def load(path: str | Path):
    """(skfem.MeshTri1 with ``subdomains``/``boundaries`` by physical name, info dict).

    info: ``teeth`` (the side file ``teeth.json`` beside the mesh, if present), ``groups``
    (physical name → gmsh tag) and ``path``.
    """
    from skfem import MeshTri1

    path = Path(path)
    pts, tri, tri_tag, lin, lin_tag, names = _read(path)
    used = np.unique(tri)
    remap = np.full(len(pts), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    p = np.ascontiguousarray(pts[used].T)
    t = np.ascontiguousarray(remap[tri].T)
    mesh = MeshTri1(p, t)
    subdomains = {}
    for name in PHYSICAL_SURFACES:
        tag = next((tg for (d, tg), n in names.items() if d == 2 and n == name), None)
        if tag is None:
            raise ValueError(f"{path}: physical surface {name!r} missing")
        subdomains[name] = np.nonzero(tri_tag == tag)[0].astype(np.int64)
    # facets by sorted node pair: key = i·N + j
    n = mesh.p.shape[1]
    f = np.sort(mesh.facets, axis=0).astype(np.int64)
    fkey = f[0] * n + f[1]
    order = np.argsort(fkey)
    boundaries = {}
    for name in PHYSICAL_CURVES:
        tag = next((tg for (d, tg), nm in names.items() if d == 1 and nm == name), None)
        if tag is None:
            raise ValueError(f"{path}: physical curve {name!r} missing")
        e = remap[lin[lin_tag == tag]]
        if np.any(e < 0):
            raise ValueError(f"{path}: curve {name!r} has nodes outside every triangle")
        e = np.sort(e, axis=1)
        key = e[:, 0] * n + e[:, 1]
        pos = np.searchsorted(fkey, key, sorter=order)
        idx = order[np.clip(pos, 0, len(order) - 1)]
        if np.any(fkey[idx] != key):
            raise ValueError(f"{path}: curve {name!r} has edges that are not triangle edges")
        boundaries[name] = np.sort(idx)
    mesh = mesh.with_subdomains(subdomains).with_boundaries(boundaries)
    side = path.parent / "teeth.json"
    info = {"path": str(path), "groups": {nm: tg for (d, tg), nm in names.items()},
            "teeth": json.loads(side.read_text()) if side.is_file() else None}
    return mesh, info
