"""``bench(case_path) -> dict``: meshing time and element counts per level (called by ``make bench``).

For each level, the precise design's three bodies are built and meshed once in a temporary
directory (gmsh only, then the statistics), and the FS, CS and cam element counts reported.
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
    from .build import cam_points, engaged_predicate, prepare
    from .loader import load
    from .model import build_and_mesh
    from .quality import body_stats
    from .sizes import sizes_for

    case = load_case(case_path)
    ts, src = _tooth_space(case, method)
    t0 = time.perf_counter()
    fs, cs, _ = prepare(case, ts)
    t_checks = time.perf_counter() - t0
    out = {"case": case.name, "method": method, "cs_profile": src, "checks_s": t_checks, "levels": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for lv in levels:
            sizes = sizes_for(case, fs.root_fillet.length, lv)
            path = Path(tmp) / f"{lv}.msh"
            t1 = time.perf_counter()
            build_and_mesh(str(path), fs.ring(), fs.r_bore, cs.ring(), cs.outer_radius, cam_points(case, sizes.sag),
                           sizes, engaged_predicate(case))
            t2 = time.perf_counter()
            mesh, _ = load(path)
            stats = {b: body_stats(mesh, b) for b in ("fs", "cs", "cam")}
            out["levels"][lv] = {
                "gmsh_s": t2 - t1, "load_and_stats_s": time.perf_counter() - t2,
                "elements": {b: s["elements"] for b, s in stats.items()},
                "nodes": {b: s["nodes"] for b, s in stats.items()},
                "min_angle_deg": {b: s["min_angle_deg"] for b, s in stats.items()},
                "target_default_s": 10.0 if lv == "default" else None,
            }
    return out


if __name__ == "__main__":
    import json
    import sys

    print(json.dumps(bench(sys.argv[1] if len(sys.argv) > 1 else "cases/dca160.toml"), indent=1))
