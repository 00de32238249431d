"""``python -m conjugate CASE.toml --out results``: the conjugate stage, both methods.

Writes, per method, ``results/<case>/<method>/``: conjugate.json, fs_flank.csv,
cs_conjugate.csv, meshing.png, branches.png (all atomically).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from casefile import CaseError, load_case

from .output import write_conjugate


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m conjugate", description=__doc__.splitlines()[0])
    ap.add_argument("case", help="case file (TOML)")
    ap.add_argument("--out", default="results", help="results root (default: results)")
    ap.add_argument("--method", action="append", choices=("precise", "approximate"),
                    help="method(s) to run (default: the case's conjugate.methods)")
    args = ap.parse_args(argv)
    try:
        case = load_case(args.case)
    except CaseError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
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
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
