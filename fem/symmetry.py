"""The half-turn symmetry of the gear pair: solve on one half, u(−X) = −u(X).

The two-lobe cam contour, the torque on the CS about the gear centre and both rings (zf, zc even)
are unchanged by the turn R_π: X → −X, and the frictionless linear-elastic contact problem has a
unique solution up to what the constraints hold, so u(R_π X) = R_π u(X) = −u(X). On a mesh whose
nodes are mapped onto themselves by R_π (``mesh.symmetry = "half"``, :mod:`meshing.halfturn`),
tying every node j to its partner i, u_j = −u_i (:meth:`fem.constraints.ConstraintBuilder.tie`),
leaves the unknowns of one half: the factorised system has half the size. Contact search, residual
and stresses still run on the whole ring (the tie makes them exactly symmetric), so every output is
that of the full model.

The rigid ring of θ_cs (the CS outer circle, or the whole CS when ``cs_model = "rigid"``) is
already symmetric (u = θ·(−Y, X)) and is left out of the pairs.
"""
from __future__ import annotations

import numpy as np


def turn_partners(X: np.ndarray, rel_tol: float = 1e-9) -> np.ndarray | None:
    """For nodes X (2, n), the index of the node at −X for every node, or None when some node has
    none within ``rel_tol`` of the largest coordinate (the set is not point-symmetric)."""
    from scipy.spatial import cKDTree

    if X.shape[1] == 0:
        return None
    d, j = cKDTree(X.T).query(-X.T)
    if d.max() > rel_tol * float(np.abs(X).max()):
        return None
    return j


def half_turn_pairs(X: np.ndarray, nodes_by_body: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray] | None:
    """(slaves, masters): P2 node indices with X[:, slave] = −X[:, master], one pair per partner
    couple (the lower index the master), within each body's node set; None when a node of some
    set has no partner in it (the mesh is not point-symmetric)."""
    sl, ms = [], []
    for nodes in nodes_by_body:
        nodes = np.asarray(nodes)
        if nodes.size == 0:
            continue
        j = turn_partners(X[:, nodes])
        if j is None or np.any(j[j] != np.arange(nodes.size)) or np.any(j == np.arange(nodes.size)):
            return None
        k = np.flatnonzero(np.arange(nodes.size) < j)
        ms.append(nodes[k])
        sl.append(nodes[j[k]])
    if not ms:
        return None
    return np.concatenate(sl), np.concatenate(ms)
