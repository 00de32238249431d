"""Mesh statistics and checks, all vectorised over elements and nodes.

Aspect ratio of a triangle: R / (2 r) (circumradius over twice the inradius), 1 for the
equilateral triangle, = abc(a + b + c) / (16 A²).
"""
from __future__ import annotations

import math

import numpy as np

from .chain import distance_to_chain, polar_angle


def triangle_measures(p: np.ndarray, t: np.ndarray) -> dict[str, np.ndarray]:
    """Areas (mm²), all three angles (deg, shape (3, M)) and aspect ratios of triangles."""
    x = p[:, t]                                        # (2, 3, M)
    e = [x[:, (i + 2) % 3] - x[:, (i + 1) % 3] for i in range(3)]   # edge opposite vertex i
    L = np.array([np.hypot(*ei) for ei in e])          # (3, M)
    area = 0.5 * np.abs(e[1][0] * e[2][1] - e[1][1] * e[2][0])
    cosang = np.array([(L[(i + 1) % 3] ** 2 + L[(i + 2) % 3] ** 2 - L[i] ** 2) / (2 * L[(i + 1) % 3] * L[(i + 2) % 3])
                       for i in range(3)])
    ang = np.degrees(np.arccos(np.clip(cosang, -1, 1)))
    aspect = L[0] * L[1] * L[2] * L.sum(0) / (16 * area**2)
    return {"area": area, "angles": ang, "aspect": aspect}


def body_stats(mesh, name: str) -> dict:
    t = mesh.t[:, mesh.subdomains[name]]
    m = triangle_measures(mesh.p, t)
    amin = m["angles"].min(0)
    return {"elements": int(t.shape[1]), "nodes": int(len(np.unique(t))), "area_mm2": float(m["area"].sum()),
            "min_angle_deg": float(amin.min()), "mean_min_angle_deg": float(amin.mean()),
            "max_aspect": float(m["aspect"].max()),
            "mean_aspect": float(m["aspect"].mean())}


def boundary_nodes(mesh, name: str) -> np.ndarray:
    return np.unique(mesh.facets[:, mesh.boundaries[name]])


def node_distance_to_ring(xy: np.ndarray, pitch_pieces, z: int) -> np.ndarray:
    """Distance of points (N, 2) to a ring of z copies of one pitch's pieces (mm).

    Each point is turned back into the pitch of its polar angle (and of both neighbours,
    to cover points on pitch boundaries), then measured against the exact pieces.
    """
    step = 2 * math.pi / z
    k = np.rint(polar_angle(xy) / step)
    best = np.full(len(xy), np.inf)
    for dk in (-1, 0, 1):
        ang = (k + dk) * step
        c, s = np.cos(-ang), np.sin(-ang)
        loc = np.stack([c * xy[:, 0] + s * xy[:, 1], -s * xy[:, 0] + c * xy[:, 1]], -1)
        best = np.minimum(best, distance_to_chain(pitch_pieces, loc))
    return best


def rim_elements(mesh, r_bore: float, r_root: float, n_lines: int = 720, n_pts: int = 400) -> int:
    """Fewest FS triangles crossed by a radial segment from the bore to the root circle.

    ``n_lines`` segments over the full circle (offset half a step from the axes), each sampled at
    ``n_pts`` interior points; each point is located in its triangle (matplotlib TriFinder).
    """
    from matplotlib.tri import Triangulation

    t = mesh.t[:, mesh.subdomains["fs"]]
    tri = Triangulation(mesh.p[0], mesh.p[1], t.T)
    finder = tri.get_trifinder()
    th = (np.arange(n_lines) + 0.5) * 2 * np.pi / n_lines
    r = r_bore + (r_root - r_bore) * (np.arange(n_pts) + 0.5) / n_pts
    x = np.sin(th)[:, None] * r[None, :]
    y = np.cos(th)[:, None] * r[None, :]
    idx = finder(x.ravel(), y.ravel()).reshape(x.shape)
    if np.any(idx < 0):
        raise ValueError("rim sample outside the FS mesh")
    s = np.sort(idx, axis=1)
    counts = 1 + np.count_nonzero(np.diff(s, axis=1), axis=1)
    return int(counts.min())


def max_sagitta(mesh, name: str, pitch_pieces, z: int) -> float:
    """Largest distance (mm) from the midpoint of a boundary edge of group ``name`` to the exact curve."""
    f = mesh.facets[:, mesh.boundaries[name]]
    mid = 0.5 * (mesh.p[:, f[0]] + mesh.p[:, f[1]]).T
    return float(node_distance_to_ring(mid, pitch_pieces, z).max())
