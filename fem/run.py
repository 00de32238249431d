"""Run the FEA of one design and write ``results/<case>/<method>/fea/`` (I/O at the edge).

Nothing that looks like a result is written unless both steps converge: on StepFailed the
residual history goes to ``fea/failed.json`` (and any older summary is removed), then the error is
re-raised.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from casefile.output import write_json

from . import export, plots
from .gear_model import GearFEA
from .solver import StepFailed


def _reset_peak_rss() -> bool:
    """Reset the process's peak resident set (Linux: ``/proc/self/clear_refs`` ← 5), so that a
    study worker that runs design after design reports each FEA's own peak; False where unsupported."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return True
    except OSError:
        return False


def _peak_rss_mb() -> float:
    """Peak resident memory (MB) since the last ``_reset_peak_rss`` (VmHWM), else of the process."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def headline(m: dict) -> dict:
    """The headline numbers of one step under the names pipeline/metrics.py reads."""
    c = m["contact"]
    th = m["theta_cs_rad"]
    k = m["torsional_stiffness_Nmm_per_rad"]
    return {
        "fs_von_mises_max": {"value": m["fs_max_von_mises"]["von_mises_MPa"], **m["fs_max_von_mises"]},
        "cs_von_mises_max": ({"value": m["cs_max_von_mises"]["von_mises_MPa"]}
                             if m["cs_max_von_mises"] else None),
        "root_stress": {"max": float(np.max(m["root_fillet"]["max_principal_MPa"])),
                        "max_von_mises": float(np.max(m["root_fillet"]["von_mises_MPa"]))},
        "loaded_pairs": c["loaded_pairs"],
        "peak_pressure_max": float(np.max(c["pair_peak_pressure_MPa"])),
        "theta_cs_deg": float(np.degrees(th)),
        "torsional_stiffness_nm_per_arcmin": (k * 1e-3 * np.pi / (180 * 60)) if k else None,
        "tip_clearance_min_um": m["tip_clearance_minor_axis"]["min_um"],
        "torque_balance_rel": c["torque_balance_rel"],
        "max_penetration_um": c["max_penetration_um"],
        "flank_pressure_error": c.get("flank_pressure_error"),
        "tip_hertz_p0_max": c.get("tip_hertz_p0_max_MPa"),
        **_body_headline(m.get("body_stresses")),
    }


def _body_headline(bs: dict | None) -> dict:
    """FS body stresses outside the contact patches (fem/stress_maxima.py), by the reported recovery."""
    if not bs:
        return {}
    r = bs[bs["recovery"]["reported"]]
    vals = [v for v in r["root_fillet_max_principal_per_loaded_tooth_MPa"].values() if v is not None]
    return {"stress_recovery": bs["recovery"]["reported"],
            "fs_body_von_mises_max": r["fs"]["von_mises"]["MPa"],
            "fs_rim_von_mises_max": r["rim"]["von_mises"]["MPa"],
            "fs_rim_max_principal_max": r["rim"]["max_principal"]["MPa"],
            "root_fillet_body_von_mises_max": r["root_fillet"]["von_mises"]["MPa"],
            "root_fillet_body_max_principal_max": r["root_fillet"]["max_principal"]["MPa"],
            "root_fillet_loaded_max_principal_max": max(vals) if vals else None,
            "safety_factor_yield": r["safety_factor_yield"]}


def _step_summary(m: dict, recs: list[dict]) -> dict:
    return {"metrics": {**headline(m), "detail": m},
            "increments": [{k: v for k, v in r.items()} for r in recs]}


def run_design(case, method: str, out_root: str | Path, pictures: bool = True) -> dict:
    """Assembly + load for one design; returns the summary dictionary (also written)."""
    out_root = Path(out_root)
    d = out_root / case.name / method
    mesh = d / "mesh" / "model.msh"
    if not mesh.is_file():
        raise FileNotFoundError(f"{mesh}: no mesh (run the mesh stage: make mesh case={case.name})")
    fea = d / "fea"
    fea.mkdir(parents=True, exist_ok=True)
    t0, c0 = time.perf_counter(), time.process_time()
    _reset_peak_rss()
    g = GearFEA.build(case, mesh)
    try:
        recs_a = g.run_assembly()
        m_a, f_a = g.metrics(0.0)
        export.write_vtu(fea / "assembly.vtu", g.model, f_a)
        stats_a = g.convergence_stats()
        recs_l = g.run_load()
    except StepFailed as exc:
        if (fea / "summary.json").exists():
            os.remove(fea / "summary.json")
        write_json(fea / "failed.json", {"error": str(exc), "step": exc.step, "t": exc.t,
                                         "history": exc.history})
        raise
    T = case.fea.torque * 1e3
    m_l, f_l = g.metrics(T)
    export.write_vtu(fea / "load.vtu", g.model, f_l)
    total = time.perf_counter() - t0
    stats = g.convergence_stats()
    summary = {
        "units": "mm, N, MPa, N·mm, rad, µm where named",
        "model": {"kinematics": case.fea.kinematics, "cs_model": case.fea.cs_model, "face_width_mm": case.fea.face_width,
                  "torque_Nmm": T, "mesh": str(mesh), "mesh_stats": g.model.stats(),
                  "symmetry": g.symmetry,
                  "slave_surfaces": ["fs_bore (cam)", "fs_flanks + fs_tips (CS)"],
                  "master_surfaces": ["cam contour (analytic)", "cs_flanks + cs_tips + cs_fillets + cs_bottoms"]},
        "steps": {"assembly": _step_summary(m_a, recs_a), "load": _step_summary(m_l, recs_l)},
        "convergence": {"assembly": stats_a, "total": stats},
        # process CPU time beside the wall time: on a shared machine the wall time says little
        "timings_s": {**g.timings, "total_s": total, "cpu_s": time.process_time() - c0},
        "memory_peak_rss_MB": _peak_rss_mb(),
    }
    if pictures:
        title = f"{case.name}/{method}"
        # the assembly view shows the same pair as the load view (its own body scale and contacts)
        plots.von_mises_pair(fea / "von_mises_assembly.png", g.model, f_a, {**m_a, "contact": m_l["contact"]},
                             title + " assembly", case.gear.zf)
        plots.von_mises_pair(fea / "von_mises_load.png", g.model, f_l, m_l, title + " load", case.gear.zf)
        plots.load_share(fea / "load_share.png", m_l["contact"], title, case.gear.zf)
        plots.root_stress(fea / "root_stress.png", m_l["root_fillet"], title, case.gear.zf)
        k = int(np.argmax(m_l["contact"]["pair_force_N"]))
        plots.flank_pressure(fea / "flank_pressure.png", g, f_l, k, title)
    export.write_summary(fea / "summary.json", case, method, summary)
    if (fea / "failed.json").exists():
        os.remove(fea / "failed.json")
    return summary
