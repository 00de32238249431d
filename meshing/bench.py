"""``bench(case_path) -> dict``: meshing time and element counts per level (called by ``make bench``).

For each level, the precise design's three bodies are meshed once in a temporary directory by the
mesh stage's own function (contact patches and cores included, so the time is the production
mesh's), and the FS, CS and cam element counts reported.
The CS tooth space is read from ``results/<case>/precise/cs_profile.json`` when it exists and
matches the case, else built in-process from the conjugate solver and the arc fit.
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

from casefile import load_case


def _tooth_space(case, method: str):
    from .source import load_tooth_space

    path = Path("results") / case.name / method / "cs_profile.json"
    try:
        return load_tooth_space(path, case, method), str(path)
    except (FileNotFoundError, ValueError):
        import numpy as np

        from conjugate.cs_profile import build_profile
        from conjugate.solver import solve

        pts = solve(case, method).points()
        q = np.stack([pts["x2"], pts["y2"]], -1)
        q = q[np.argsort(-q[:, 1], kind="stable")]
        return build_profile(case, method, q)[1], "computed in-process"


def bench(case_path: str, levels: tuple[str, ...] = ("coarse", "default", "fine"), method: str = "precise") -> dict:
    """Mesh the design once per level with :func:`meshing.build.mesh_design`, the function the mesh
    stage runs (tip-contact patches, tip and flank cores, quality checks, statistics; no pictures),
    in a temporary directory; report its timings and the element and node counts per body."""
    from .build import mesh_design

    case = load_case(case_path)
    ts, src = _tooth_space(case, method)
    out = {"case": case.name, "method": method, "cs_profile": src, "levels": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for lv in levels:
            t0 = time.perf_counter()
            q = mesh_design(case, ts, Path(tmp) / lv, method, lv, pictures=False)
            wall = time.perf_counter() - t0
            b = q["bodies"]
            out["levels"][lv] = {
                "gmsh_s": q["timings_s"]["gmsh"], "checks_s": q["timings_s"]["checks"],
                "statistics_s": q["timings_s"]["statistics"], "wall_s": wall,
                "elements": {k: v["elements"] for k, v in b.items()},
                "nodes": {k: v["nodes"] for k, v in b.items()},
                "min_angle_deg": {k: v["min_angle_deg"] for k, v in b.items()},
                "tip_cores": q["tip_contact_cores"]["count"], "flank_cores": q["flank_contact_cores"]["count"],
                "target_default_s": 10.0 if lv == "default" else None,
            }
    return out


if __name__ == "__main__":
    import json
    import sys

    print(json.dumps(bench(sys.argv[1] if len(sys.argv) > 1 else "cases/dca160.toml"), indent=1))
