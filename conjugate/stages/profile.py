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

from conjugate.profile.arcfit import FitResult, clearance_shift, fit_flank
from conjugate.profile.toothspace import TIP_RULES, CSToothSpace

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
    from conjugate.geometry.dca import DCAFlank
    from conjugate.motion.kinematics import Kinematics, rotate

    fl = DCAFlank.from_case(case)
    mo = Kinematics.from_case(case, method)(np.radians(np.linspace(0.0, 90.0, n)))
    return rotate(mo.beta, fl.point(np.zeros(n))) + mo.p


BAND_M = 0.063       # keep-out points: within this many modules of the conjugate points in x2 (0.02 mm on dca160)
BELOW_M = 0.315      # ... and from this many modules below the lowest conjugate point to the highest one in y2


def near_flank(tr: np.ndarray, q: np.ndarray, m: float) -> np.ndarray:
    """The points of a path tr (n, 2) near the flank points q (ordered bottom → tip, S2, mm): y2 from
    BELOW_M·m below the lowest point of q to its highest, x2 within BAND_M·m of q's x2 at that y2 (the
    rest is far from the fitted arcs and cannot be cut); ``m`` the module (mm)."""
    y_lo, y_hi = q[:, 1].min() - BELOW_M * m, q[:, 1].max()
    tr = tr[(tr[:, 1] >= y_lo) & (tr[:, 1] <= y_hi)]
    if len(tr) == 0:
        return tr
    xi = np.interp(tr[:, 1], q[::-1, 1], q[::-1, 0])
    return tr[np.abs(tr[:, 0] - xi) < BAND_M * m]


def fit_input(res) -> tuple[np.ndarray, list]:
    """What the profile stage fits, from an in-memory conjugate result (``conjugate.envelope.solver.solve``)
    instead of ``cs_conjugate.csv``: the flank's points ordered bottom → tip and the edge breaks'
    paths (:func:`split_edge_points`), the same arrays the stage reads back from the file."""
    p = res.points()
    q = np.column_stack([p["x2"], p["y2"]])
    seg = np.array([res.flank.segment_names[int(s)] for s in p["segment"]], dtype=object)
    order = np.argsort(-q[:, 1], kind="stable")
    return split_edge_points(q[order], seg[order], np.degrees(p["phi1"])[order])


def keep_out_points(case, method: str, q: np.ndarray) -> np.ndarray:
    """Tip-corner trace points near the flank (:func:`near_flank`)."""
    return near_flank(corner_trace(case, method), q, case.gear.m)


def build_profile(case, method: str, q: np.ndarray, edge: list | None = None) -> tuple[FitResult, CSToothSpace]:
    """Fit the flank to points q and build the tooth space (pure; no I/O).

    The fit keeps clear of the method's FS tip-corner trace and of the edge paths ``edge`` (the tip
    round's and root fillet's envelope points, :func:`split_edge_points`), near the flank
    (:func:`near_flank`); for a rounded FS tooth the clearance holds continuously along every path
    (``arcfit.fit_flank(continuous=True)``). "clearance": the constrained least-squares fit;
    "lsq": the plain least-squares shape moved along its normal into the CS material by its deepest
    cut of those points and paths (``arcfit.clearance_shift``, recorded as ``clearance_shift_mm``), so
    that neither design interferes without a hand-set offset. A line shorter than
    ``toothspace.MIN_PIECE_M``·m is refitted away (arcs joined directly).
    """
    import dataclasses

    from conjugate.geometry.dca import DCAFlank
    from conjugate.profile.toothspace import MIN_PIECE_M

    m = case.gear.m
    ko = [keep_out_points(case, method, q)] + [e for e in (near_flank(p, q, m) for p in (edge or [])) if len(e)]
    rounded = DCAFlank.from_case(case).rounded
    mode = case.cs_profile.fit
    try:
        fr = fit_flank(q, mode, keep_out=ko if mode == "clearance" else None, continuous=rounded,
                       min_line=MIN_PIECE_M * m)
    except ValueError as exc:
        raise fit_refusal(case, method, len(q), str(exc)) from None
    if mode == "lsq":
        shift = clearance_shift(fr.fit, q, ko, continuous=rounded)
        fr = dataclasses.replace(fr, fit=fr.fit.offset(shift), deviation_um=fr.deviation_um + shift * 1e3,
                                 optimizer={"clearance_shift_mm": shift})   # recorded as fit.clearance_shift_mm
    delta = case.cs_profile.offset
    if delta > 0:   # tolerance study: the fitted flank moved into the CS material by delta (added backlash)
        fr = dataclasses.replace(fr, fit=fr.fit.offset(delta), deviation_um=fr.deviation_um + delta * 1e3)
    return fr, CSToothSpace.from_case(case, fr.fit, method)


def fit_refusal(case, method: str, n_points: int, reason: str):
    """The :class:`casefile.CaseError` of a CS fit that fails: the key to change and how."""
    from casefile import CaseError

    from conjugate.profile.arcfit import MIN_POINTS

    mode = case.cs_profile.fit
    if n_points < MIN_POINTS or "do not change curvature" in reason:
        return CaseError("gear.w0_star", case.gear.w0_star, f"the conjugate zones of this gear give the {method} "
                         f"design {n_points} CS points, which a concave arc, a line and a convex arc cannot fit "
                         f"({reason}): change the deformation (gear.w0_star) or the FS tooth ([dca])")
    other = "lsq" if mode == "clearance" else "clearance"
    return CaseError("cs_profile.fit", mode, f"the {method} design's CS fit failed ({reason}); try "
                     f"cs_profile.fit = '{other}'")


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
