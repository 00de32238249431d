"""Result files: VTU fields (meshio, quadratic triangles) and the summary JSON (atomic writes)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from casefile.output import atomic_path, provenance, write_json

from .model import Model


def triangle6_cells(model: Model) -> np.ndarray:
    """(ne, 6) VTK quadratic-triangle connectivity: vertices, then midpoints of edges 01, 12, 20."""
    m = model.mesh
    nv = m.nvertices
    f = np.sort(m.facets, axis=0).astype(np.int64)
    key = f[0] * nv + f[1]
    order = np.argsort(key)
    sk = key[order]
    cols = [m.t[0], m.t[1], m.t[2]]
    for a, b in ((0, 1), (1, 2), (2, 0)):
        lo, hi = np.minimum(m.t[a], m.t[b]), np.maximum(m.t[a], m.t[b])
        cols.append(nv + order[np.searchsorted(sk, lo.astype(np.int64) * nv + hi)])
    return np.stack(cols, axis=1)


def write_vtu(path: str | Path, model: Model, fields: dict) -> Path:
    """Write displacement, stresses, von Mises, σ1, body id and contact pressure at the P2 nodes."""
    import meshio

    X = model.node_coords()
    pts = np.column_stack([X.T, np.zeros(X.shape[1])])
    body = np.full(X.shape[1], -1, dtype=np.int32)
    for i, name in enumerate(model.body_names):
        body[model.body_nodes(name)] = i
    U, S = fields["U"], fields["S"]
    point_data = {
        "displacement": np.column_stack([U.T, np.zeros(U.shape[1])]),
        "sigma_xx": S[0], "sigma_yy": S[1], "tau_xy": S[2],
        "von_mises": fields["vm"], "sigma_1": fields["s1"], "sigma_2": fields["s2"],
        "body_id": body, "contact_pressure": fields["pressure"],
    }
    mesh = meshio.Mesh(pts, [("triangle6", triangle6_cells(model))], point_data=point_data,
                       cell_data={"body_id": [model.body.astype(np.int32)]})
    path = Path(path)
    with atomic_path(path) as tmp:
        meshio.write(str(tmp), mesh, file_format="vtu")
    return path


def write_summary(path: str | Path, case, method: str, body: dict) -> Path:
    """summary.json: provenance + method + the step results (only called after success)."""
    return write_json(path, {**provenance(case), "method": method, **body})
