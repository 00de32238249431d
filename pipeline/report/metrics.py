"""Key metrics of one design, read back from the stage result files.

One flat dictionary per design (method), the row of a study table and the
content that the comparison and the regression test use. Lengths mm, angles
deg, backlash µm, stresses MPa, torque N·m. A stage whose file is absent
contributes no keys (its stage was not run).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def _read(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        return None


def _get(d: dict | None, *keys, default=None):
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return default
        d = d[k]
    return d


def conjugate_metrics(d: dict) -> dict[str, Any]:
    out = {}
    zr = [z for z in d["zones"] if z["flank"] == "right"]
    for i, z in enumerate(zr[:2], start=1):
        out[f"zone{i}_start_deg"], out[f"zone{i}_end_deg"] = z["x_deg"]
    if len(zr) >= 2:
        out["zone_gap_deg"] = zr[1]["x_deg"][0] - zr[0]["x_deg"][1]
    out["n_zones"] = len(zr)
    if "ellipse" in d:
        out["ellipse_b_mm"] = d["ellipse"]["b"]
    if d.get("cam", {}).get("shape", "ellipse") != "ellipse":   # (the ellipse's golden metrics stay as they were)
        out["cam_minor_radius_mm"] = d["cam"]["minor_radius"]
        out["cam_bending_stress_mpa"] = d["cam"]["bending"]["stress_mpa"]
    return out


def profile_metrics(d: dict) -> dict[str, Any]:
    f = d.get("fit", {})
    return {
        "cs_rho_concave_mm": f.get("rho_concave_mm"),
        "cs_rho_convex_mm": f.get("rho_convex_mm"),
        "fit_dev_max_um": f.get("deviation_max_um"),
        "fit_dev_rms_um": f.get("deviation_rms_um"),
    }


def backlash_metrics(d: dict) -> dict[str, Any]:
    s = d.get("stats", {})
    return {
        "backlash_mean_um": s.get("mean_um"),
        "backlash_max_um": s.get("max_um"),
        "backlash_min_um": s.get("min_um"),
        "backlash_std_um": s.get("std_um"),
        "backlash_n_contact": s.get("n_contact"),
        "backlash_n_interference": s.get("n_interference_beyond_tol", s.get("n_interference")),
        "backlash_max_interference_um": s.get("max_interference_um"),
    }


def mesh_metrics(d: dict) -> dict[str, Any]:
    b = d.get("bodies", {})
    return {
        "mesh_fs_elements": _get(b, "fs", "elements"),
        "mesh_cs_elements": _get(b, "cs", "elements"),
        "mesh_min_angle_deg": min((v.get("min_angle_deg", 90.0) for v in b.values()), default=None),
    }


def most_loaded_pair(force: list[float]) -> tuple[int, int]:
    """(k, kk): the most loaded tooth pair modulo z/2 — teeth k and k + z/2 carry the same load up to
    the mesh's asymmetry (180°-symmetric cam), so their forces are summed and the pick does not flip
    between two nearly equal teeth from one mesh to the next — and kk, the more loaded of the two."""
    h = len(force) // 2
    k = max(range(h), key=lambda i: force[i] + force[i + h])
    return k, (k if force[k] >= force[k + h] else k + h)


def pair_mean(a: list[float], k: int) -> float:
    """Mean of a per-tooth quantity over teeth k and k + z/2."""
    h = len(a) // 2
    return 0.5 * (a[k % h] + a[k % h + h])


def _most_loaded(detail: dict) -> dict[str, Any]:
    """The most loaded tooth pair (:func:`most_loaded_pair`): its load share and the max principal
    root-fillet stress of its FS tooth, averaged over the pair (per-tooth arrays of the summary's
    load step, indexed by FS tooth)."""
    f = _get(detail, "contact", "pair_force_N")
    s1 = _get(detail, "root_fillet", "max_principal_MPa")
    share = _get(detail, "contact", "load_share")
    if not f or not s1 or not share or len(f) % 2:
        return {}
    k, _ = most_loaded_pair(f)
    return {"most_loaded_tooth": k, "most_loaded_share": pair_mean(share, k),
            "most_loaded_root_stress_mpa": pair_mean(s1, k)}


MAIN_SHARE = 0.8   # the main load-bearing teeth: the most loaded pairs that together carry 80 % of the force


def main_teeth(pairs: dict) -> list[str]:
    """The most loaded pairs (tooth keys of ``contact_pairs.pairs``) that together carry MAIN_SHARE of
    the total pair force (by descending force, the pair that crosses the share included)."""
    f = sorted(((v["force_N"], k) for k, v in pairs.items()), reverse=True)
    total = sum(x for x, _ in f)
    out, acc = [], 0.0
    for x, k in f:
        if total <= 0 or acc >= MAIN_SHARE * total:
            break
        out.append(k)
        acc += x
    return out


def main_teeth_metrics(detail: dict) -> dict[str, Any]:
    """The paper's claims 2 and 3 on the main load-bearing teeth (``main_teeth``): their mean root σ1
    (FS body, SPR, contact patches excluded) and the coefficient of variation of their pairs' peak
    contact pressures (std / mean: 0 = uniform)."""
    pairs = _get(detail, "contact_pairs", "pairs") or {}
    bs = detail.get("body_stresses") or {}
    if not pairs or not bs:
        return {}
    rep = bs[bs["recovery"]["reported"]]
    root = rep.get("root_fillet_max_principal_per_loaded_tooth_MPa", {})
    keys = main_teeth(pairs)
    s1 = [root[k] for k in keys if root.get(k) is not None]
    pk = [pairs[k]["peak_pressure_MPa"] for k in keys]
    mean = sum(pk) / len(pk) if pk else 0.0
    cv = (sum((x - mean) ** 2 for x in pk) / len(pk)) ** 0.5 / mean if mean > 0 else None
    return {"main_teeth_n": len(keys), "main_root_s1_mean_mpa": sum(s1) / len(s1) if s1 else None,
            "main_peak_pressure_cv": cv}


def fea_metrics(d: dict) -> dict[str, Any]:
    """From fem's summary.json: the load step's headline numbers (and the assembly's max)."""
    out = {}
    for step in ("assembly", "load"):
        st = _get(d, "steps", step)
        if st is None:
            continue
        m = st.get("metrics", st)
        out[f"{step}_fs_vm_max_mpa"] = _get(m, "fs_von_mises_max", "value")
        out[f"{step}_cs_vm_max_mpa"] = _get(m, "cs_von_mises_max", "value")
        if "fs_body_von_mises_max" in m:   # body stresses outside the contact patches (docs/stresses.md)
            out[f"{step}_fs_body_vm_max_mpa"] = m["fs_body_von_mises_max"]
            out[f"{step}_fs_rim_vm_max_mpa"] = m["fs_rim_von_mises_max"]
            out[f"{step}_root_body_s1_max_mpa"] = m["root_fillet_body_max_principal_max"]
            out[f"{step}_safety_factor_yield"] = m["safety_factor_yield"]
        c = _get(m, "detail", "contact") or {}
        if "cam_contact_extent_deg" in c:   # where the bore sits on the cam (fem.gear_model._bore_on_cam)
            out[f"{step}_cam_extent_deg"] = c["cam_contact_extent_deg"]
            out[f"{step}_bore_gap_minor_um"] = c["bore_cam_gap_minor_axis_um"]
            out[f"{step}_cam_force_n"] = c["cam_total_force_N"]
        if step == "assembly":   # tooth pairs the cam alone presses together (0 for a design with backlash)
            out["assembly_loaded_pairs"] = _get(m, "loaded_pairs")
            out["assembly_tooth_force_n"] = c.get("total_normal_force_N")
        if step == "load":
            out.update(main_teeth_metrics(m.get("detail", {})))
        if step == "load":
            out["root_stress_max_mpa"] = _get(m, "root_stress", "max")
            out.update(_most_loaded(m.get("detail", {})))
            out["loaded_pairs"] = _get(m, "loaded_pairs")
            out["peak_pressure_mpa"] = _get(m, "peak_pressure_max")
            out["tip_hertz_p0_mpa"] = _get(m, "tip_hertz_p0_max")
            out["theta_cs_deg"] = _get(m, "theta_cs_deg")
            out["torsional_stiffness_nm_per_arcmin"] = _get(m, "torsional_stiffness_nm_per_arcmin")
            out["tip_clearance_min_um"] = _get(m, "tip_clearance_min_um")
            out["torque_balance_rel"] = _get(m, "torque_balance_rel")
            out["max_penetration_um"] = _get(m, "max_penetration_um")
    return out


FEA_KEYS = ("assembly_fs_vm_max_mpa", "assembly_cs_vm_max_mpa", "load_fs_vm_max_mpa", "load_cs_vm_max_mpa",
            "root_stress_max_mpa", "most_loaded_tooth", "most_loaded_root_stress_mpa", "most_loaded_share",
            "loaded_pairs", "peak_pressure_mpa", "tip_hertz_p0_mpa", "theta_cs_deg",
            "torsional_stiffness_nm_per_arcmin", "tip_clearance_min_um", "torque_balance_rel",
            "max_penetration_um",
            # body stresses outside the contact patches and the paper's claims (docs/stresses.md)
            "assembly_fs_body_vm_max_mpa", "assembly_fs_rim_vm_max_mpa", "assembly_root_body_s1_max_mpa",
            "assembly_safety_factor_yield", "load_fs_body_vm_max_mpa", "load_fs_rim_vm_max_mpa",
            "load_root_body_s1_max_mpa", "load_safety_factor_yield", "main_teeth_n", "main_root_s1_mean_mpa",
            "main_peak_pressure_cv",
            # the bore on the cam, the tooth forces of the assembly alone
            "assembly_cam_extent_deg", "assembly_bore_gap_minor_um", "assembly_cam_force_n",
            "load_cam_extent_deg", "load_bore_gap_minor_um", "load_cam_force_n",
            "assembly_loaded_pairs", "assembly_tooth_force_n")

READERS = (
    ("conjugate.json", conjugate_metrics),
    ("cs_profile.json", profile_metrics),
    ("backlash.json", backlash_metrics),
    ("mesh/quality.json", mesh_metrics),
    ("fea/summary.json", fea_metrics),
)


def design_metrics(results: str | Path, case_name: str, method: str) -> dict[str, Any]:
    """All metrics of one design whose stage files exist under results/<case>/<method>/."""
    base = Path(results) / case_name / method
    row: dict[str, Any] = {"design": method}
    for fname, reader in READERS:
        d = _read(base / fname)
        if d is not None:
            row.update(reader(d))
    return row
