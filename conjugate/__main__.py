"""``python -m conjugate CASE.toml --out results``: the conjugate stage, both methods.

Writes, per method, ``results/<case>/<method>/``: conjugate.json, fs_flank.csv,
cs_conjugate.csv, meshing.png, branches.png (all atomically).
"""
from __future__ import annotations

import time
from pathlib import Path

from casefile.cli import case_or_exit, stage_parser

from .output import write_conjugate


def main(argv: list[str] | None = None) -> int:
    ap = stage_parser("python -m conjugate", __doc__.splitlines()[0])
    ap.add_argument("--method", action="append", choices=("precise", "approximate"),
                    help="method(s) to run (default: the case's conjugate.methods)")
    args = ap.parse_args(argv)
    case = case_or_exit(args.case)
    from .solver import solve

    for method in args.method or case.conjugate.methods:
        t0 = time.perf_counter()
        res = solve(case, method)
        dt = time.perf_counter() - t0
        out = write_conjugate(res, Path(args.out) / case.name / method, seconds=dt)
        print(f"[conjugate] {case.name}/{method}: {dt:.2f} s -> {out}")
        for z in res.zones:
            if z.flank == "right":
                print(f"    zone {z.x_deg[0]:9.4f}° .. {z.x_deg[1]:9.4f}°  ends {z.ends[0]}/{z.ends[1]}"
                      f"  segments {'+'.join(z.segments)}")
        for z in res.edge_zones:
            if z.flank == "right":
                print(f"    edge  {z.x_deg[0]:9.4f}° .. {z.x_deg[1]:9.4f}°  ends {z.ends[0]}/{z.ends[1]}"
                      f"  segments {'+'.join(z.segments)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
