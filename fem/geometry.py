"""Curved (quadratic) boundaries reconstructed from the linear mesh.

A linear mesh of a curved body is a polygon: between two boundary vertices the chord lies inside
the curve by the sagitta h²/(8R). For contact that is a roughness (0.5 µm on a 0.7 mm flank arc at
h = 0.05 mm) far above the effects measured (backlash is a fraction of a µm), and two polygons that
do not share vertices (a shrink fit) produce a saw-tooth pressure. So every boundary facet gets a
curved midside node: the boundary is walked with the body on the left, and the facet's midpoint is
put on the circle through the facet and one neighbour vertex — on the side whose curvature agrees
best with the next triplet on that side (so that a facet at the junction of a line and an arc takes
the curvature of its own piece). Corners (turning angle > ``corner_deg``) are never crossed. Arcs and
lines are reproduced exactly; the elements become isoparametric P2 (skfem MeshTri2).
"""
from __future__ import annotations

import numpy as np


def _curv(P1, P2, P3):
    """Signed curvature of the circle through three points (2, n) (1/mm, > 0 turning left)."""
    a, b, c = P2 - P1, P3 - P2, P3 - P1
    cr = a[0] * b[1] - a[1] * b[0]
    return 2.0 * cr / (np.hypot(*a) * np.hypot(*b) * np.hypot(*c))


def curved_midpoints(p: np.ndarray, t: np.ndarray, facets: np.ndarray, f2t: np.ndarray,
                     corner_deg: float = 20.0) -> np.ndarray:
    """(2, nfacets) midside node positions: chord midpoints inside, arc midpoints on the boundary."""
    mid = 0.5 * (p[:, facets[0]] + p[:, facets[1]])
    bf = np.flatnonzero(f2t[1] < 0)
    if bf.size == 0:
        return mid
    a, b = facets[0, bf].copy(), facets[1, bf].copy()
    el = t[:, f2t[0, bf]]
    third = el.sum(axis=0) - a - b
    d, e = p[:, b] - p[:, a], p[:, third] - p[:, a]
    flip = d[0] * e[1] - d[1] * e[0] < 0
    a[flip], b[flip] = b[flip], a[flip]  # body on the left of a → b
    nv = p.shape[1]
    out_of = -np.ones(nv, dtype=np.int64)  # boundary facet (local index) starting at a vertex
    in_of = -np.ones(nv, dtype=np.int64)
    out_of[a] = np.arange(bf.size)
    in_of[b] = np.arange(bf.size)
    nxt, prv = out_of[b], in_of[a]
    ok = (nxt >= 0) & (prv >= 0)
    nxt, prv = np.where(ok, nxt, np.arange(bf.size)), np.where(ok, prv, np.arange(bf.size))
    A, B = p[:, a], p[:, b]
    Z, C = p[:, a[prv]], p[:, b[nxt]]
    Y, D = p[:, a[prv[prv]]], p[:, b[nxt[nxt]]]

    def turn(P, Q, R):
        u, v = Q - P, R - Q
        return np.degrees(np.abs(np.arctan2(u[0] * v[1] - u[1] * v[0], u[0] * v[0] + u[1] * v[1])))

    left_ok = ok & (turn(Z, A, B) < corner_deg)
    right_ok = ok & (turn(A, B, C) < corner_deg)
    kl, kr = _curv(Z, A, B), _curv(A, B, C)
    kl2 = np.where(left_ok & (turn(Y, Z, A) < corner_deg), _curv(Y, Z, A), np.inf)
    kr2 = np.where(right_ok & (turn(B, C, D) < corner_deg), _curv(B, C, D), np.inf)
    use_left = left_ok & (~right_ok | (np.abs(kl - kl2) <= np.abs(kr - kr2)))
    kap = np.where(use_left, kl, np.where(right_ok, kr, 0.0))
    L = np.hypot(*(B - A))
    x = np.clip(0.5 * kap * L, -0.999, 0.999)
    sag = np.where(np.abs(kap) > 1e-14, (1 - np.sqrt(1 - x**2)) / np.where(kap == 0, 1, kap), 0.0)
    nr = np.stack([(B - A)[1], -(B - A)[0]]) / L  # right of a → b: outward
    mid[:, bf] = 0.5 * (A + B) + sag * nr
    return mid
