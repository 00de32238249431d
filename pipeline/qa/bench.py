"""``make bench``: timings of every stage, with the accuracy each one reached.

Every benchmark is a function ``bench_<name>(case_path) -> dict`` of this module (the one bench
entry; the design search's evaluation rate is ``pipeline.optimise.search.bench``); ``main`` runs them
in pipeline order, prints each result and writes ``results/bench.json``.
Timings are wall-clock on this machine (2 cores); run with nothing else busy.
"""
from __future__ import annotations

import argparse
import dataclasses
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
    from conjugate.envelope.meshing import Meshing
    from conjugate.envelope.solver import solve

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


CONJUGATE_TARGET_S = 1.0   # the conjugate stage, both methods together, on any shipped cam


def bench_cams(case_path: str) -> dict:
    """Conjugate stage of both methods on every shipped case (cases/*.toml: the ellipse, cosine and
    four-arc cams): wall and CPU time (best of 3; CPU time is the honest figure on a shared machine),
    the tracer's counts, and the target: both methods together ≤ CONJUGATE_TARGET_S (CPU)."""
    from conjugate.envelope.solver import solve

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


def bench_backlash(case_path: str) -> dict:
    """Profile and backlash stages per design: the arc fit and tooth space, and the full-cycle
    backlash computation (seconds)."""
    from conjugate.stages.backlash import precise_zones, run_design
    from conjugate.profile.build import build_profile, fit_input
    from conjugate.envelope.solver import solve

    case = load_case(case_path)
    zones = precise_zones(case)
    out = {}
    for method in case.conjugate.methods:
        q, edge = fit_input(solve(case, method))
        t0 = time.perf_counter()
        _, ts = build_profile(case, method, q, edge)
        out[f"profile_fit_{method}_s"] = time.perf_counter() - t0
        _, _, dt = run_design(case, ts, zones)
        out[f"backlash_cycle_{method}_s"] = dt
    return out


def _tooth_space(case, method: str):
    """The design's CS tooth space: ``results/<case>/<method>/cs_profile.json`` when it exists and
    matches the case, else built in-process from the conjugate solver and the arc fit."""
    from meshing.source import load_tooth_space

    path = Path("results") / case.name / method / "cs_profile.json"
    try:
        return load_tooth_space(path, case, method), str(path)
    except (FileNotFoundError, ValueError):
        from conjugate.profile.build import build_profile, fit_input
        from conjugate.envelope.solver import solve

        return build_profile(case, method, *fit_input(solve(case, method)))[1], "computed in-process"


def bench_mesh(case_path: str, levels: tuple[str, ...] = ("coarse", "default", "fine"),
               method: str = "precise") -> dict:
    """Mesh the design once per level with :func:`meshing.build.mesh_design`, the function the mesh
    stage runs (tip-contact patches, tip and flank cores, quality checks, statistics; no pictures),
    in a temporary directory; report its timings and the element and node counts per body."""
    import tempfile

    from meshing.build import mesh_design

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


def bench_fea(case_path: str, out_root: str = "results") -> dict:
    """FEA per design on the meshes of ``results/<case>/<method>/mesh`` (``make bench-all`` builds
    them first): time per step, DOFs, Newton iterations, factorisations, peak memory. A design
    without a mesh is reported as skipped."""
    from fem.run import run_design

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


def bench_pipeline(case_path: str) -> dict:
    """End-to-end time of ``make case=…`` per stage (fresh results directory, the case's designs)."""
    import tempfile

    from pipeline.report.compare import compare
    from pipeline.run.stages import run_stages

    case = load_case(case_path)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        times = run_stages(case_path, Path(tmp) / "results")
        t1 = time.perf_counter()
        compare(Path(tmp) / "results", case)
        times["compare"] = time.perf_counter() - t1
        total = time.perf_counter() - t0
    return {"stage_seconds": times, "total_seconds": total, "target_seconds": 120.0}


def _bench_optimise(case_path: str) -> dict:
    from pipeline.optimise.search import bench

    return bench(case_path)


# the one list of benchmarks, in pipeline order (``make bench``: all but SLOW; ``make bench-all``: all)
BENCHES = [
    ("conjugate", bench_conjugate),
    ("cams", bench_cams),
    ("backlash", bench_backlash),
    ("optimise", _bench_optimise),   # evaluations per second of the design search
    ("mesh", bench_mesh),
    ("fea", bench_fea),
    ("pipeline", bench_pipeline),
]
SLOW = ("fea", "pipeline")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipeline.qa.bench")
    ap.add_argument("--case", default="cases/dca160.toml")
    ap.add_argument("--only", action="append", help="stage(s) to run")
    ap.add_argument("--all", action="store_true",
                    help="include the FEA and the end-to-end run (~35 min each at the default mesh)")
    ap.add_argument("--out", default="results/bench.json")
    args = ap.parse_args(argv)
    report = {"case": args.case, "code_version": code_version(), "source_hash": source_hash(),
              "libraries": library_versions()}
    for name, fn in BENCHES:
        if args.only and name not in args.only:
            continue
        if not args.only and not args.all and name in SLOW:
            print(f"== {name}: skipped (slow; `make bench-all` or --all runs it)")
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
