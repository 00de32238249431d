"""Second FEA pass with the mesh refined around the contact patches of a first pass.

The default mesh resolves the root fillets and, with the a-priori cores of ``meshing.patches``, the
tips within 3 µm of the CS at assembly (0.2 µm) and each flank's closest point within 3 µm (1 µm);
``fem.resolution`` lists every loaded contact zone it does not resolve. This diagnostic pass refines
further, only where the first pass found pressure — e.g. contacts that close only under a larger torque:

1. from ``<out>/<case>/<method>/fea/load.vtu`` take the FS flank nodes with contact pressure > 0,
   grouped by FS tooth and flank side; each group is a patch: centre and radius of its points in
   the FS reference frame (where the FS is meshed) and, displaced, in the assembled frame (where
   the CS is meshed), plus a margin for the patch moving between passes;
2. remesh the design at its level with size ``h_contact`` inside every patch, graded at the
   level's growth rate (gmsh Ball fields);
3. rerun the FEA into ``<out>/<case>/<method>/refined/h<µm>/`` (mesh/ and fea/ below it).

``python -m pipeline.studies.refine CASEFILE --out results --method precise --h-contact 4 [--h-contact 2]``
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from casefile import CaseError, load_case
from casefile.output import write_json


def contact_patches(X: np.ndarray, U: np.ndarray, p: np.ndarray, zf: int, r_min: float,
                    margin: float) -> dict[str, list[tuple[float, float, float]]]:
    """Patches (x, y, radius) in mm of FS nodes with pressure > 0 and radius > r_min.

    X, U: (2, n) reference coordinates and displacements; p: (n,) nodal contact pressure. Groups:
    FS tooth (nearest tooth axis, angle from +Y towards +X) × flank side. "fs": reference frame;
    "cs": displaced points (the CS surface they touch)."""
    from fem.gear_model import tooth_index

    r = np.hypot(X[0], X[1])
    sel = (p > 0) & (r > r_min)
    ang = np.arctan2(X[0, sel], X[1, sel])
    tooth = tooth_index(X[:, sel], zf)
    axis = 2 * math.pi * tooth / zf
    side = np.sign(np.angle(np.exp(1j * (ang - axis)))).astype(np.int64)
    key = 2 * tooth + (side > 0)
    out: dict[str, list] = {"fs": [], "cs": []}
    for frame, P in (("fs", X[:, sel]), ("cs", X[:, sel] + U[:, sel])):
        for k in np.unique(key):
            q = P[:, key == k]
            c = q.mean(axis=1)
            rad = float(np.max(np.hypot(q[0] - c[0], q[1] - c[1]))) + margin
            out[frame].append((float(c[0]), float(c[1]), rad))
    return out


def _read_vtu(path: Path, fs_body: int = 0):
    import meshio

    m = meshio.read(str(path))
    fs = m.point_data["body_id"] == fs_body
    X = m.points[:, :2].T
    U = m.point_data["displacement"][:, :2].T
    p = np.where(fs, m.point_data["contact_pressure"], 0.0)
    return X, U, p


def refine_design(case, method: str, out: Path, h_contact_um: float, margin_um: float = 15.0,
                  pictures: bool = True) -> dict:
    """Pass 2 of one design at one contact size; returns the FEA summary (also written)."""
    from fem.run import run_design
    from meshing.build import mesh_design
    from meshing.source import load_tooth_space

    d = out / case.name / method
    vtu = d / "fea" / "load.vtu"
    if not vtu.is_file():
        raise FileNotFoundError(f"{vtu}: no first-pass FEA (run make fea case={case.name})")
    quality = json.loads((d / "mesh" / "quality.json").read_text())
    r_bore, r_root = quality["fs_geometry"]["r_bore"], quality["fs_geometry"]["r_root"]
    X, U, p = _read_vtu(vtu)
    pt = contact_patches(X, U, p, case.gear.zf, 0.5 * (r_bore + r_root), margin_um * 1e-3)
    h = h_contact_um * 1e-3
    patches = {k: [(x, y, r, h) for x, y, r in v] for k, v in pt.items()}
    root = d / "refined" / f"h{h_contact_um:g}um"
    md = root / case.name / method
    t0 = time.perf_counter()
    ts = load_tooth_space(d / "cs_profile.json", case, method)
    mesh_design(case, ts, md / "mesh", method, pictures=pictures, patches=patches)
    write_json(md / "mesh" / "patches.json", {"h_contact_um": h_contact_um, "margin_um": margin_um,
                                              "source": str(vtu), "patches_mm": pt})
    t1 = time.perf_counter()
    s = run_design(case, method, root, pictures=pictures)
    print(f"refine {case.name}/{method} h_contact {h_contact_um:g} µm: {len(pt['fs'])} patches, "
          f"{s['model']['mesh_stats']['dofs']} DOFs (mesh {t1 - t0:.0f} s, FEA {s['timings_s']['total_s']:.0f} s)",
          flush=True)
    first = json.loads((d / "fea" / "summary.json").read_text())
    table = passes_table(first, s)
    write_json(root / "passes.json", {"h_contact_um": h_contact_um, "first_pass": str(d / "fea"),
                                      "second_pass": str(md / "fea"), "metrics": table})
    for k, (a, b) in table.items():
        print(f"  {k:<44} {a:>12.4g} {b:>12.4g}")
    return s


def passes_table(first: dict, second: dict) -> dict[str, tuple[float, float]]:
    """Headline contact and stress numbers of the two passes, side by side."""
    from pipeline.studies.convergence import level_row

    a, b = level_row(first), level_row(second)
    keys = ("dofs", "root_vm_max_mpa", "fs_vm_max_mpa", "fs_vm_max_r_mm", "peak_pressure_mpa",
            "most_loaded_half_width_um", "most_loaded_contact_facets", "loaded_pairs", "stiffness_nm_per_arcmin",
            "most_loaded_root_s1_mpa")
    return {k: (a[k], b[k]) for k in keys if a.get(k) is not None and b.get(k) is not None}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipeline.studies.refine", description=__doc__.splitlines()[0])
    ap.add_argument("case")
    ap.add_argument("--out", default="results")
    ap.add_argument("--method", action="append", choices=("precise", "approximate"))
    ap.add_argument("--h-contact", action="append", type=float, help="patch element size (µm), repeatable")
    ap.add_argument("--margin", type=float, default=15.0, help="patch margin (µm)")
    ap.add_argument("--no-pictures", action="store_true")
    args = ap.parse_args(argv)
    try:
        case = load_case(args.case)
        hs = args.h_contact or [4.0]
        if any(not (0.5 <= h <= 50.0) for h in hs):
            raise ValueError(f"--h-contact {hs}: each must lie in [0.5, 50] µm")
        for method in args.method or list(case.conjugate.methods):
            for h in hs:
                refine_design(case, method, Path(args.out), h, args.margin, pictures=not args.no_pictures)
    except (CaseError, FileNotFoundError, ValueError) as exc:
        print(f"refine: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
