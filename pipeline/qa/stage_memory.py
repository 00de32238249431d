"""Peak memory of the conjugate and backlash stages against their sizes: the measurements behind the
estimate :mod:`casefile.budget` refuses a case with (``docs/benchmarks.md``, "Stage memory").

``python -m pipeline.qa.stage_memory [--quick] [--out DIR]`` prints one Markdown table row per run and
the fitted models.

Each run is the stage's own command line (``python -m conjugate CASE --out DIR``, ``python -m
conjugate.stages.backlash …``) in a child process; its peak resident set size is what the kernel
reports when the child ends (``os.wait4``, ``ru_maxrss``). The sizes:

- conjugate stage (both methods): the seed grid of ``conjugate.n_flank`` × ``conjugate.n_wg`` cells,
  which the tracer evaluates at once per cam piece; model peak = a + b·n_flank·n_wg;
- backlash stage: the map of zf·⌈360/step_deg⌉ tooth pairs (every FS tooth at every WG step, both
  designs kept for the pictures); model peak = max(conjugate peak of the precise method,
  c + d·pairs).

The grids are run on dca160 and a few sizes on the other reference cases, so the coefficients the
loader uses cover the tooth shapes and cams the repository has.
"""
from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
GRID = ((400, 721), (400, 2884), (1600, 721), (1600, 2884), (6400, 1442), (800, 11536), (3200, 2884),
        (1600, 5768), (3200, 5768))
OTHER_GRID = ((1600, 2884), (3200, 5768))
OTHER_CASES = ("dca160_cosine", "dca160_fourarc", "dca_mfg", "dca160@sharp")
STEPS = (0.25, 0.1, 0.05, 0.025)


# A child forked from a large process inherits that process's high-water mark (the kernel copies it
# with the address space and keeps it across exec), so ``cmd`` is run as the grandchild of a small
# Python reporter: forked from the reporter (≈ 10 MB), its peak is its own, and the reporter hands
# on the grandchild's ru_maxrss from os.wait4.
_REPORTER = ("import os, sys\n"
             "pid = os.fork()\n"
             "if pid == 0:\n"
             "    os.execvp(sys.argv[2], sys.argv[2:])\n"
             "_, status, usage = os.wait4(pid, 0)\n"
             "open(sys.argv[1], 'w').write(str(usage.ru_maxrss))\n"
             "sys.exit(os.waitstatus_to_exitcode(status))\n")


def peak_rss(cmd: list[str]) -> tuple[float, float]:
    """Run ``cmd`` (repository root as cwd); its (wall time s, peak RSS in MB = 10⁶ bytes). Raises on
    failure. The peak is the command's own, whatever the caller's size (``_REPORTER``)."""
    with tempfile.TemporaryFile() as err, tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "maxrss"
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-c", _REPORTER, str(out), *cmd], cwd=ROOT,
                           stdout=subprocess.DEVNULL, stderr=err)
        dt = time.perf_counter() - t0
        if p.returncode:
            err.seek(0)
            raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}): {err.read().decode()[-2000:]}")
        return dt, int(out.read_text()) * 1024 / 1e6     # Linux: ru_maxrss in KiB


def _variant(name: str, overrides: dict, out: Path) -> Path:
    """A case file of the reference case ``name`` ('NAME@sharp': tip round 0) with ``overrides``."""
    from casefile import load_case, with_overrides
    from casefile.output import write_text
    from casefile.write import to_toml

    base, _, tag = name.partition("@")
    case = load_case(ROOT / "cases" / f"{base}.toml")
    if tag == "sharp":
        overrides = {"dca.tip_round": 0.0, "name": f"{base}_sharp", **overrides}
    path = out / f"{name.replace('@', '_')}_{abs(hash(tuple(sorted(overrides.items())))) % 10**8}.toml"
    write_text(path, to_toml(with_overrides(case, overrides)))
    return path


def conjugate_runs(name: str, grid, out: Path) -> list[dict]:
    rows = []
    for n_flank, n_wg in grid:
        path = _variant(name, {"conjugate.n_flank": n_flank, "conjugate.n_wg": n_wg}, out)
        dt, mb = peak_rss([sys.executable, "-m", "conjugate", str(path), "--out", str(out / "res")])
        rows.append({"case": name, "n_flank": n_flank, "n_wg": n_wg, "cells": n_flank * n_wg, "s": dt, "MB": mb})
        print(f"| conjugate | {name} | {n_flank} × {n_wg} | {n_flank * n_wg / 1e6:.3f} M cells | {dt:.1f} | "
              f"{mb:.0f} |", flush=True)
    return rows


def backlash_runs(name: str, steps, out: Path) -> list[dict]:
    """The backlash stage at each step on the fitted profiles of the default sizes."""
    from casefile import load_case

    path = _variant(name, {}, out)
    for mod in ("conjugate", "conjugate.stages.profile"):
        peak_rss([sys.executable, "-m", mod, str(path), "--out", str(out / "res")])
    zf = load_case(path).gear.zf
    rows = []
    for step in steps:
        p = _variant(name, {"backlash.step_deg": step}, out)
        dt, mb = peak_rss([sys.executable, "-m", "conjugate.stages.backlash", str(p), "--out", str(out / "res")])
        pairs = zf * math.ceil(360.0 / step)
        rows.append({"case": name, "step_deg": step, "pairs": pairs, "s": dt, "MB": mb})
        print(f"| backlash | {name} | step {step}° | {pairs / 1e6:.3f} M pairs | {dt:.1f} | {mb:.0f} |", flush=True)
    return rows


def fit_line(x, y) -> tuple[float, float]:
    """Least-squares (a, b) of y ≈ a + b·x."""
    b, a = np.polyfit(np.asarray(x, float), np.asarray(y, float), 1)
    return float(a), float(b)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipeline.qa.stage_memory", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="dca160 only, the four smallest grids and two steps")
    ap.add_argument("--out", default=None, help="scratch directory (default: a temporary one)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out or tmp)
        out.mkdir(parents=True, exist_ok=True)
        print("| stage | case | size | cells / pairs | s | peak MB |\n|---|---|---|---|---|---|")
        grid = GRID[:4] if args.quick else GRID
        conj = conjugate_runs("dca160", grid, out)
        others = [] if args.quick else [r for n in OTHER_CASES for r in conjugate_runs(n, OTHER_GRID, out)]
        bl = backlash_runs("dca160", STEPS[:2] if args.quick else STEPS, out)
    a, b = fit_line([r["cells"] for r in conj], [r["MB"] for r in conj])
    print(f"\nconjugate (dca160 fit): peak ≈ {a:.1f} MB + {b * 1e6:.2f} B/cell · n_flank·n_wg")
    for r in conj + others:
        est = a + b * r["cells"]
        print(f"  {r['case']:16s} {r['n_flank']:5d} × {r['n_wg']:6d}: measured {r['MB']:7.1f} MB, "
              f"fit {est:7.1f} MB ({(est - r['MB']) / r['MB'] * 100:+.1f} %)")
    c, d = fit_line([r["pairs"] for r in bl], [r["MB"] for r in bl])
    print(f"backlash (dca160 fit): peak ≈ {c:.1f} MB + {d * 1e6:.1f} B/pair · zf·⌈360/step⌉")
    for r in bl:
        est = c + d * r["pairs"]
        print(f"  step {r['step_deg']:6g}: measured {r['MB']:7.1f} MB, fit {est:7.1f} MB "
              f"({(est - r['MB']) / r['MB'] * 100:+.1f} %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
