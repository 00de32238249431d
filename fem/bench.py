"""``bench(case_path) -> dict`` for ``make bench``: time per step and design, DOFs, Newton
iterations, factorisations, peak memory. Meshes are taken from ``results/<case>/<method>/mesh``;
a design without a mesh is reported as skipped (the mesh stage's bench builds them)."""
from __future__ import annotations

import time
from pathlib import Path

from casefile import load_case

from .run import run_design


def bench(case_path: str, out_root: str = "results") -> dict:
    case = load_case(case_path)
    out = {}
    for method in case.conjugate.methods:
        mesh = Path(out_root) / case.name / method / "mesh" / "model.msh"
        if not mesh.is_file():
            out[method] = {"skipped": f"no mesh at {mesh}"}
            continue
        t0 = time.perf_counter()
        s = run_design(case, method, out_root, pictures=False)
        conv = s["convergence"]["total"]
        out[method] = {
            "seconds_total": time.perf_counter() - t0,
            "seconds": s["timings_s"],
            "newton_per_increment": {st: [r.get("iterations") for r in s["steps"][st]["increments"]]
                                     for st in ("assembly", "load")},
            "dofs": s["model"]["mesh_stats"]["dofs"],
            "newton_iterations": conv["newton_iterations"],
            "factorizations": conv["linear_factorizations"],
            "factor_time_s": conv["linear_factor_time_s"],
            "krylov_iterations": conv["linear_krylov_iterations"],
            "peak_rss_MB": s["memory_peak_rss_MB"],
            "target_s": 60.0,
        }
    return out
