"""The CS flank fit and tooth space of one design from its conjugate points (pure; no I/O): the
profile stage's computation (:mod:`conjugate.stages.profile` reads ``cs_conjugate.csv`` and writes
the files) and the optimiser's (:mod:`pipeline.optimise.evaluate`, from the solver's result).

The flank's points are fitted; the FS edge breaks' envelope points (tip round, root fillet) and the
method's tip-corner trace near the flank are keep-out paths the fit must clear. S2, mm.
"""
from __future__ import annotations

import numpy as np

from conjugate.profile.arcfit import FitResult, clearance_shift, fit_flank
from conjugate.profile.toothspace import CSToothSpace

EDGE_SEGMENTS = ("tip_round", "root_fillet")   # FS edge breaks: their envelopes bound the CS, not fit it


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
