"""Result files of the conjugate stage (I/O edge of the package)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from casefile.output import provenance, save_figure, write_csv, write_json

from conjugate.envelope.solver import ConjugateResult


def conjugate_summary(res: ConjugateResult, seconds: float | None = None) -> dict:
    """The content of conjugate.json (angles in degrees, lengths in mm)."""
    cv = res.curve
    nb_valid = sum(int(b.valid.sum()) for b in res.branches)
    nb_all = sum(len(b.u) for b in res.branches)
    d = {
        "case": res.case.name,
        "method": res.method,
        "independent_variable": "phi1 (polar angle on the deformed neutral curve)" if res.method == "precise"
        else "phi (undeformed angle); phi1_deg reports the polar angle psi = phi + v/r_m",
        "cam": {**cv.describe(), "bending": cv.bending(res.case.gear.t, res.case.fea.E_fs)},
        "flank": {"length": res.flank.length, "breaks_u": res.flank.breaks.tolist(),
                  "segments": list(res.flank.segment_names), "y_root": res.flank.y_root, "y_tip": res.flank.y_tip},
        "zones": [
            {"flank": z.flank, "phi1_deg": list(z.phi1_deg), "x_deg": list(z.x_deg),
             "phi_deg": list(z.phi_deg), "phi2_deg": list(z.phi2_deg), "u_mm": list(z.u_mm),
             "segments": list(z.segments), "ends": list(z.ends)}
            for z in res.zones
        ],
        "events": [
            {"branch": k, "kind": e.kind, "u_mm": e.u, "x_deg": math.degrees(e.x)}
            for k, b in enumerate(res.branches) for e in b.events
        ],
        "counts": {"branches": len(res.branches), "roots": nb_all, "valid_roots": nb_valid,
                   "rejected_roots": nb_all - nb_valid, "zones_per_flank": sum(z.flank == "right" for z in res.zones)},
        "tracer": res.trace.to_dict() if res.trace is not None else None,
        "settings": {"n_flank": res.case.conjugate.n_flank, "n_wg": res.case.conjugate.n_wg,
                     "zone_tol_deg": res.case.conjugate.zone_tol_deg,
                     "cover_tol_mm": res.case.conjugate.cover_tol_mm},
    }
    if res.flank.rounded:   # the manufactured tooth: its edge breaks and their envelopes' zones
        d["flank"].update(tip_round_mm=res.flank.tip_round, root_fillet_mm=res.flank.root_fillet)
        d["edge_zones"] = [
            {"flank": z.flank, "phi1_deg": list(z.phi1_deg), "x_deg": list(z.x_deg), "u_mm": list(z.u_mm),
             "segments": list(z.segments), "ends": list(z.ends)} for z in res.edge_zones]
    if cv.shape == "ellipse":
        d["ellipse"] = {"a": cv.a, "b": cv.b, "r_m": cv.r_m, "eps2": cv.eps2,
                        "perimeter_rel_error": cv.perimeter() / (2 * math.pi * cv.r_m) - 1.0}
    if seconds is not None:
        d["seconds"] = seconds
    d["provenance"] = provenance(res.case)
    return d


def write_conjugate(res: ConjugateResult, outdir: Path, seconds: float | None = None) -> Path:
    """Write CSVs and PNGs, then conjugate.json last (its presence means the stage finished)."""
    from conjugate.stages import conjugate_plots as plots
    outdir = Path(outdir)
    fl = res.flank
    u = np.unique(np.concatenate([np.linspace(0, fl.length, res.case.conjugate.n_flank), fl.breaks]))
    r1, n1 = fl.point(u), fl.normal(u)
    seg = [fl.segment_names[int(s)] for s in fl.segment(u)]
    write_csv(outdir / "fs_flank.csv", ["u", "x1", "y1", "nx", "ny", "segment"],
              [u, r1[:, 0], r1[:, 1], n1[:, 0], n1[:, 1], seg], fmt="%.15g")
    p = res.points()
    write_csv(outdir / "cs_conjugate.csv", ["u", "phi1_deg", "x2", "y2", "segment"],
              [p["u"], np.degrees(p["phi1"]), p["x2"], p["y2"],
               [res.flank.segment_names[int(s)] for s in p["segment"]]], fmt="%.15g")
    save_figure(plots.meshing_figure(res), outdir / "meshing.png")
    save_figure(plots.branches_figure(res), outdir / "branches.png")
    return write_json(outdir / "conjugate.json", conjugate_summary(res, seconds))
