"""Mesh convergence of the contact FEA from a study over ``mesh.level`` (coarse → default → fine).

The criterion: max FS von Mises and the root stress of the most loaded tooth change by ≤ 2 %
from ``default`` to ``fine``. The most loaded tooth pair can move by one tooth from one mesh to the
next (neighbouring pairs carry nearly equal loads), and the root stress varies strongly from tooth
to tooth around the cam, so the root stress is reported two ways: at each mesh's own most loaded
pair, and at one fixed pair (the finest mesh's most loaded), which is the well-posed convergence
measure. Pairs k and k + z/2 are averaged (180° symmetry), as in :mod:`pipeline.report.metrics`.

The paper's three claims (:mod:`pipeline.report.claims`) are judged at every level too: a claim's metric is
converged when its verdict is the same on the default and the fine mesh and each design's metric
changes by ≤ 5 % from default to fine (CLAIM_CRITERION: the claims are about differences of 10–40 %,
so a 5 % mesh error cannot produce or hide one; the verdict test says whether it did).
:func:`claim_status` hands that status to the comparison of the study's base case, if the case
has not changed since the study ran.

``python -m pipeline.studies.convergence NAME`` writes ``results/studies/NAME/convergence.{json,md}``;
:func:`pipeline.studies.study.run_study` calls it when ``mesh.level`` is the only varied parameter.
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from casefile.output import write_json, write_text
from casefile.schema import case_to_dict, dict_hash

from fem.hertz import tip_round_contacts

from pipeline.report.claims import CLAIM_KEYS, claims
from pipeline.report.metrics import fea_metrics, most_loaded_pair, pair_mean

LEVEL_ORDER = ("coarse", "default", "fine")
CRITERION = 0.02  # default → fine, relative
CLAIM_CRITERION = 0.05  # default → fine, relative, of each claim's metric (module docstring)


def hertz_half_width_um(force_n: float, peak_mpa: float, face_width_mm: float) -> float:
    """Contact half-width (µm) that a Hertzian line contact with this force and peak pressure has:
    p0 = 2P/(πb) with P = F/b_w, so b = 2F/(π p0 b_w). Compared with the flank element size it
    says whether the contact patch is resolved (it needs several elements across 2b)."""
    return 2.0 * force_n / (math.pi * peak_mpa * face_width_mm) * 1e3 if peak_mpa > 0 else 0.0


def _tip_facets_at_max(d: dict) -> int | None:
    """Slave facets in contact in the tip zone of the FS tooth where the FS maximum is (None when
    not reported): ≥ 10 = a resolved Hertz contact (fem.tips.TIP_RESOLVED_FACETS)."""
    c, mx = d["contact"], d["fs_max_von_mises"]
    if "pair_tip_contact_facets" not in c or "tooth" not in mx:
        return None
    n = c["pair_tip_contact_facets"]
    return n[mx["tooth"] % len(n)]


def level_row(summary: dict, h_flank_mm: float | None = None) -> dict[str, Any]:
    """The convergence quantities of one design at one mesh level, from its ``summary.json`` (and
    the engaged-flank element size of its mesh, if known)."""
    d = summary["steps"]["load"]["metrics"]["detail"]
    f, s1 = d["contact"]["pair_force_N"], d["root_fillet"]["max_principal_MPa"]
    pk = d["contact"]["pair_peak_pressure_MPa"]
    k, kk = most_loaded_pair(f)
    bw = summary["model"]["face_width_mm"]
    case = summary.get("case", {})
    rt = case.get("dca", {}).get("tip_round", 0.0)
    fea = case.get("fea", {})
    hertz = None
    if rt and fea:   # from the pair forces: summaries written before fem reported it have none
        e_cs = fea["E_cs"] if fea.get("cs_model", "elastic") == "elastic" else math.inf
        hertz = tip_round_contacts([max(f)], bw, rt, fea["E_fs"], e_cs)[0]
    m = fea_metrics(summary)
    return {"dofs": summary["model"]["mesh_stats"]["dofs"],
            "h_flank_um": 1e3 * h_flank_mm if h_flank_mm else None,
            "fs_vm_max_mpa": d["fs_max_von_mises"]["von_mises_MPa"],
            "fs_vm_max_r_mm": d["fs_max_von_mises"].get("r_mm"),
            "root_vm_max_mpa": max(d["root_fillet"]["von_mises_MPa"]),
            "root_s1_max_mpa": max(s1),
            "most_loaded_tooth": k,
            "most_loaded_root_s1_mpa": pair_mean(s1, k),
            "peak_pressure_mpa": max(pk),
            "most_loaded_half_width_um": hertz_half_width_um(f[kk], pk[kk], bw),
            "most_loaded_contact_facets": (d["contact"].get("pair_contact_facets") or [None] * len(f))[kk],
            "tip_hertz_p0_mpa": hertz[1] if hertz else None,
            "tip_hertz_half_width_um": 1e3 * hertz[0] if hertz else None,
            "tip_contacts": d["contact"].get("tip_contacts"),
            "tip_contacts_unresolved": (len(d["contact"]["tip_contacts_unresolved"])
                                        if "tip_contacts_unresolved" in d["contact"] else None),
            "fs_vm_max_tip_facets": _tip_facets_at_max(d),
            "contact_zones": d["contact"].get("contact_zones"),
            "contact_zones_unresolved": (len(d["contact"]["contact_zones_unresolved"])
                                         if "contact_zones_unresolved" in d["contact"] else None),
            "force_unresolved_pct": (100 * d["contact"]["force_unresolved_share"]
                                     if "force_unresolved_share" in d["contact"] else None),
            "loaded_pairs": d["contact"]["loaded_pairs"],
            "stiffness_nm_per_arcmin": summary["steps"]["load"]["metrics"]["torsional_stiffness_nm_per_arcmin"],
            "main_teeth_n": m.get("main_teeth_n"),
            **{k: m.get(k) for k in CLAIM_KEYS},
            "_root_s1": s1,
            "seconds": summary["timings_s"]["total_s"],
            "code_version": summary.get("code_version")}


def convergence(rows: dict[str, dict[str, dict]]) -> dict[str, Any]:
    """rows[design][level] = :func:`level_row`; returns per design the table with relative changes
    between successive levels and the verdict of the default → fine criterion."""
    out: dict[str, Any] = {"criterion": f"|fine/default − 1| ≤ {CRITERION:g} for FS max von Mises and "
                                        "the root stress of the most loaded tooth (fixed pair)",
                           "designs": {}}
    for design, by_level in rows.items():
        levels = [lv for lv in LEVEL_ORDER if lv in by_level]
        if not levels:
            continue
        ref_tooth = by_level[levels[-1]]["most_loaded_tooth"]
        table = {}
        for lv in levels:
            r = {k: v for k, v in by_level[lv].items() if not k.startswith("_")}
            r["root_s1_fixed_pair_mpa"] = pair_mean(by_level[lv]["_root_s1"], ref_tooth)
            table[lv] = r
        changes = {}
        for a, b in zip(levels, levels[1:]):
            changes[f"{a}->{b}"] = {k: table[b][k] / table[a][k] - 1.0 for k in
                                    ("fs_vm_max_mpa", "root_vm_max_mpa", "root_s1_max_mpa",
                                     "most_loaded_root_s1_mpa",
                                     "root_s1_fixed_pair_mpa", "peak_pressure_mpa", "stiffness_nm_per_arcmin",
                                     *CLAIM_KEYS)
                                    if table[a].get(k) and table[b].get(k) is not None}
        verdict = None
        if "default->fine" in changes:
            c = changes["default->fine"]
            verdict = {"fs_vm_max": abs(c["fs_vm_max_mpa"]) <= CRITERION,
                       "fs_root_fillet_vm_max": abs(c["root_vm_max_mpa"]) <= CRITERION,
                       "root_stress_most_loaded_fixed_pair": abs(c["root_s1_fixed_pair_mpa"]) <= CRITERION}
        out["designs"][design] = {"fixed_pair_tooth": ref_tooth, "levels": table, "changes": changes,
                                  "meets_criterion": verdict}
    if {"approximate", "precise"} <= set(rows):
        out["claims"] = claim_convergence(rows)
    return out


def claim_convergence(rows: dict[str, dict[str, dict]]) -> dict[str, dict]:
    """Per claim metric: its verdict at every level both designs ran, each design's relative change
    default → fine, and the status string the comparison shows (module docstring)."""
    a, p = rows["approximate"], rows["precise"]
    levels = [lv for lv in LEVEL_ORDER if lv in a and lv in p]
    per_level = {lv: {c["metric"]: c["verdict"] for c in claims({"approximate": a[lv], "precise": p[lv]})}
                 for lv in levels}
    out = {}
    for key in CLAIM_KEYS:
        verdicts = {lv: per_level[lv][key] for lv in levels}
        change = {}
        if "default" in levels and "fine" in levels:
            for design, r in (("approximate", a), ("precise", p)):
                x, y = r["default"].get(key), r["fine"].get(key)
                change[design] = (y / x - 1.0) if x and y is not None else None
        if len(change) < 2 or None in change.values():
            status = "not assessed (needs the default and fine levels of both designs)"
        else:
            moves = ", ".join(f"{d} {100 * c:+.1f} %" for d, c in change.items())
            same = verdicts["default"] == verdicts["fine"]
            small = all(abs(c) <= CLAIM_CRITERION for c in change.values())
            if same and small:
                status = f"converged (default → fine: {moves}; verdict {verdicts['fine']!r} on both)"
            elif same:
                status = (f"verdict stable, metric not converged (default → fine: {moves} > "
                          f"{100 * CLAIM_CRITERION:g} %)")
            else:
                status = (f"not converged: verdict {verdicts['default']!r} on default, "
                          f"{verdicts['fine']!r} on fine ({moves})")
        out[key] = {"verdicts": verdicts, "change_default_fine": change, "status": status}
    return out


def case_key(case: dict, varied: list[str]) -> str:
    """Hash of a resolved case (``case_to_dict``) without its name, description and the keys a study
    varies: equal for a study's variants and for the base case they came from, if it has not changed."""
    c = json.loads(json.dumps(case))
    for k in ("name", "description"):
        c.pop(k, None)
    for dotted in varied:
        *path, last = dotted.split(".")
        d = c
        for part in path:
            d = d.get(part, {})
        d.pop(last, None)
    return dict_hash(c)


def claim_status(results_root: str | Path, case) -> dict[str, str]:
    """Mesh-convergence status of each claim metric for ``case``, from a mesh-level study of it under
    ``results_root/studies`` (``convergence.json`` with its ``base`` and ``case_key``). Empty when
    no such study ran; each metric says so when the study ran on a different version of the case."""
    for f in sorted(Path(results_root).glob("studies/*/convergence.json")):
        conv = json.loads(f.read_text())
        if conv.get("base") != case.name or "claims" not in conv:
            continue
        if conv.get("case_key") != case_key(case_to_dict(case), conv.get("varied", [])):
            return {k: f"not assessed (study {f.parent.name} ran on another version of {case.name})"
                    for k in CLAIM_KEYS}
        return {k: f"{c['status']} [study {f.parent.name}]" for k, c in conv["claims"].items()}
    return {}


# (key of level_row, label, format) of the markdown table
TABLE_ROWS = (
    ("dofs", "DOFs", "{:,.0f}"),
    ("h_flank_um", "engaged-flank element size (µm)", "{:.0f}"),
    ("fs_vm_max_mpa", "FS max von Mises, whole body (MPa)", "{:.1f}"),
    ("fs_vm_max_r_mm", "  its radius (mm)", "{:.3f}"),
    ("root_vm_max_mpa", "FS root-fillet max von Mises (MPa)", "{:.1f}"),
    ("root_s1_max_mpa", "max root σ1, all teeth (MPa)", "{:.1f}"),
    ("root_s1_fixed_pair_mpa", "root σ1 at the fixed most loaded pair (MPa)", "{:.1f}"),
    ("most_loaded_tooth", "most loaded pair (tooth mod z/2)", "{}"),
    ("most_loaded_root_s1_mpa", "root σ1 at each mesh's most loaded pair (MPa)", "{:.1f}"),
    ("peak_pressure_mpa", "peak flank pressure (MPa)", "{:.1f}"),
    ("most_loaded_half_width_um", "Hertz half-width of the most loaded pair (µm)", "{:.1f}"),
    ("most_loaded_contact_facets", "slave facets in contact, most loaded pair", "{}"),
    ("tip_hertz_p0_mpa", "Hertz p0 of the largest pair force on the tip round (MPa)", "{:.0f}"),
    ("tip_hertz_half_width_um", "  its Hertz half-width (µm)", "{:.2f}"),
    ("fs_vm_max_tip_facets", "tip-zone facets in contact at the FS-maximum tooth", "{}"),
    ("tip_contacts", "tip contacts carrying > 1 % of the largest pair force", "{}"),
    ("tip_contacts_unresolved", "  of them unresolved (< 10 facets)", "{}"),
    ("contact_zones", "contact zones, tip or flank, carrying > 1 % of the largest pair force", "{}"),
    ("contact_zones_unresolved", "  of them unresolved (< 10 facets)", "{}"),
    ("force_unresolved_pct", "  share of the tooth force they carry (%)", "{:.1f}"),
    ("loaded_pairs", "loaded pairs", "{}"),
    ("load_fs_body_vm_max_mpa", "FS body max von Mises, contact patches excluded (MPa)", "{:.1f}"),
    ("main_teeth_n", "main load-bearing teeth (80 % of the force)", "{}"),
    ("main_root_s1_mean_mpa", "mean root σ1 of the main teeth (MPa)", "{:.1f}"),
    ("main_peak_pressure_cv", "CV of the main pairs' peak pressures", "{:.3f}"),
    ("stiffness_nm_per_arcmin", "torsional stiffness (N·m/arcmin)", "{:.2f}"),
    ("seconds", "FEA wall time (s)", "{:.0f}"),
    ("code_version", "code version of the run", "`{}`"),
)


def _fmt(fmt: str, v) -> str:
    return "—" if v is None else fmt.format(v)


def markdown(conv: dict) -> str:
    lines = [f"Criterion: {conv['criterion']}.", ""]
    if conv.get("claims"):
        levels = list(next(iter(conv["claims"].values()))["verdicts"])
        lines += ["### The paper's claims on every mesh", "",
                  "| claim metric | " + " | ".join(f"verdict ({lv})" for lv in levels) + " | status |",
                  "|---|" + "---|" * (len(levels) + 1)]
        for key, c in conv["claims"].items():
            lines.append(f"| `{key}` | " + " | ".join(c["verdicts"][lv] for lv in levels) + f" | {c['status']} |")
        lines.append("")
    for design, d in conv["designs"].items():
        levels = list(d["levels"])
        lines += [f"### {design} (fixed pair: tooth {d['fixed_pair_tooth']} and its opposite)", "",
                  "| quantity | " + " | ".join(levels) + " |", "|---|" + "---|" * len(levels)]
        for key, name, fmt in TABLE_ROWS:
            lines.append(f"| {name} | " + " | ".join(_fmt(fmt, d["levels"][lv].get(key)) for lv in levels) + " |")
        for step, ch in d["changes"].items():
            lines.append("")
            lines.append(f"{step}: " + ", ".join(f"{k} {100 * v:+.2f} %" for k, v in ch.items()))
        if d["meets_criterion"] is not None:
            lines.append("")
            lines.append("default → fine criterion: " + ", ".join(
                f"{k} {'met' if ok else 'NOT met'}" for k, ok in d["meets_criterion"].items()))
        lines.append("")
    return "\n".join(lines)


def from_study(study_dir: Path, results_root: Path) -> dict:
    """Read a finished mesh-level study (``study.json`` and the variants' cached summaries)."""
    st = json.loads((study_dir / "study.json").read_text())
    rows: dict[str, dict[str, dict]] = {}
    keys = set()
    for v in st["variants"]:
        level = v["overrides"].get("mesh.level")
        vdir = results_root / "studies" / "cache" / v["key"] / "results"
        for f in sorted(vdir.glob("*/*/fea/summary.json")):
            q = f.parent.parent / "mesh" / "quality.json"
            h = json.loads(q.read_text()).get("sizes_mm", {}).get("h_flank") if q.is_file() else None
            summary = json.loads(f.read_text())
            rows.setdefault(f.parent.parent.name, {})[level] = level_row(summary, h)
            keys.add(case_key(summary["case"], st.get("varied", [])))
    conv = convergence(rows)
    conv.update(base=st.get("base"), varied=st.get("varied", []),
                case_key=keys.pop() if len(keys) == 1 else None)   # None: the variants differ beyond `varied`
    return conv


def write(study_dir: Path, results_root: Path) -> dict:
    conv = from_study(study_dir, results_root)
    write_json(study_dir / "convergence.json", conv)
    write_text(study_dir / "convergence.md", "# Mesh convergence\n\n" + markdown(conv))
    return conv


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipeline.studies.convergence")
    ap.add_argument("study", help="study name (results/studies/NAME)")
    ap.add_argument("--out", default="results")
    args = ap.parse_args(argv)
    root = Path(args.out)
    conv = write(root / "studies" / args.study, root)
    print(markdown(conv))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
