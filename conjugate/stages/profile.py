"""``python -m conjugate.stages.profile CASE.toml --out results``: fit the CS flank, build the tooth space.

Per method, reads ``results/<case>/<method>/cs_conjugate.csv`` (the conjugate stage's valid
points of the right CS flank) and writes, atomically, into the same folder:
``cs_profile.json`` (fit parameters, residuals, the tooth space's pieces, provenance),
``cs_profile.csv`` (the tooth-space curve, densely sampled), ``cs_profile.dxf`` (FS tooth and
CS tooth space); and ``results/<case>/cs_profile_compare.png`` for both methods.

Which points each arc fits follows from the geometry (documented in docs/profile_backlash.md):
zone I (FS convex tip arc near the major axis, then the FS line) lies deep in the tooth space
and curves with its centre in the space → the CS concave arc and the line; zone II (the FS
convex arc again, φ1 ≈ 16–47°) lies towards the CS tip, centre in the CS material → the
CS convex arc. The fit assigns every point to the piece it projects on.
"""
from __future__ import annotations

import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

from casefile.cli import case_or_exit, stage_parser
from casefile.output import provenance, save_figure, write_csv, write_json

from conjugate.profile.arcfit import FitResult
from conjugate.profile.build import build_profile, split_edge_points
from conjugate.profile.toothspace import TIP_RULES, CSToothSpace

__all__ = ["load_conjugate_points", "main"]

PAPER_RADII = {"approximate": {"concave": 0.6170, "convex": 0.5505},
               "precise": {"concave": 0.6278, "convex": 0.5037}}



def load_conjugate_points(path: str | Path, with_segments: bool = False):
    """(n, 2) points (x2, y2) of cs_conjugate.csv, ordered bottom → tip (y2 descending); with
    ``with_segments`` also each point's FS segment name and φ1 (deg) (arrays of n)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path} missing: run `make conjugate` first")
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise ValueError(f"{path} holds no conjugate points (the design has no valid conjugate)")
    if not {"x2", "y2"} <= set(rows[0]):
        raise ValueError(f"{path}: expected columns x2, y2")
    q = np.array([[float(r["x2"]), float(r["y2"])] for r in rows])
    order = np.argsort(-q[:, 1], kind="stable")
    if not with_segments:
        return q[order]
    seg = np.array([r.get("segment", "") for r in rows], dtype=object)
    phi1 = np.array([float(r.get("phi1_deg", "nan")) for r in rows])
    return q[order], seg[order], phi1[order]


def fillet_margins(ts: CSToothSpace, q: np.ndarray) -> dict:
    """Arc length (mm) on the concave / convex arc between the extreme conjugate point and the
    bottom / tip fillet's tangent point: > 0 means the fillets stay outside the fitted range."""
    out = {}
    for name, qi, end in (("right_concave", q[0], 0), ("right_convex", q[-1], 1)):
        arc = ts.pieces[ts.names.index(name)]
        sg = np.sign(arc.theta1 - arc.theta0)
        phq = math.atan2(qi[1] - arc.center[1], qi[0] - arc.center[0])
        th_end = arc.theta0 if end == 0 else arc.theta1
        d = (phq - th_end + math.pi) % (2 * math.pi) - math.pi
        out[("bottom" if end == 0 else "tip") + "_fillet_margin_mm"] = float(d * sg * (1 if end == 0 else -1)
                                                                          * arc.radius)
    return out


def profile_record(case, method: str, q: np.ndarray, fr: FitResult, ts: CSToothSpace, seconds: float) -> dict:
    ft = fr.fit
    from conjugate.geometry.dca import DCAFlank

    fl = DCAFlank.from_case(case)
    a = case.neutral.major_radius
    piece_ids = {2: "concave", 1: "line", 0: "convex"}
    return {
        **provenance(case),
        "method": method,
        "fit_mode": fr.mode,
        "n_points": int(len(q)),
        "fit": {
            "rho_concave_mm": ft.rho_c, "rho_convex_mm": ft.rho_v,
            "center_concave_mm": ft.Cc.tolist(), "center_convex_mm": ft.Cv.tolist(),
            "join_concave_line_mm": ft.T.tolist(), "join_line_convex_mm": ft.V.tolist(),
            "line_length_mm": ft.L, "line_angle_deg": math.degrees(ft.alpha),
            "joined_directly": bool(ft.L == 0.0),
            "points_per_piece": {piece_ids[i]: int(np.sum(fr.pieces == i)) for i in (2, 1, 0)},
            "deviation_max_um": fr.max_um, "deviation_rms_um": fr.rms_um,
            "deviation_min_um": float(fr.deviation_um.min()),
            "iterations": fr.iterations,
            **({"optimizer": fr.optimizer} if fr.optimizer is not None else {}),
            **({"offset_mm": case.cs_profile.offset} if case.cs_profile.offset > 0 else {}),
            **({"clearance_shift_mm": fr.optimizer["clearance_shift_mm"]} if fr.mode == "lsq" else {}),
        },
        "lsq_fit": {"rho_concave_mm": fr.lsq.rho_c, "rho_convex_mm": fr.lsq.rho_v,
                    "deviation_max_um": float(np.abs(fr.lsq_deviation_um).max()),
                    "deviation_rms_um": float(np.sqrt(np.mean(fr.lsq_deviation_um**2))),
                    "deviation_min_um": float(fr.lsq_deviation_um.min())},
        "paper_radii_mm": PAPER_RADII.get(method),
        "tooth_space": ts.to_json(),
        "clearance": {"c_tip_mm": case.cs_profile.c_tip,
                      "bottom_clearance_mm": ts.r_bottom - (a + fl.y_tip),
                      "tip_clearance_mm": ts.r_tip - (a + fl.y_root),
                      "tip_rule": ts.tip_rule, "tip_rule_text": TIP_RULES[ts.tip_rule],
                      **fillet_margins(ts, q)},
        "g1_defect": dict(zip(("gap_mm", "kink_rad"), ts.g1_defect())),
        "seconds": seconds,
    }


def compare_plot(case, data: dict, path: Path) -> None:
    """Write :func:`compare_figure` to ``path`` (PNG)."""
    save_figure(compare_figure(case, data), path)


def compare_figure(case, data: dict):
    """Both designs' tooth spaces with their conjugate points (left), and the right flank with every
    conjugate point shown at its foot on the fitted chain plus ``mag`` times its deviation (right);
    each panel framed on what it shows (its curves and points, 4 % padding)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(13, 6.5))
    mag = 500.0
    m = case.gear.m                 # sampling follows the gear
    shown_all = []
    for (method, (q, fr, ts)), col in zip(data.items(), ("C0", "C3")):
        s = ts.sample(0.003 * m)
        ax[0].plot(s["x2"], s["y2"], color=col, lw=1, label=f"{method}: CS tooth space")
        ax[0].plot(q[:, 0], q[:, 1], ".", color=col, ms=1.5, label=f"{method}: conjugate points")
        ft = fr.fit
        # deviation magnified along the fitted normal: point shown at foot + mag·deviation
        dev = fr.deviation_um * 1e-3
        sm = ts.sample(0.0015 * m)
        xy = np.column_stack([sm["x2"], sm["y2"]])
        # approximate normal at each point from the chain's own geometry
        t = (q - ft.T) @ ft.d
        nrm = np.where((t < 0)[:, None], (ft.Cc - q) / np.linalg.norm(ft.Cc - q, axis=1)[:, None],
                       np.where((t > ft.L)[:, None], (q - ft.Cv) / np.linalg.norm(q - ft.Cv, axis=1)[:, None],
                                ft.n[None]))
        foot = q - dev[:, None] * nrm
        shown = foot + mag * dev[:, None] * nrm
        right = xy[:, 0] > 0      # the right half of the tooth space: bottom middle → tip middle
        ax[1].plot(xy[right, 0], xy[right, 1], color=col, lw=0.8)
        ax[1].plot(shown[:, 0], shown[:, 1], ".", color=col, ms=2,
                   label=f"{method}: points, deviation ×{mag:.0f} (max {fr.max_um:.3f} µm)")
        shown_all += [shown, xy[right]]
    pts = np.concatenate(shown_all)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.04 * float(max(hi - lo))
    ax[1].set_xlim(lo[0] - pad, hi[0] + pad)
    ax[1].set_ylim(lo[1] - pad, hi[1] + pad)
    for a in ax:
        a.set_aspect("equal", adjustable="box")
        a.set_xlabel("x2 (mm)")
        a.set_ylabel("y2 (mm)")
        a.legend(fontsize=7, loc="best")
    ax[0].set_title(f"{case.name}: CS tooth space (S2)")
    ax[1].set_title("right flank; conjugate-point deviation magnified")
    return fig


def main(argv: list[str] | None = None) -> int:
    args = stage_parser("python -m conjugate.stages.profile", __doc__.splitlines()[0]).parse_args(argv)
    case = case_or_exit(args.case)
    from conjugate.stages.dxf import write_dxf

    root = Path(args.out) / case.name
    data = {}
    for method in case.conjugate.methods:
        t0 = time.perf_counter()
        d = root / method
        try:
            q, edge = split_edge_points(*load_conjugate_points(d / "cs_conjugate.csv", with_segments=True))
            fr, ts = build_profile(case, method, q, edge)
        except (FileNotFoundError, ValueError) as exc:   # no or too few conjugate points, a fit that fails
            print(f"error: {case.name}/{method}: no CS profile: {exc}", file=sys.stderr)
            return 2
        dt = time.perf_counter() - t0
        write_json(d / "cs_profile.json", profile_record(case, method, q, fr, ts, dt))
        s = ts.sample(0.0005)
        write_csv(d / "cs_profile.csv", ["s_mm", "x2_mm", "y2_mm", "piece", "piece_name"],
                  [s["s"], s["x2"], s["y2"], s["piece"], [ts.names[i] for i in s["piece"]]])
        write_dxf(case, ts, d / "cs_profile.dxf")
        data[method] = (q, fr, ts)
        print(f"[profile] {case.name}/{method}: concave {fr.fit.rho_c:.4f} mm, convex {fr.fit.rho_v:.4f} mm, "
              f"line {fr.fit.L * 1e3:.1f} µm, max dev {fr.max_um:.3f} µm, rms {fr.rms_um:.3f} µm ({dt:.2f} s)")
    compare_plot(case, data, root / "cs_profile_compare.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
