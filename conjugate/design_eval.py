"""One design evaluated in memory: conjugate zones, CS fit, backlash and manufacturability.

This is the objective function's body for the optimiser (``pipeline/optimise.py``): the
conjugate, fit and backlash stages of the pipeline for the precise design, with no files and
with the expensive parts replaced by equivalents that give the same numbers:

- conjugate: :func:`conjugate.fastkin.solve_precise` (tabulated arc length, pose-only cover
  test; the seeding grids are settings, ``[optimise] n_flank / n_wg``);
- fit: the "clearance" fit of :func:`conjugate.arcfit.fit_flank` with closed-form Jacobians
  (:func:`clearance_fit`, the same optimum);
- tooth space: :meth:`conjugate.toothspace.CSToothSpace.from_case` (its tip-circle scan is
  vectorised);
- backlash: :mod:`conjugate.backlash_sector` over the engagement sector only (statistics), and
  the continuous minimum over a quarter cycle φ1 ∈ [0°, 90°] (interference anywhere on the cycle,
  by symmetry) and near the minor axis (tip clearance), with the FS root fillets and root land in
  the FS chain and, beyond φ1 = 60°, the CS chain of two tooth spaces (the tooth faces the CS
  tooth between them at the minor axis; :func:`conjugate.backlash_sector.quarter_check`).

Units: mm, degrees, µm for backlash. :func:`evaluate` never raises for a bad design: the result
says which step failed and why.
"""
from __future__ import annotations

import dataclasses
import math
import time
import traceback
from dataclasses import dataclass, field

import numpy as np

from .arcfit import fit_flank
from .backlash import fs_tooth_pieces, statistics
from .backlash_sector import SectorGap, engaged_backlash, quarter_check, two_space_pieces
from .dca import DCAFlank
from .distance import Chain
from .fastkin import solve_precise
from .manufacture import ToothBlank
from .toothspace import CSToothSpace

MINOR_WINDOW_DEG = 10.0   # tip clearance: teeth within ±10° of the minor axis (as fem's tip_clearance)


@dataclass(frozen=True)
class EvalSettings:
    """How a design is evaluated (the ``[optimise]`` keys that affect one evaluation)."""

    n_flank: int = 200
    n_wg: int = 361
    zone_tol_deg: float = 1e-4
    backlash_spacing_deg: float = 0.2    # φ spacing of the engaged samples
    check_step_deg: float = 0.25         # φ1 sampling of the continuous minimum
    root_fillet_max: float = 0.127       # mm: the root fillet is the largest ≤ this that keeps min_root_land
    min_root_land: float = 0.03175       # mm
    tip_round: float = 0.03175           # mm (the design's tip round)


# ---------------------------------------------------------------------------- fit
def deviation_jacobian(v: np.ndarray, q: np.ndarray) -> np.ndarray:
    """∂(signed deviation)/∂(xT, yT, α, L, ρc, ρv) of :func:`conjugate.arcfit._deviation` at
    points q (n, 2): (n, 6), closed form per piece (the piece each point projects to)."""
    xT, yT, al, L, rc, rv = v
    d = np.array([math.cos(al), math.sin(al)])
    n = np.array([d[1], -d[0]])
    T = np.array([xT, yT])
    rel = q - T
    t = rel @ d
    J = np.empty((len(q), 6))
    # concave: rc − |q − (T + rc n)|
    w = q - (T + rc * n)
    e = w / np.linalg.norm(w, axis=1)[:, None]
    Jc = np.column_stack([e[:, 0], e[:, 1], rc * (e @ d), np.zeros(len(q)), 1 + e @ n, np.zeros(len(q))])
    # line: (q − T)·n
    Jl = np.column_stack([np.full(len(q), -n[0]), np.full(len(q), -n[1]), rel @ d, np.zeros((len(q), 3))])
    # convex: |q − (T + L d − rv n)| − rv
    w = q - (T + L * d - rv * n)
    e = w / np.linalg.norm(w, axis=1)[:, None]
    Jv = np.column_stack([-e[:, 0], -e[:, 1], L * (e @ n) + rv * (e @ d), -(e @ d), np.zeros(len(q)), e @ n - 1])
    sel = np.where(t < 0, 0, np.where(t <= L, 1, 2))[:, None]
    J[:] = np.where(sel == 0, Jc, np.where(sel == 1, Jl, Jv))
    return J


def lsi(E: np.ndarray, f: np.ndarray, G: np.ndarray, h: np.ndarray) -> np.ndarray:
    """min ||E x − f|| subject to G x ≥ h (E full column rank): Lawson & Hanson's LSI → LDP → NNLS
    (Solving Least Squares Problems, 1974, ch. 23). Raises ValueError if the constraints are
    inconsistent."""
    from scipy import linalg, optimize

    Q, R = np.linalg.qr(E)
    Qf = Q.T @ f
    Gt = linalg.solve_triangular(R, G.T, trans="T").T     # G R⁻¹
    ht = h - Gt @ Qf
    n = E.shape[1]
    A = np.vstack([Gt.T, ht[None, :]])
    b = np.zeros(n + 1)
    b[n] = 1.0
    u, _ = optimize.nnls(A, b, maxiter=50 * A.shape[1])
    r = A @ u - b
    if abs(r[n]) < 1e-14:
        raise ValueError("LSI: inconsistent constraints")
    y = -r[:n] / r[n]
    return linalg.solve_triangular(R, y + Qf)


def clearance_fit_gn(q: np.ndarray, keep_out: np.ndarray, max_iter: int = 40):
    """The "clearance" fit (see :func:`clearance_fit`) by Gauss–Newton steps whose linearised
    constraints are kept exactly: each step solves the least-squares problem with inequality
    constraints :func:`lsi` (closed-form Jacobians). Converges in a few steps where SLSQP takes
    tens; falls back to :func:`clearance_fit` if it does not converge in ``max_iter`` steps."""
    from .arcfit import _SCALE, UM, FitResult, FlankFit, _deviation

    lsq_r = fit_flank(q, "lsq")
    v0 = lsq_r.fit.vector()
    qc = np.concatenate([q, keep_out]) if len(keep_out) else q
    nq = len(q)
    S = _SCALE / UM
    z = np.zeros(6)
    lb = np.full(6, -np.inf)
    lb[3] = -v0[3] / UM
    full = None
    try:
        for it in range(max_iter):
            v = v0 + z * _SCALE
            dall = _deviation(v, qc) / UM
            Jall = deviation_jacobian(v, qc) * S
            r, J = dall[:nq], Jall[:nq]
            # constraints: every conjugate point, the keep-out points within 1 µm of being cut
            # (the others cannot be reached by a step: checked below), and the bound L ≥ 0
            act = np.concatenate([np.arange(nq), nq + np.nonzero(dall[nq:] < 1.0)[0]]) if full is None else full
            G = np.vstack([Jall[act], np.eye(6)[3:4]])
            h = np.concatenate([-dall[act], [lb[3] - z[3]]])
            dz = lsi(J, -r, G, h)
            z = z + dz
            if np.max(np.abs(dz)) < 1e-6:    # µm: 1e-12 mm
                if full is None and (_deviation(v0 + z * _SCALE, qc) / UM).min() < -1e-7:
                    full = np.arange(len(qc))     # a dropped point is cut: keep them all
                    continue
                break
        else:
            raise ValueError("Gauss-Newton clearance fit did not converge")
        d = _deviation(v0 + z * _SCALE, qc) / UM
        if d.min() < -1e-6:
            raise ValueError("Gauss-Newton clearance fit cuts a point")
    except ValueError:
        return clearance_fit(q, keep_out)
    fit = FlankFit.from_vector(v0 + z * _SCALE)
    res = d[:nq]
    return FitResult(fit, "clearance", res, fit.piece_of(q), lsq_r.fit, lsq_r.deviation_um, it + 1)


def clearance_fit(q: np.ndarray, keep_out: np.ndarray):
    """The "clearance" fit of :func:`conjugate.arcfit.fit_flank`: least squares of the deviations
    of the points q subject to deviation ≥ 0 at every q and keep-out point, by SLSQP from the
    least-squares fit shifted clear (as ``fit_flank``), with the closed-form Jacobians of
    :func:`deviation_jacobian` instead of finite differences. Same optimum (to SLSQP's
    tolerance; ``tests/test_design_eval.py``). Raises ValueError as ``fit_flank`` does."""
    from scipy import optimize

    from .arcfit import _SCALE, UM, FitResult, FlankFit, _deviation

    lsq_r = fit_flank(q, "lsq")
    v0 = lsq_r.fit.vector()
    qc = np.concatenate([q, keep_out]) if len(keep_out) else q

    def res(z):
        return _deviation(v0 + z * _SCALE, q) / UM

    def jres(z):
        return deviation_jacobian(v0 + z * _SCALE, q) * (_SCALE / UM)

    def call(z):
        return _deviation(v0 + z * _SCALE, qc) / UM

    def jcall(z):
        return deviation_jacobian(v0 + z * _SCALE, qc) * (_SCALE / UM)

    lb = np.full(6, -np.inf)
    lb[3] = -v0[3] / UM
    lb[4], lb[5] = (1e-3 - v0[4]) / UM, (1e-3 - v0[5]) / UM
    z = np.zeros(6)
    shift = max(0.0, -call(z).min()) + 1e-3
    nvec = lsq_r.fit.n
    z[0] -= shift * nvec[0]
    z[1] -= shift * nvec[1]
    z[4] += shift
    z[5] -= shift
    z = np.maximum(z, lb)
    hist = []

    def obj(zz):
        r = res(zz)
        return float(r @ r)

    # constraint generation: SLSQP's cost grows with the number of constraints, and only a few are
    # active at the optimum; start from every 8th point (32nd keep-out point) and the lowest ones
    # at the start, add every point cut by
    # more than 1e-7 µm (with its neighbours) and repeat. The full problem's optimum solves the
    # subset problem, so the result is the full fit's.
    d0 = call(z)
    nq = len(q)
    sub = set(range(0, nq, 8)) | set(np.argsort(d0[:nq])[:16].tolist())
    if len(qc) > nq:
        sub |= set(range(nq, len(qc), 32)) | set((nq + np.argsort(d0[nq:])[:16]).tolist())
    nit = 0
    for _ in range(20):
        idx = np.array(sorted(sub))
        out = optimize.minimize(obj, z, jac=lambda zz: 2 * res(zz) @ jres(zz), method="SLSQP",
                                constraints=[{"type": "ineq", "fun": lambda zz:
                                              _deviation(v0 + zz * _SCALE, qc[idx]) / UM,
                                              "jac": lambda zz: deviation_jacobian(v0 + zz * _SCALE, qc[idx])
                                              * (_SCALE / UM)}],
                                bounds=list(zip(lb, [None] * 6)), options={"maxiter": 500, "ftol": 1e-12},
                                callback=lambda zz: hist.append(obj(zz)))
        nit += int(out.nit)
        z = out.x
        cut = np.nonzero(call(z) < -1e-7)[0]
        if len(cut) == 0:
            break
        for i in cut:
            sub.update(range(max(0, i - 2), min(len(qc), i + 3)))
    stalled = out.status == 8 and len(hist) >= 3 and np.ptp(hist[-3:]) <= 1e-5 * max(hist[-1], 1e-30)
    if not (out.success or stalled) or call(z).min() < -1e-6:
        raise ValueError(f"clearance arc fit did not converge: {out.message}; min deviation "
                         f"{call(z).min():.3g} µm")
    fit = FlankFit.from_vector(v0 + z * _SCALE)
    return FitResult(fit, "clearance", res(z), fit.piece_of(q), lsq_r.fit, lsq_r.deviation_um, nit)


def fast_fit(case, kin, flank, q: np.ndarray, edge: np.ndarray | None = None):
    """The CS flank fit of ``cs_profile.build_profile`` for the precise design (same keep-out
    points: the FS tip-corner trace near the conjugate points), by :func:`clearance_fit`."""
    if case.cs_profile.fit != "clearance":
        return fit_flank(q, case.cs_profile.fit)
    from .cs_profile import near_flank
    from .kinematics import rotate

    n = 9001   # as cs_profile.corner_trace / keep_out_points
    x = np.radians(np.linspace(0.0, 90.0, n))
    mo = kin(x)
    tr = rotate(mo.beta, flank.point(np.zeros(n))) + mo.p
    if edge is not None and len(edge):   # a rounded tooth: its edge envelopes are keep-out points too
        tr = np.vstack([tr, edge])
    tr = near_flank(tr, q, case.gear.m)
    return clearance_fit_gn(q, tr)


# ---------------------------------------------------------------------------- result
@dataclass
class Evaluation:
    """Everything the optimiser needs of one design (plain numbers, JSON-able via :meth:`to_dict`)."""

    ok: bool
    failed_step: str = ""
    error: str = ""
    zones_phi1_deg: list = field(default_factory=list)   # right flank, precise, φ1 (deg)
    zones_phi_deg: list = field(default_factory=list)    # the same in the undeformed angle
    zone_ends: list = field(default_factory=list)
    coverage: float = float("nan")      # fraction of a tooth's WG cycle in conjugate contact
    fit: dict = field(default_factory=dict)
    backlash: dict = field(default_factory=dict)      # engaged statistics (µm)
    min_gap_um: float = float("nan")    # continuous minimum over the cycle (µm; < 0: interference)
    min_gap_phi1_deg: float = float("nan")
    tip_clearance_um: float = float("nan")   # near the minor axis (µm)
    mfg: dict = field(default_factory=dict)   # root_fillet, root_land, tip_thickness, tip_flat (mm), ...
    seconds: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        from dataclasses import asdict

        d = asdict(self)
        for k, v in list(d.items()):
            if isinstance(v, float) and not math.isfinite(v):
                d[k] = None
        return d


def manufacturability(case, st: EvalSettings) -> dict:
    """Root fillet chosen by the rule (the largest ≤ root_fillet_max keeping min_root_land), the
    largest fillet that fits at all, root land at the chosen fillet, tip thickness, tip round fit."""
    tb = ToothBlank.from_case(case)
    rf_land = tb.max_fillet(st.min_root_land)
    rf = min(st.root_fillet_max, rf_land)
    land = tb.root_land(rf) if rf > 0 else tb.root_land(0.0)
    out = {"root_fillet_mm": rf, "root_fillet_max_for_land_mm": rf_land,
           "root_fillet_max_fit_mm": tb.max_fillet_axis(), "root_land_mm": land,
           "tip_thickness_mm": tb.tip_thickness(), "tip_round_mm": st.tip_round}
    if st.tip_round > 0:
        try:
            *_, flat, above = tb.tip_round(st.tip_round)
            out.update(tip_flat_mm=flat, tip_round_above_A_mm=above)
        except ValueError:
            out.update(tip_flat_mm=-1.0, tip_round_above_A_mm=-1.0)
    return out


def as_designed(case, st: EvalSettings, root_fillet: float):
    """``case`` with the tooth the search writes (``pipeline.optimise.design_raw``): the settings'
    tip round and the chosen root fillet, floored to 1 nm as in the written case file."""
    rf = math.floor(root_fillet * 1e6) / 1e6
    return dataclasses.replace(case, dca=dataclasses.replace(case.dca, tip_round=st.tip_round, root_fillet=rf))


def evaluate(case, st: EvalSettings = EvalSettings()) -> Evaluation:
    """Evaluate the precise design of ``case``'s DCA shape as the search writes it: its own tip round
    and root fillet are replaced by ``st.tip_round`` and the fillet the manufacturability rule
    chooses (:func:`as_designed`), so that the written case file re-evaluates to the same numbers.
    The sharp shape, then the rounded tooth, are validated by the loader's geometric checks."""
    ev = Evaluation(ok=False)
    step = "geometry"
    t = time.perf_counter()
    try:
        from casefile import CaseError
        from casefile.load import check_geometry

        check_geometry(dataclasses.replace(case, dca=dataclasses.replace(case.dca, tip_round=0.0, root_fillet=0.0)))
        ev.mfg = manufacturability(case, st)
        case = as_designed(case, st, ev.mfg["root_fillet_mm"])
        bad = DCAFlank.from_case(case).violation()      # the round's and the fillet's rules
        if bad:
            raise CaseError(*bad)
        ev.seconds["geometry"] = time.perf_counter() - t

        step, t = "conjugate", time.perf_counter()
        branches, zones, kin, flank = solve_precise(case, st.n_flank, st.n_wg, st.zone_tol_deg)
        zdeg = []
        for z in zones:
            mo = kin(np.array(z.x))
            zdeg.append((tuple(float(v) for v in np.degrees(mo.phi1)),
                         tuple(float(v) for v in np.degrees(mo.phi2 / kin.ratio)), z.ends))
        ev.zones_phi1_deg = [list(a) for a, _, _ in zdeg]
        ev.zones_phi_deg = [list(b) for _, b, _ in zdeg]
        ev.zone_ends = [list(c) for _, _, c in zdeg]
        # both flanks on both major axes: 4 copies of the right flank's zones per cycle (no overlap)
        ev.coverage = 4 * sum(b[1] - b[0] for _, b, _ in zdeg) / 360.0
        # the flank's points are fitted; a rounded tooth's edge breaks (tip round, root fillet) only bound
        # the fit, as in cs_profile.split_edge_points
        edge_ids = [i for i, nm in enumerate(flank.segment_names) if nm in ("tip_round", "root_fillet")]
        rows = [np.column_stack([b.q[b.valid & ~np.isin(b.segment, edge_ids), 0],
                                 b.q[b.valid & ~np.isin(b.segment, edge_ids), 1]]) for b in branches]
        edge = [b.q[b.valid & np.isin(b.segment, edge_ids)] for b in branches]
        edge = np.concatenate(edge) if edge else np.zeros((0, 2))
        q = np.concatenate(rows) if rows else np.zeros((0, 2))
        q = q[np.lexsort((q[:, 0], -q[:, 1]))]
        ev.seconds["conjugate"] = time.perf_counter() - t

        step, t = "fit", time.perf_counter()
        fr = fast_fit(case, kin, flank, q, edge)
        ev.fit = {"rho_concave_mm": fr.fit.rho_c, "rho_convex_mm": fr.fit.rho_v, "line_mm": fr.fit.L,
                  "deviation_max_um": fr.max_um, "deviation_rms_um": fr.rms_um, "n_points": int(len(q)),
                  "vector": fr.fit.vector().tolist()}
        ev.seconds["fit"] = time.perf_counter() - t

        step, t = "tooth_space", time.perf_counter()
        ts = CSToothSpace.from_case(case, fr.fit, "precise")
        ev.fit["r_tip_mm"], ev.fit["r_bottom_mm"] = ts.r_tip, ts.r_bottom
        ev.seconds["tooth_space"] = time.perf_counter() - t

        step, t = "backlash", time.perf_counter()
        cs = Chain.from_pieces(ts.pieces, "right")
        sg = SectorGap(Chain.from_pieces(fs_tooth_pieces(flank), "left"), cs, kin)
        b = engaged_backlash(sg, ev.zones_phi1_deg, st.backlash_spacing_deg)
        s = statistics(b, case.backlash.contact_tol_um, case.backlash.interference_tol_um)
        s["range_um"] = s["max_um"] - s["min_um"]
        ev.backlash = s
        rf = ev.mfg["root_fillet_mm"]
        fs_full = (Chain.from_pieces(ToothBlank.from_case(case).pieces_with_root(rf), "left") if rf > 0
                   else sg.fs)
        cs2 = Chain.from_pieces(two_space_pieces(ts.pieces, case.gear.zc), "right")
        qc = quarter_check(SectorGap(fs_full, cs, kin), SectorGap(fs_full, cs2, kin), st.check_step_deg,
                           minor_window_deg=MINOR_WINDOW_DEG)
        ev.min_gap_um, ev.min_gap_phi1_deg = qc.min_um, qc.min_phi1_deg
        ev.tip_clearance_um = qc.tip_clearance_um
        ev.seconds["backlash"] = time.perf_counter() - t
        ev.ok = True
    except Exception as exc:   # a design that fails a step is an infeasible design, not a crash
        ev.failed_step = step
        ev.error = f"{type(exc).__name__}: {exc}"
        if not isinstance(exc, ValueError):
            ev.error += "\n" + traceback.format_exc(limit=3)
    return ev
