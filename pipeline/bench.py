"""``make bench``: timings of every stage, with the accuracy each one reached.

Each stage package offers ``bench(case_path) -> dict``; this module calls the
ones that exist, prints one table per stage, and writes ``results/bench.json``.
Timings are wall-clock on this machine (2 cores); run with nothing else busy.
"""
from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import math
import time
from pathlib import Path

import numpy as np

from casefile import load_case
from casefile.output import library_versions, code_version, source_hash, write_json


def _best_of(fn, repeat: int = 3) -> tuple[float, object]:
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def bench_conjugate(case_path: str) -> dict:
    """Conjugate stage, both methods: time (best of 3) and the accuracy reached.

    Accuracy = max normalised meshing-equation residual of the reported points and the
    largest zone-bound shift when the seeding grids are doubled (the convergence check).
    """
    from conjugate.envelope import Meshing
    from conjugate.solver import solve

    case = load_case(case_path)
    solve(case, "precise")  # warm-up (imports, caches)
    out = {}
    for method in ("precise", "approximate"):
        t, res = _best_of(lambda: solve(case, method))
        mesh = Meshing(res.flank, res.kinematics, 1)
        p = res.points()
        resid = float(np.max(np.abs(mesh.f(p["u"], p["x"])))) if len(p["u"]) else 0.0
        cj = dataclasses.replace(case.conjugate, n_flank=2 * case.conjugate.n_flank - 1,
                                 n_wg=2 * case.conjugate.n_wg - 1)
        t2, fine = _best_of(lambda: solve(dataclasses.replace(case, conjugate=cj), method), repeat=1)
        shift = max((abs(a - b) for za, zb in zip(res.zones, fine.zones)
                     for a, b in zip(za.x_deg, zb.x_deg)), default=float("nan"))
        out[method] = {"seconds": t, "seconds_doubled_grid": t2, "points": int(len(p["u"])),
                       "max_residual": resid, "bound_shift_doubled_deg": shift,
                       "zones": [list(z.x_deg) for z in res.zones if z.flank == "right"]}
    out["seconds_both"] = out["precise"]["seconds"] + out["approximate"]["seconds"]
    return out


CONJUGATE_TARGET_S = 1.0   # issue 18: the conjugate stage, both methods together, on any shipped cam


def bench_cams(case_path: str) -> dict:
    """Conjugate stage of both methods on every shipped case (cases/*.toml: the ellipse, cosine and
    four-arc cams): wall and CPU time (best of 3; CPU time is the honest figure on a shared machine),
    the tracer's counts, and the target: both methods together ≤ CONJUGATE_TARGET_S (CPU)."""
    from conjugate.solver import solve

    out = {"target_s": CONJUGATE_TARGET_S, "cases": {}}
    for path in sorted(Path(case_path).resolve().parent.glob("*.toml")):
        case = load_case(path)
        solve(case, "precise")  # warm-up: imports, the cam's tables
        row = {"cam": case.cam.shape}
        for method in ("precise", "approximate"):
            wall, cpu, res = math.inf, math.inf, None
            for _ in range(3):
                t0, c0 = time.perf_counter(), time.process_time()
                res = solve(case, method)
                wall, cpu = min(wall, time.perf_counter() - t0), min(cpu, time.process_time() - c0)
            tr = res.trace.to_dict()
            row[method] = {"seconds": wall, "cpu_seconds": cpu,
                           "zones": [list(z.x_deg) for z in res.zones if z.flank == "right"],
                           "tracer": {k: v for k, v in tr.items() if k != "events"},
                           "tracer_events": len(tr["events"])}
        row["both_cpu_seconds"] = row["precise"]["cpu_seconds"] + row["approximate"]["cpu_seconds"]
        row["meets_target"] = row["both_cpu_seconds"] <= CONJUGATE_TARGET_S
        out["cases"][case.name] = row
    out["all_meet_target"] = all(r["meets_target"] for r in out["cases"].values())
    return out


STAGES = [
    ("conjugate", "pipeline.bench:bench_conjugate"),
    ("cams", "pipeline.bench:bench_cams"),
    ("backlash", "conjugate.bench_backlash:bench"),
    ("optimise", "pipeline.optimise:bench"),   # evaluations per second of the design search
    ("mesh", "meshing.bench:bench"),
    ("fea", "fem.bench:bench"),
    ("pipeline", "pipeline.bench_e2e:bench"),
]


SLOW = ("fea", "pipeline")


def _load(spec: str):
    mod, _, fn = spec.partition(":")
    try:
        return getattr(importlib.import_module(mod), fn)
    except (ImportError, AttributeError):
        return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipeline.bench")
    ap.add_argument("--case", default="cases/dca160.toml")
    ap.add_argument("--only", action="append", help="stage(s) to run")
    ap.add_argument("--all", action="store_true",
                    help="include the FEA and the end-to-end run (~35 min each at the default mesh)")
    ap.add_argument("--out", default="results/bench.json")
    args = ap.parse_args(argv)
    report = {"case": args.case, "code_version": code_version(), "source_hash": source_hash(),
              "libraries": library_versions()}
    for name, spec in STAGES:
        if args.only and name not in args.only:
            continue
        if not args.only and not args.all and name in SLOW:
            print(f"== {name}: skipped (slow; `make bench-all` or --all runs it)")
            continue
        fn = _load(spec)
        if fn is None:
            print(f"== {name}: no bench available")
            continue
        print(f"== {name}", flush=True)
        t0 = time.perf_counter()
        res = fn(args.case)
        res.setdefault("bench_wall_seconds", time.perf_counter() - t0)
        report[name] = res
        print(json.dumps(res, indent=2, default=float))
    write_json(Path(args.out), report)
    print(f"bench report -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
