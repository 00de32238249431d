"""Timing of the profile and backlash stages: ``bench(case_path) -> dict`` (seconds)."""
from __future__ import annotations

import time

import numpy as np


def bench(case_path: str) -> dict:
    from casefile import load_case

    from .backlash_stage import precise_zones, run_design
    from .cs_profile import build_profile
    from .solver import solve

    case = load_case(case_path)
    zones = precise_zones(case)
    out = {}
    for method in case.conjugate.methods:
        p = solve(case, method).points()
        q = np.column_stack([p["x2"], p["y2"]])
        t0 = time.perf_counter()
        _, ts = build_profile(case, method, q)
        out[f"profile_fit_{method}_s"] = time.perf_counter() - t0
        _, _, dt = run_design(case, ts, zones)
        out[f"backlash_cycle_{method}_s"] = dt
    return out


if __name__ == "__main__":
    import sys
    print(bench(sys.argv[1] if len(sys.argv) > 1 else "cases/dca160.toml"))
