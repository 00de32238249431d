"""Regression on stress summaries: a coarse-mesh dca160 run against golden metrics.

``python -m pipeline.qa.regress --update`` (``make regress-update``) reruns the
coarse case and rewrites ``tests/regression/dca160_coarse.json``, printing what
changed; ``tests/test_regression.py`` reruns it and compares every metric under
the tolerance policy below (README, "Regression").

Tolerance policy, by what can legitimately move a metric between two correct
runs of the same code on another machine (libm/BLAS round-off, iteration
counts of converged solvers):

- conjugate and profile geometry (angles, radii, fit deviations): 1e-6
  relative — closed-form and root-found quantities, round-off only;
- backlash statistics: 1e-3 µm absolute — minima over exact curve distances;
- counts (zones, loaded pairs, interfering positions): exact;
- mesh statistics: 0.2 % relative — gmsh is deterministic for identical input, but a 1e-8 change of
  the fitted CS radii (another BLAS thread count or CPU) moves ~0.1 % of the elements;
- FEA stresses, pressures, rotations, stiffness: 0.5 % relative — converged
  Newton/contact solutions (residual 1e-8, penetration 0.05 µm) of the same mesh;
- residuals (torque balance, penetration): within their bound (1e-3, 0.05 µm) absolute;
- where the bore sits on the cam: the minor-axis gap within 0.01 µm (a fifth of the contact
  tolerance), the contact extent within 0.5° (its edge is a gap of nanometres: the contact
  tolerance moves it by about a degree on the plain ring, tests/test_fem_nonlinear.py), the cam
  force 0.5 % relative;
- anything else numeric: 1e-3 relative.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import tempfile
import tomllib
from pathlib import Path

from casefile.output import write_json

from pipeline.report.metrics import design_metrics
from pipeline.run.stages import NAMES, run_stages

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "tests" / "regression" / "dca160_coarse.json"
STAGES = NAMES   # every stage (pipeline/run/stages.py)

# residual-like quantities are checked against their bound, not their value
RESIDUALS = {"torque_balance_rel": 1e-3, "max_penetration_um": 0.05}
EXACT = {"n_zones", "loaded_pairs", "most_loaded_tooth", "backlash_n_interference", "backlash_n_contact",
         "assembly_loaded_pairs"}
GEOMETRY_PREFIX = ("zone", "cs_rho", "fit_dev", "ellipse")
FEA_HINTS = ("mpa", "theta", "stiffness", "clearance", "torque", "share", "safety_factor", "force_n")
BORE = {"_bore_gap_minor_um": 0.01, "_cam_extent_deg": 0.5}   # absolute (µm, deg)


def tolerance(key: str) -> tuple[str, float]:
    """(kind, value) of the tolerance for a metric: kind 'exact', 'abs' or 'rel'."""
    if key in EXACT:
        return "exact", 0.0
    if key.startswith("mesh_"):
        return "rel", 2e-3
    if key in RESIDUALS:
        return "abs", RESIDUALS[key]
    for suffix, tol in BORE.items():
        if key.endswith(suffix):
            return "abs", tol
    if key.startswith(GEOMETRY_PREFIX):
        return "rel", 1e-6
    if key.startswith("backlash_"):
        return "abs", 1e-3
    if any(h in key for h in FEA_HINTS):
        return "rel", 5e-3
    return "rel", 1e-3


def coarse_case_raw() -> dict:
    raw = tomllib.loads((ROOT / "cases" / "dca160.toml").read_text())
    raw = copy.deepcopy(raw)
    raw["name"] = "dca160_coarse"
    raw.setdefault("mesh", {})["level"] = "coarse"
    raw.setdefault("backlash", {})["step_deg"] = 1.0
    return raw


def run_coarse(workdir: str | Path, with_fea: bool = True) -> dict:
    """Run the coarse regression case in ``workdir``; returns {design: metrics}.

    The FEA of the two designs runs in two processes at once (one core each); without
    ``with_fea`` the run stops after the mesh stage (the quick regression of ``make test``).
    """
    import os
    import subprocess
    import sys

    import tomli_w

    workdir = Path(workdir)
    raw = coarse_case_raw()
    case_file = workdir / "dca160_coarse.toml"
    case_file.write_text(tomli_w.dumps(raw))
    run_stages(case_file, workdir / "results", STAGES[:-1])
    if with_fea:
        env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
        procs = [subprocess.Popen([sys.executable, "-m", "fem", str(case_file), "--out", str(workdir / "results"),
                                   "--method", m, "--no-pictures"], env=env, cwd=ROOT,
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
                 for m in ("precise", "approximate")]
        for p in procs:
            out, _ = p.communicate()
            if p.returncode:
                raise RuntimeError(f"FEA of the regression case failed ({p.returncode}):\n{out[-3000:]}")
    return {m: design_metrics(workdir / "results", raw["name"], m) for m in ("precise", "approximate")}


def differences(golden: dict, new: dict) -> list[str]:
    """Every metric outside its tolerance (or missing/extra), as readable lines."""
    out = []
    for design in sorted(set(golden) | set(new)):
        g, n = golden.get(design, {}), new.get(design, {})
        for key in sorted(set(g) | set(n)):
            if key == "design":
                continue
            a, b = g.get(key), n.get(key)
            if a is None or b is None:
                if a != b:
                    out.append(f"{design}.{key}: golden {a!r}, now {b!r}")
                continue
            if not isinstance(a, (int, float)) or not isinstance(b, (int, float)):
                if a != b:
                    out.append(f"{design}.{key}: golden {a!r}, now {b!r}")
                continue
            kind, tol = tolerance(key)
            err = abs(b - a) if kind != "rel" else abs(b - a) / max(abs(a), 1e-300)
            if (kind == "exact" and a != b) or (kind != "exact" and not err <= tol) or math.isnan(b):
                out.append(f"{design}.{key}: golden {a:.10g}, now {b:.10g} ({kind} diff {err:.3g} > {tol:g})")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipeline.qa.regress")
    ap.add_argument("--update", action="store_true", help="rewrite the golden file")
    ap.add_argument("--reason", default="", help="why the golden values changed (recorded in the file)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        new = run_coarse(tmp)
    golden = json.loads(GOLDEN.read_text())["designs"] if GOLDEN.is_file() else {}
    diff = differences(golden, new)
    print("\n".join(diff) if diff else "no metric outside its tolerance")
    if args.update:
        if not args.reason:
            print("--update needs --reason (why the golden values changed)")
            return 2
        write_json(GOLDEN, {"about": "coarse-mesh dca160 (pipeline.qa.regress); tolerances in pipeline/qa/regress.py",
                            "reason": args.reason, "designs": new})
        print(f"golden -> {GOLDEN}")
        return 0
    return 1 if diff else 0


if __name__ == "__main__":
    raise SystemExit(main())
