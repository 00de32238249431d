"""``python -m conjugate CASE.toml --out results``: the conjugate stage, both methods.

Writes, per method, ``results/<case>/<method>/``: conjugate.json, fs_flank.csv,
cs_conjugate.csv, meshing.png, branches.png (all atomically).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from casefile.cli import case_or_exit, stage_parser

from conjugate.profile.arcfit import MIN_POINTS
from conjugate.envelope.zones import EDGE_SEGMENTS
from conjugate.stages.conjugate_output import write_conjugate


def no_conjugate_message(case, method: str, n_valid: int, n_roots: int) -> str | None:
    """Why a conjugate result cannot feed the CS fit (None if it can): fewer than MIN_POINTS valid
    points on the flank (the tip round's and root fillet's envelopes bound the CS but are not fitted)."""
    if n_valid >= MIN_POINTS:
        return None
    d = case.dca
    return (f"{case.name}/{method}: the DCA tooth has no usable conjugate: {n_valid} valid of {n_roots} "
            f"conjugate points (the CS fit needs at least {MIN_POINTS})"
            + ("; the others are cut by other positions of the tooth" if n_roots > n_valid else "")
            + f". Check the [dca] shape (rho_a = {d.rho_a}, rho_f = {d.rho_f}, "
            f"delta = {d.delta}) against the gear (gear.w0_star = {case.gear.w0_star}).")


def main(argv: list[str] | None = None) -> int:
    ap = stage_parser("python -m conjugate", __doc__.splitlines()[0])
    ap.add_argument("--method", action="append", choices=("precise", "approximate"),
                    help="method(s) to run (default: the case's conjugate.methods)")
    args = ap.parse_args(argv)
    case = case_or_exit(args.case)
    from conjugate.envelope.solver import solve

    for method in args.method or case.conjugate.methods:
        t0 = time.perf_counter()
        res = solve(case, method)
        dt = time.perf_counter() - t0
        names = np.array(res.flank.segment_names, dtype=object)[res.points()["segment"].astype(int)]
        n_valid = int(np.sum(~np.isin(names, EDGE_SEGMENTS)))   # the flank's points: the CS is fitted to them
        why = no_conjugate_message(case, method, n_valid, sum(len(b.u) for b in res.branches))
        if why:   # nothing is written for this method, and an older result is withdrawn
            (Path(args.out) / case.name / method / "conjugate.json").unlink(missing_ok=True)
            print(f"error: {why}", file=sys.stderr)
            return 2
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
