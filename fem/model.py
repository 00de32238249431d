"""A P2 vector finite element model on a linear gmsh triangle mesh.

The mesh is read with meshio (gmsh 4.1, mm). Only the triangles of the physical surfaces asked for
are kept (the rigid cam's surface is for viewing only), nodes are renumbered compactly, and every
physical curve becomes a set of mesh facets. The displacement space is
``ElementVector(ElementTriP2())``; its DOFs are interleaved (x, y) per node, vertex nodes first, then
one node per facet (the facet midpoint).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from skfem import Basis, ElementTriP2, ElementVector, MeshTri1, MeshTri2

from .geometry import curved_midpoints


@dataclass
class Model:
    """Mesh, basis and labels of a multi-body plane model.

    Attributes
    ----------
    mesh : skfem.MeshTri2 (mm): the linear mesh with curved boundary facets (:mod:`fem.geometry`)
    basis : vector P2 basis on ``mesh``
    body : (nelements,) int, index into ``body_names``
    body_names : names of the bodies (physical surface names)
    facets : physical curve name → (nf,) mesh facet indices
    """

    mesh: MeshTri2
    basis: Basis
    body: np.ndarray
    body_names: tuple[str, ...]
    facets: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def ndof(self) -> int:
        return self.basis.N

    def body_elements(self, name: str) -> np.ndarray:
        return np.flatnonzero(self.body == self.body_names.index(name))

    def body_nodes(self, name: str) -> np.ndarray:
        """Indices of the P2 nodes (vertex nodes, then nverts + facet) of one body."""
        el = self.body_elements(name)
        verts = np.unique(self.mesh.t[:, el])
        facs = np.unique(self.mesh.t2f[:, el])
        return np.concatenate([verts, self.mesh.nvertices + facs])

    def node_dofs(self, nodes: np.ndarray) -> np.ndarray:
        """(2, n) global DOFs (x row, y row) of P2 nodes (vertex index or nverts + facet index)."""
        nodes = np.asarray(nodes)
        nv = self.mesh.nvertices
        out = np.empty((2, nodes.size), dtype=np.int64)
        isv = nodes < nv
        out[:, isv] = self.basis.nodal_dofs[:, nodes[isv]]
        out[:, ~isv] = self.basis.facet_dofs[:, nodes[~isv] - nv]
        return out

    def node_coords(self) -> np.ndarray:
        """(2, nverts + nfacets) reference coordinates of all P2 nodes (mm)."""
        return self.mesh.doflocs

    def facet_nodes(self, name: str) -> np.ndarray:
        """P2 nodes (vertices and midpoints) of a facet group."""
        f = self.facets[name]
        return np.unique(np.concatenate([self.mesh.facets[:, f].ravel(), self.mesh.nvertices + f]))

    def stats(self) -> dict:
        m = self.mesh
        h = np.linalg.norm(m.p[:, m.facets[0]] - m.p[:, m.facets[1]], axis=0)
        return {"nodes_p1": int(m.nvertices), "elements": int(m.nelements), "dofs": int(self.ndof),
                "elements_per_body": {n: int(np.sum(self.body == i)) for i, n in enumerate(self.body_names)},
                "h_min_mm": float(h.min()), "h_max_mm": float(h.max()), "h_mean_mm": float(h.mean())}


def from_arrays(p: np.ndarray, t: np.ndarray, body: np.ndarray, body_names, lines: dict[str, np.ndarray],
                curved: bool = True) -> Model:
    """Build a :class:`Model` from points (2, n), triangles (3, ne), body ids and named line segments.

    ``curved``: boundary facets get curved midside nodes (isoparametric P2, :mod:`fem.geometry`).

    ``lines[name]`` is (2, nseg) vertex pairs; each must be a facet of the mesh.
    """
    lin = MeshTri1(np.ascontiguousarray(p, dtype=float), np.ascontiguousarray(t, dtype=np.int64))
    mid = curved_midpoints(lin.p, lin.t, lin.facets, lin.f2t) if curved else \
        0.5 * (lin.p[:, lin.facets[0]] + lin.p[:, lin.facets[1]])
    mesh = MeshTri2(np.hstack([lin.p, mid]), lin.t)
    basis = Basis(mesh, ElementVector(ElementTriP2()))
    f = np.sort(mesh.facets, axis=0)
    nv = mesh.nvertices
    key = f[0].astype(np.int64) * nv + f[1]
    order = np.argsort(key)
    skey = key[order]
    facets = {}
    for name, seg in lines.items():
        s = np.sort(np.asarray(seg, dtype=np.int64), axis=0)
        k = s[0] * nv + s[1]
        pos = np.searchsorted(skey, k)
        pos = np.minimum(pos, skey.size - 1)
        ok = skey[pos] == k
        if not ok.all():
            raise ValueError(f"curve group '{name}': {np.sum(~ok)} segments are not mesh facets")
        facets[name] = order[pos]
    return Model(mesh, basis, np.asarray(body, dtype=np.int64), tuple(body_names), facets)


def load_msh(path: str | Path, bodies: tuple[str, ...], curved: bool = True) -> Model:
    """Read a gmsh 4.1 mesh: triangles of the physical surfaces ``bodies``, every physical curve.

    Raises ValueError naming the missing group if a body is absent.
    """
    import meshio

    msh = meshio.read(str(path))
    names = {int(tag): (name, int(dim)) for name, (tag, dim) in
             ((n, v[:2]) for n, v in msh.field_data.items())}
    phys = msh.cell_data.get("gmsh:physical")
    if phys is None:
        raise ValueError(f"{path}: no physical groups")
    tris, tbody, lines = [], [], {}
    surf = {n: tag for tag, (n, d) in names.items() if d == 2}
    for b in bodies:
        if b not in surf:
            raise ValueError(f"{path}: physical surface '{b}' missing (have {sorted(surf)})")
    for block, tags in zip(msh.cells, phys):
        tags = np.asarray(tags)
        if block.type == "triangle":
            for i, b in enumerate(bodies):
                sel = tags == surf[b]
                if sel.any():
                    tris.append(block.data[sel])
                    tbody.append(np.full(sel.sum(), i))
        elif block.type == "line":
            for tag in np.unique(tags):
                n, d = names.get(int(tag), (None, None))
                if d == 1:
                    lines.setdefault(n, []).append(block.data[tags == tag])
    t = np.vstack(tris)
    body = np.concatenate(tbody)
    used = np.unique(t)
    remap = -np.ones(msh.points.shape[0], dtype=np.int64)
    remap[used] = np.arange(used.size)
    p = msh.points[used, :2].T
    # orient triangles counter-clockwise
    t = remap[t].T
    a = p[:, t[1]] - p[:, t[0]]
    c = p[:, t[2]] - p[:, t[0]]
    neg = a[0] * c[1] - a[1] * c[0] < 0
    t[1, neg], t[2, neg] = t[2, neg].copy(), t[1, neg].copy()
    seg = {}
    for n, blocks in lines.items():
        s = remap[np.vstack(blocks)].T
        if (s < 0).any():
            continue  # curve of a body not kept (e.g. the cam contour)
        seg[n] = s
    return from_arrays(p, t, body, bodies, seg, curved)
