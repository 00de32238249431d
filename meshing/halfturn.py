"""A point-symmetric mesh: one half of each ring meshed, the other half its copy turned by π.

The two-lobe cam, the torque on the CS and both rings (zf, zc even) are unchanged by the turn
R_π: X → −X about the gear centre, so the solution has u(−X) = −u(X). The FEA uses that to solve
on one half (:mod:`fem.symmetry`); it needs a mesh whose node set is mapped onto itself by R_π.
Here each ring is cut by two radial lines at polar angles a and a + π near the minor axis (where
no tooth is in contact), the half between them is meshed by gmsh, the second cut line's mesh
being the first's turned (``setPeriodic``), and the mesh of that half is copied turned by π into
discrete gmsh entities whose nodes on the cut lines are the first half's own: a conforming mesh of
the whole ring whose every copied node sits at −X of its original (exact negation; read back from
the ASCII mesh file, partners agree to 7e-12 mm on coarse dca160).

Polar angles here are measured from +Y towards +X (:mod:`meshing.chain`). Cut positions: the FS
through the middle of the root arc nearest the minor axis (+X), the CS through the middle of the
CS tooth nearest it (a vertex of the tooth-space chain, which runs tip middle to tip middle).
"""
from __future__ import annotations

import math

import numpy as np

from conjugate.geometry.curves import Arc

from .chain import Labelled

TURN = [-1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]  # R_π, 4×4 by row


class SymmetryError(ValueError):
    """The ring cannot be meshed as two halves turned by π."""


def polar(xy) -> float:
    """Polar angle of a point (rad), from +Y towards +X, in (−π, π]."""
    return math.atan2(float(xy[0]), float(xy[1]))


def use_half(case) -> bool:
    """Whether the case's mesh is the half-turn one (``mesh.symmetry``; 'auto': even tooth counts
    and a point-symmetric cam)."""
    s = case.mesh.symmetry
    if s == "auto":
        g = case.gear
        return g.zf % 2 == 0 and g.zc % 2 == 0 and case.neutral.is_point_symmetric(g.t / 2)
    return s == "half"


def fs_cut_angle(zf: int) -> float:
    """Polar angle (rad) of the FS cut: the middle of the root arc after tooth k = ⌊zf/4⌋ (tooth k's
    axis is at 2πk/zf, its root arc ends at tooth k + 1)."""
    return 2 * math.pi * (zf // 4 + 0.5) / zf


def cs_cut_angle(zc: int) -> float:
    """Polar angle (rad) of the CS cut: the middle of the CS tooth between tooth spaces k − 1 and
    k, k = ⌊zc/4⌋ + 1 (space k's chain starts at 2π(k − ½)/zc)."""
    return 2 * math.pi * (zc // 4 + 0.5) / zc


def _split_arc(pc: Arc, psi: float) -> tuple[Arc, Arc]:
    """An arc about the origin cut at polar angle psi (rad, from +Y towards +X)."""
    th = math.pi / 2 - psi      # arc angles run from +X towards +Y
    lo, hi = sorted((pc.theta0, pc.theta1))
    th += 2 * math.pi * math.ceil((lo - th) / (2 * math.pi))
    if not lo < th < hi:
        raise SymmetryError(f"the cut at {math.degrees(psi):.6f}° does not fall inside the arc")
    return Arc(pc.center, pc.radius, pc.theta0, th), Arc(pc.center, pc.radius, th, pc.theta1)


def half_chain(ring: list[Labelled], angle: float, z: int) -> list[Labelled]:
    """The pieces of a closed ring chain (increasing polar angle, tooth k's pieces turned by 2πk/z)
    from polar angle ``angle`` to ``angle + π``: whole teeth, and at each end either a chain vertex
    that lies on the cut (within 1e-9 mm) or the part of an arc about the origin the cut splits.

    Raises :class:`SymmetryError` when z is odd (the half is then not a whole number of teeth) or
    the cut meets a piece that is neither a vertex nor an arc about the origin."""
    if z % 2:
        raise SymmetryError(f"{z} teeth: a half-turn copy needs an even tooth count")
    per = len(ring) // z
    if per * z != len(ring):
        raise SymmetryError("the ring is not z copies of one tooth")
    n = len(ring)
    k0 = int(math.floor(angle * z / (2 * math.pi)))     # the pitch that holds the cut (or ends on it)
    tol = 1e-9

    def find(psi: float, lo: int):
        for i in range(lo, lo + 2 * per):
            pc = ring[i % n].piece
            if math.hypot(*pc.p0) * abs(math.sin(polar(pc.p0) - psi)) <= tol and math.cos(polar(pc.p0) - psi) > 0:
                return i, None
            if isinstance(pc, Arc) and math.hypot(*pc.center) <= tol:
                d0 = (polar(pc.p0) - psi + math.pi) % (2 * math.pi) - math.pi
                d1 = (polar(pc.p1) - psi + math.pi) % (2 * math.pi) - math.pi
                eps = tol / pc.radius     # a cut within 1e-9 mm of an end is that end's vertex
                if d0 < -eps and d1 > eps and d1 - d0 < math.pi:
                    return i, _split_arc(pc, psi)
        raise SymmetryError(f"no vertex and no arc about the centre at the cut {math.degrees(psi):.4f}°")

    i0, split0 = find(angle, k0 * per)
    i1, split1 = find(angle + math.pi, (k0 + z // 2) * per)
    out = []
    if split0 is not None:
        lp = ring[i0 % n]
        out.append(Labelled(split0[1], lp.group, lp.role, lp.tooth))
        i0 += 1
    out += [ring[i % n] for i in range(i0, i1)]
    if split1 is not None:
        lp = ring[i1 % n]
        out.append(Labelled(split1[0], lp.group, lp.role, lp.tooth))
    return out


def turned(lp: Labelled, z: int) -> Labelled:
    """The labelled piece of the other half: the tooth index shifted by z/2 (the piece itself is
    only a label here; its mesh is the turned copy)."""
    return Labelled(lp.piece, lp.group, lp.role, (lp.tooth + z // 2) % z)


def turn_copy(gmsh, surfaces: list[int], curves: list[int], cuts: list[tuple[int, int]]) -> tuple[dict, dict]:
    """Add to the current gmsh model the mesh of ``surfaces`` and ``curves`` turned by π about the
    origin, as discrete entities: ({surface: copy}, {curve: copy}).

    ``cuts``: (cut line, its turned partner) pairs of curve tags whose meshes are turned copies of
    each other (``setPeriodic``); a copied node that falls on a cut line is the partner's existing
    node, so the whole ring is one conforming mesh. Every other node of a surface's closure gets a
    new node at exactly −X, owned by the surface's copy; element orientation is kept (a turn)."""
    mesh = gmsh.model.mesh
    tags, xyz, _ = mesh.getNodes()
    tags = np.asarray(tags, dtype=np.int64)
    xyz = np.asarray(xyz, float).reshape(-1, 3)
    X = np.zeros((int(tags.max()) + 1, 3))
    X[tags] = xyz
    new = np.zeros(int(tags.max()) + 1, dtype=np.int64)      # node tag → tag of its turned image
    # the cut lines: the image of a node on one is the node at −X on its partner
    from scipy.spatial import cKDTree

    cut_nodes = []
    for a, b in cuts:
        for c in (a, b):
            t, _, _ = mesh.getNodes(1, c, includeBoundary=True)
            cut_nodes.append(np.asarray(t, dtype=np.int64))
    cut_nodes = np.unique(np.concatenate(cut_nodes)) if cut_nodes else np.zeros(0, np.int64)
    if cut_nodes.size:
        tree = cKDTree(X[cut_nodes, :2])
        d, j = tree.query(-X[cut_nodes, :2])
        scale = float(np.abs(X[cut_nodes, :2]).max())
        if d.max() > 1e-9 * scale:
            bad = cut_nodes[np.argmax(d)]
            raise SymmetryError(f"the cut lines' meshes are not turned copies: node at {X[bad, :2].tolist()} "
                                f"has no partner within {d.max():.3g} mm")
        new[cut_nodes] = cut_nodes[j]
    next_node = int(mesh.getMaxNodeTag()) + 1
    next_elem = int(mesh.getMaxElementTag()) + 1
    s_map, c_map = {}, {}
    for s in surfaces:
        t, _, _ = mesh.getNodes(2, s, includeBoundary=True)
        t = np.unique(np.asarray(t, dtype=np.int64))
        fresh = t[new[t] == 0]
        new[fresh] = np.arange(next_node, next_node + fresh.size)
        next_node += fresh.size
        s2 = gmsh.model.addDiscreteEntity(2)
        coords = -X[fresh]
        coords[:, 2] = 0.0
        mesh.addNodes(2, s2, new[fresh].tolist(), coords.ravel().tolist())
        etypes, _, enodes = mesh.getElements(2, s)
        for et, en in zip(etypes, enodes):
            en = new[np.asarray(en, dtype=np.int64)]
            if np.any(en == 0):
                raise SymmetryError("a surface element uses a node outside the surface's closure")
            n_el = en.size // mesh.getElementProperties(et)[3]
            mesh.addElementsByType(s2, et, list(range(next_elem, next_elem + n_el)), en.tolist())
            next_elem += n_el
        s_map[s] = s2
    for c in curves:
        etypes, _, enodes = mesh.getElements(1, c)
        c2 = gmsh.model.addDiscreteEntity(1)
        for et, en in zip(etypes, enodes):
            en = new[np.asarray(en, dtype=np.int64)]
            if np.any(en == 0):
                raise SymmetryError(f"curve {c}: a node that belongs to no copied surface")
            n_el = en.size // mesh.getElementProperties(et)[3]
            mesh.addElementsByType(c2, et, list(range(next_elem, next_elem + n_el)), en.tolist())
            next_elem += n_el
        c_map[c] = c2
    return s_map, c_map
