"""``python -m conjugate.cs_profile CASE.toml --out results``: fit the CS flank, build the tooth space.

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

from .arcfit import FitResult, fit_flank
from .toothspace import CSToothSpace

__all__ = ["CSToothSpace", "load_conjugate_points", "build_profile", "main"]

PAPER_RADII = {"approximate": {"concave": 0.6170, "convex": 0.5505},
               "precise": {"concave": 0.6278, "convex": 0.5037}}


EDGE_SEGMENTS = ("tip_round", "root_fillet")   # FS edge breaks: their envelopes bound the CS, not fit it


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


def split_edge_points(q: np.ndarray, seg: np.ndarray, phi1_deg: np.ndarray) -> tuple[np.ndarray, list]:
    """Split conjugate points into the flank's (fitted; the input order kept) and the edge breaks'
    (tip round, root fillet): their envelopes bound the swept region beyond the flank's zones, as
    the sharp corner's path does, so the CS must keep clear of them but is not fitted to them.
    Returns (flank points, edge paths: one array per segment, ordered by φ1)."""
    edge = np.isin(seg, EDGE_SEGMENTS)
    paths = []
    for name in EDGE_SEGMENTS:
        m = seg == name
        if np.any(m):
            paths.append(q[m][np.argsort(phi1_deg[m], kind="stable")])
    return q[~edge], paths


def corner_trace(case, method: str, n: int = 9001) -> np.ndarray:
    """S2 path (n, 2) of the right flank's tip end (u = 0: the sharp tip corner, or the tip round's
    tangent point on the tip circle) for x ∈ [0°, 90°], by the method's own kinematics: beyond a
    zone's tip end the swept region is bounded by this path (sharp tooth) or by the round's
    envelope, so a fitted CS must not cut it either (mm)."""
    from .dca import DCAFlank
    from .kinematics import Kinematics, rotate

    fl = DCAFlank.from_case(case)
    mo = Kinematics.from_case(case, method)(np.radians(np.linspace(0.0, 90.0, n)))
    return rotate(mo.beta, fl.point(np.zeros(n))) + mo.p


def _near_flank(tr: np.ndarray, q: np.ndarray, band_mm: float) -> np.ndarray:
    y_lo, y_hi = q[:, 1].min() - 0.1, q[:, 1].max()
    tr = tr[(tr[:, 1] >= y_lo) & (tr[:, 1] <= y_hi)]
    if len(tr) == 0:
        return tr
    xi = np.interp(tr[:, 1], q[::-1, 1], q[::-1, 0])
    return tr[np.abs(tr[:, 0] - xi) < band_mm]


def fit_input(res) -> tuple[np.ndarray, list]:
    """What the profile stage fits, from an in-memory conjugate result (``conjugate.solver.solve``)
    instead of ``cs_conjugate.csv``: the flank's points ordered bottom → tip and the edge breaks'
    paths (:func:`split_edge_points`), the same arrays the stage reads back from the file."""
    p = res.points()
    q = np.column_stack([p["x2"], p["y2"]])
    seg = np.array([res.flank.segment_names[int(s)] for s in p["segment"]], dtype=object)
    order = np.argsort(-q[:, 1], kind="stable")
    return split_edge_points(q[order], seg[order], np.degrees(p["phi1"])[order])


def keep_out_points(case, method: str, q: np.ndarray, band_mm: float = 0.02) -> np.ndarray:
    """Tip-corner trace points near the flank: within ``band_mm`` of the conjugate points' y2 range
    and no further than ``band_mm`` in x2 from the nearest conjugate point's x2 (the rest is far
    from the fitted arcs and cannot be cut)."""
    return _near_flank(corner_trace(case, method), q, band_mm)


def build_profile(case, method: str, q: np.ndarray, edge: list | None = None) -> tuple[FitResult, CSToothSpace]:
    """Fit the flank to points q and build the tooth space (pure; no I/O).

    In "clearance" mode the fit also keeps clear of the method's FS tip-corner trace and of the
    edge paths ``edge`` (the tip round's and root fillet's envelope points, :func:`split_edge_points`,
    near the flank as the trace); for a rounded FS tooth the constraint holds continuously along
    every path (``arcfit.fit_flank(continuous=True)``).
    """
    from .dca import DCAFlank

    ko = None
    if case.cs_profile.fit == "clearance":
        ko = keep_out_points(case, method, q)
        if edge:
            ko = [ko] + [e for e in (_near_flank(p, q, 0.02) for p in edge) if len(e)]
    rounded = DCAFlank.from_case(case).rounded
    fr = fit_flank(q, case.cs_profile.fit, keep_out=ko, continuous=rounded)
    delta = case.cs_profile.offset
    if delta > 0:   # tolerance study: the fitted flank moved into the CS material by delta (added backlash)
        import dataclasses

        fr = dataclasses.replace(fr, fit=fr.fit.offset(delta), deviation_um=fr.deviation_um + delta * 1e3)
    return fr, CSToothSpace.from_case(case, fr.fit, method)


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
    from .dca import DCAFlank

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
                      "tip_rule": "c_tip" if abs(ts.r_tip - (a + fl.y_root + case.cs_profile.c_tip)) < 1e-12
                      else "fully rounded CS tip (convex arc does not reach the c_tip circle inside the tooth)",
                      **fillet_margins(ts, q)},
        "g1_defect": dict(zip(("gap_mm", "kink_rad"), ts.g1_defect())),
        "seconds": seconds,
    }


def compare_plot(case, data: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(13, 6.5))
    mag = 500.0
    for (method, (q, fr, ts)), col in zip(data.items(), ("C0", "C3")):
        s = ts.sample(0.001)
        ax[0].plot(s["x2"], s["y2"], color=col, lw=1, label=f"{method}: CS tooth space")
        ax[0].plot(q[:, 0], q[:, 1], ".", color=col, ms=1.5, label=f"{method}: conjugate points")
        ft = fr.fit
        # deviation magnified along the fitted normal: point shown at foot + mag·deviation
        dev = fr.deviation_um * 1e-3
        sm = ts.sample(0.0005)
        xy = np.column_stack([sm["x2"], sm["y2"]])
        right = xy[:, 0] > 0
        ax[1].plot(xy[right, 0], xy[right, 1], color=col, lw=0.8)
        # approximate normal at each point from the chain's own geometry
        t = (q - ft.T) @ ft.d
        nrm = np.where((t < 0)[:, None], (ft.Cc - q) / np.linalg.norm(ft.Cc - q, axis=1)[:, None],
                       np.where((t > ft.L)[:, None], (q - ft.Cv) / np.linalg.norm(q - ft.Cv, axis=1)[:, None],
                                ft.n[None]))
        foot = q - dev[:, None] * nrm
        shown = foot + mag * dev[:, None] * nrm
        ax[1].plot(shown[:, 0], shown[:, 1], ".", color=col, ms=2,
                   label=f"{method}: points, deviation ×{mag:.0f} (max {fr.max_um:.3f} µm)")
    for a in ax:
        a.set_aspect("equal")
        a.set_xlabel("x2 (mm)")
        a.set_ylabel("y2 (mm)")
        a.legend(fontsize=7)
    ax[0].set_title(f"{case.name}: CS tooth space (S2)")
    ax[1].set_title("right flank; conjugate-point deviation magnified")
    ax[1].set_xlim(0.15, 0.55)
    ax[1].set_ylim(25.45, 26.05)
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> int:
    args = stage_parser("python -m conjugate.cs_profile", __doc__.splitlines()[0]).parse_args(argv)
    case = case_or_exit(args.case)
    from .dxf import write_dxf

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
