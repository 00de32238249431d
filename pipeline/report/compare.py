"""Approximate vs precise design, side by side with the paper: ``results/<case>/comparison.*``.

Reads the stage result files of both designs (``pipeline.report.metrics``), writes
``comparison.json`` and ``comparison.md`` (a table: ours for each design, our
difference, the paper's reported value or difference) and ``comparison.png``.
"""
from __future__ import annotations

from pathlib import Path

from casefile.cli import case_or_exit, stage_parser
from casefile.output import provenance, save_figure, write_json, write_text

from pipeline.report.claims import claims
from pipeline.studies.convergence import claim_status
from pipeline.report.metrics import design_metrics

# The paper's reported findings (spec/conjugate.md table, spec/fea_model.md "Paper's findings").
PAPER = {
    "zone1_start_deg": (2.55, 2.91), "zone1_end_deg": (7.79, 10.88),
    "zone2_start_deg": (13.65, 12.49), "zone2_end_deg": (46.02, 46.97),
    "zone_gap_deg": (5.86, 1.61),
    "cs_rho_concave_mm": (0.6170, 0.6278), "cs_rho_convex_mm": (0.5505, 0.5037),
    "backlash_mean_um": (0.25, 0.20), "backlash_max_um": (0.55, 0.32), "backlash_min_um": (0.05, 0.05),
}
PAPER_TEXT = {
    "backlash_std_um": "higher → significantly lower",
    "load_fs_vm_max_mpa": "precise ≈ 40 % lower",
    "root_stress_max_mpa": "precise 10–15 MPa lower (main load-bearing teeth)",
    "root_safety_factor": "—",
    "loaded_pairs": "6–7 pairs (precise)",
    "peak_pressure_mpa": "more uniform in the precise design",
    "tip_clearance_min_um": "better in the precise design",
    "torsional_stiffness_nm_per_arcmin": "higher (implied by more pairs in contact)",
}
ROWS = [
    ("zone1_start_deg", "zone I start (deg)"), ("zone1_end_deg", "zone I end (deg)"),
    ("zone2_start_deg", "zone II start (deg)"), ("zone2_end_deg", "zone II end (deg)"),
    ("zone_gap_deg", "gap between zones (deg)"),
    ("cs_rho_concave_mm", "CS concave radius (mm)"), ("cs_rho_convex_mm", "CS convex radius (mm)"),
    ("fit_dev_max_um", "fit deviation max (µm)"),
    ("backlash_mean_um", "backlash mean (µm)"), ("backlash_max_um", "backlash max (µm)"),
    ("backlash_min_um", "backlash min (µm)"), ("backlash_std_um", "backlash std (µm)"),
    ("backlash_n_interference", "interfering pair positions (> tol)"),
    ("backlash_max_interference_um", "deepest interference (µm)"),
    ("assembly_fs_vm_max_mpa", "assembly: max FS von Mises (MPa)"),
    ("load_fs_vm_max_mpa", "load: max FS von Mises (MPa)"),
    ("load_cs_vm_max_mpa", "load: max CS von Mises (MPa)"),
    ("root_stress_max_mpa", "load: max root fillet stress (MPa)"),
    ("root_safety_factor", "load: root safety factor against yield (fea.yield_fs / max root stress)"),
    ("loaded_pairs", "load: pairs carrying load"),
    ("peak_pressure_mpa", "load: peak contact pressure (MPa)"),
    ("tip_hertz_p0_mpa", "load: Hertz peak pressure on the FS tip round (MPa)"),
    ("tip_clearance_min_um", "tip clearance near the minor axis (µm)"),
    ("load_fs_body_vm_max_mpa", "load: max FS body von Mises, contact patches excluded (MPa)"),
    ("load_fs_rim_vm_max_mpa", "load: max FS rim von Mises (MPa)"),
    ("load_root_body_s1_max_mpa", "load: max root-fillet σ1, body (MPa)"),
    ("main_teeth_n", "load: main load-bearing teeth (pairs carrying 80 % of the force)"),
    ("main_root_s1_mean_mpa", "load: mean root σ1 of the main teeth (MPa)"),
    ("main_peak_pressure_cv", "load: CV of the main pairs' peak pressures"),
    ("load_safety_factor_yield", "load: safety factor against fea.yield_fs (body von Mises)"),
    ("theta_cs_deg", "CS rotation θ_cs (deg)"),
    ("torsional_stiffness_nm_per_arcmin", "torsional stiffness (N·m/arcmin)"),
]


def compare(results: str | Path, case) -> dict:
    rows = {m: design_metrics(results, case.name, m) for m in ("approximate", "precise")}
    for r in rows.values():   # the FS root against the material's yield strength (tooth bending)
        if r.get("root_stress_max_mpa"):
            r["root_safety_factor"] = case.fea.yield_fs / r["root_stress_max_mpa"]
    table = []
    for key, label in ROWS:
        a, p = rows["approximate"].get(key), rows["precise"].get(key)
        if a is None and p is None:
            continue
        diff = (p - a) if isinstance(a, (int, float)) and isinstance(p, (int, float)) else None
        rel = diff / abs(a) if diff is not None and a not in (0, None) else None
        paper = PAPER.get(key)
        table.append({"metric": key, "label": label, "approximate": a, "precise": p, "difference": diff,
                      "relative": rel,
                      "paper_approximate": paper[0] if paper else None,
                      "paper_precise": paper[1] if paper else None,
                      "paper_note": PAPER_TEXT.get(key, "")})
    return {"case": case.name, "rows": table, "claims": claims(rows, claim_status(results, case)),
            "designs": rows,
            "provenance": provenance(case)}


def _fmt(v) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def markdown(cmp: dict) -> str:
    lines = [f"# {cmp['case']}: approximate vs precise design", "",
             "| metric | approximate | precise | precise − approx. | paper (approx. / precise) |",
             "|---|---|---|---|---|"]
    for r in cmp["rows"]:
        rel = f" ({100 * r['relative']:+.1f} %)" if r["relative"] is not None else ""
        paper = (f"{_fmt(r['paper_approximate'])} / {_fmt(r['paper_precise'])}"
                 if r["paper_approximate"] is not None else r["paper_note"] or "–")
        lines.append(f"| {r['label']} | {_fmt(r['approximate'])} | {_fmt(r['precise'])} | "
                     f"{_fmt(r['difference'])}{rel} | {paper} |")
    if cmp.get("claims"):
        lines += ["", "## The paper's three claims", "",
                  "| claim (paper) | metric | approximate | precise | verdict | mesh convergence |",
                  "|---|---|---|---|---|---|"]
        for c in cmp["claims"]:
            extra = ""
            if "loaded_pairs" in c:
                lp = c["loaded_pairs"]
                extra = f" (loaded pairs {_fmt(lp['approximate'])} / {_fmt(lp['precise'])}; paper: 6–7, precise)"
            lines.append(f"| {c['paper']}{extra} | `{c['metric']}` | {_fmt(c['approximate'])} | "
                         f"{_fmt(c['precise'])} | {c['verdict']} | {c['convergence']} |")
        lines += ["", "Main load-bearing teeth: the most loaded pairs that together carry 80 % of the pair "
                  "force. Body stresses: FS elements outside 10 contact half-widths of every pressurised "
                  "facet, SPR recovery (docs/stresses.md)."]
    prov = cmp["provenance"]
    lines += ["", f"Case hash `{prov['case_hash']}`, code `{prov['code_version']}`."]
    return "\n".join(lines) + "\n"


def figure(cmp: dict):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = [("backlash (µm)", ["backlash_mean_um", "backlash_max_um", "backlash_std_um"]),
              ("CS radii (mm)", ["cs_rho_concave_mm", "cs_rho_convex_mm"]),
              ("stress (MPa)", ["load_fs_vm_max_mpa", "root_stress_max_mpa", "peak_pressure_mpa"]),
              ("zones (deg)", ["zone1_end_deg", "zone2_start_deg", "zone_gap_deg"])]
    byk = {r["metric"]: r for r in cmp["rows"]}
    groups = [(t, [k for k in ks if k in byk]) for t, ks in groups]
    groups = [g for g in groups if g[1]]
    fig, axes = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 3.8), squeeze=False)
    for ax, (title, keys) in zip(axes[0], groups):
        xs = range(len(keys))
        for off, (design, col) in zip((-0.2, 0.2), (("approximate", "C1"), ("precise", "C0"))):
            vals = [byk[k][design] if isinstance(byk[k][design], (int, float)) else 0 for k in keys]
            ax.bar([x + off for x in xs], vals, width=0.38, color=col, label=design)
        ax.set_xticks(list(xs), [byk[k]["label"].split(" (")[0].replace("load: ", "") for k in keys],
                      rotation=30, ha="right", fontsize=8)
        ax.set_title(title)
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"{cmp['case']}: approximate vs precise design")
    fig.tight_layout()
    return fig


def main(argv=None) -> int:
    args = stage_parser("python -m pipeline.report.compare").parse_args(argv)
    case = case_or_exit(args.case)
    cmp = compare(args.out, case)
    base = Path(args.out) / case.name
    save_figure(figure(cmp), base / "comparison.png")
    write_text(base / "comparison.md", markdown(cmp))
    write_json(base / "comparison.json", cmp)
    print(markdown(cmp))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
