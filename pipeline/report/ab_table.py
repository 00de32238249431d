"""Two runs of one gear side by side, e.g. the linear and the nonlinear kinematics of the FEA.

``python -m pipeline.report.ab_table RESULTS CASE_A CASE_B [--labels A B] [--out FILE]`` reads the stage
results of both designs of the two cases (``pipeline.report.metrics.design_metrics``) and prints a
Markdown table: per design, A, B and the relative change of every FEA metric the two runs share,
then the paper's three claims read on each run (``pipeline.report.claims``). docs/validation.md's
"linear vs nonlinear kinematics" table is this command's output.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from pipeline.report.claims import claims
from pipeline.report.metrics import design_metrics

ROWS = [
    ("assembly_loaded_pairs", "assembly: tooth pairs pressed together by the cam alone"),
    ("assembly_tooth_force_n", "assembly: their total normal force (N)"),
    ("assembly_cam_extent_deg", "assembly: bore on the cam, extent from the major axis (deg)"),
    ("assembly_bore_gap_minor_um", "assembly: bore–cam gap at the minor axis (µm)"),
    ("assembly_cam_force_n", "assembly: cam force (N)"),
    ("assembly_root_body_s1_max_mpa", "assembly: root-fillet σ1, body max (MPa)"),
    ("load_cam_extent_deg", "load: bore on the cam, extent (deg)"),
    ("load_bore_gap_minor_um", "load: bore–cam gap at the minor axis (µm)"),
    ("load_cam_force_n", "load: cam force (N)"),
    ("loaded_pairs", "load: pairs carrying load (> 1 % of the largest)"),
    ("most_loaded_tooth", "load: most loaded tooth"),
    ("most_loaded_share", "load: its share of the tooth force"),
    ("main_teeth_n", "load: main teeth (80 % of the force)"),
    ("main_root_s1_mean_mpa", "load: main teeth's mean root σ1 (MPa)"),
    ("main_peak_pressure_cv", "load: CV of the main teeth's peak pressures"),
    ("load_fs_body_vm_max_mpa", "load: FS body von Mises max (MPa)"),
    ("load_root_body_s1_max_mpa", "load: root-fillet σ1, body max (MPa)"),
    ("load_fs_vm_max_mpa", "load: FS von Mises incl. contacts (MPa)"),
    ("peak_pressure_mpa", "load: peak flank pressure (MPa)"),
    ("theta_cs_deg", "load: CS rotation θ_cs (deg)"),
    ("torsional_stiffness_nm_per_arcmin", "load: torsional stiffness (N·m/arcmin)"),
    ("tip_clearance_min_um", "load: tip clearance near the minor axis (µm)"),
]


def _fmt(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool) or isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if v == 0 or not math.isfinite(v):
            return f"{v:g}"
        return f"{v:.4g}" if abs(v) >= 1e-3 else f"{v:.3g}"
    return str(v)


def _change(a, b) -> str:
    if not (isinstance(a, (int, float)) and isinstance(b, (int, float))) or isinstance(a, bool):
        return ""
    if a == 0:
        return "" if b == 0 else "new"
    return f"{100 * (b / a - 1):+.1f} %"


def table(results: str | Path, case_a: str, case_b: str, labels=("A", "B"), methods=("approximate", "precise")) -> str:
    """The Markdown comparison of two cases' results (every design in ``methods``)."""
    rows = {c: {m: design_metrics(results, c, m) for m in methods} for c in (case_a, case_b)}
    la, lb = labels
    out = [f"| metric | " + " | ".join(f"{m} {la} | {m} {lb} | change" for m in methods) + " |",
           "|---|" + "---|---|---|" * len(methods)]
    for key, label in ROWS:
        vals = [(rows[case_a][m].get(key), rows[case_b][m].get(key)) for m in methods]
        if all(a is None and b is None for a, b in vals):
            continue
        out.append(f"| {label} | " + " | ".join(f"{_fmt(a)} | {_fmt(b)} | {_change(a, b)}" for a, b in vals) + " |")
    out.append("")
    out.append(f"| paper's claim | {la} | {lb} |")
    out.append("|---|---|---|")
    ca = claims({m: rows[case_a][m] for m in methods})
    cb = claims({m: rows[case_b][m] for m in methods})
    for x, y in zip(ca, cb):
        out.append(f"| {x['paper']} | {x['verdict']} ({_fmt(x['approximate'])} → {_fmt(x['precise'])}) | "
                   f"{y['verdict']} ({_fmt(y['approximate'])} → {_fmt(y['precise'])}) |")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipeline.report.ab_table", description=__doc__.splitlines()[0])
    ap.add_argument("results")
    ap.add_argument("case_a")
    ap.add_argument("case_b")
    ap.add_argument("--labels", nargs=2, default=("A", "B"))
    ap.add_argument("--out", help="write the table here instead of printing it")
    args = ap.parse_args(argv)
    text = table(args.results, args.case_a, args.case_b, tuple(args.labels))
    if args.out:
        Path(args.out).write_text(text)
    else:
        print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
