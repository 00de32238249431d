"""End-to-end time of ``make case=…`` per stage (fresh results directory, both designs)."""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

from casefile import load_case

from .stages import run_stages


def bench(case_path: str) -> dict:
    case = load_case(case_path)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        times = run_stages(case_path, Path(tmp) / "results")
        from .compare import compare

        t1 = time.perf_counter()
        compare(Path(tmp) / "results", case)
        times["compare"] = time.perf_counter() - t1
        total = time.perf_counter() - t0
    return {"stage_seconds": times, "total_seconds": total, "target_seconds": 120.0}
