"""One design evaluated in memory: conjugate zones, CS fit, backlash and manufacturability.

This is the objective function's body for the optimiser (``pipeline/optimise/search.py``): the
conjugate, profile and backlash stages of the pipeline for the precise design, with no files. The
conjugate and profile steps are the stages' own functions; only the backlash is computed another way,
over the engagement sector, with the same numbers:

- conjugate: :func:`conjugate.envelope.solver.solve` (the conjugate stage's solver; the seeding grids and the
  zone tolerance are settings, ``[optimise] n_flank / n_wg / zone_tol_deg``);
- fit and tooth space: :func:`conjugate.profile.build.fit_input` and
  :func:`conjugate.profile.build.build_profile`, the profile stage's (keep-out paths, the rounded tooth's
  continuous clearance, the ``lsq`` clearance shift, ``cs_profile.offset``);
- backlash: :mod:`conjugate.backlash.sector` over the engagement sector only (statistics), and
  the continuous minimum over a quarter cycle φ1 ∈ [0°, 90°] (interference anywhere on the cycle,
  by symmetry) and near the minor axis (tip clearance), with the FS root fillets and root land in
  the FS chain and, beyond φ1 = 60°, the CS chain of two tooth spaces (the tooth faces the CS
  tooth between them at the minor axis; :func:`conjugate.backlash.sector.quarter_check`).

``tests/test_design_eval.py`` checks the result against the stages on the case's rounded tooth, with
and without ``cs_profile.offset``. Units: mm, degrees, µm for backlash. :func:`evaluate` never raises
for a bad design: the result says which step failed and why.
"""
from __future__ import annotations

import dataclasses
import math
import time
import traceback
from dataclasses import dataclass, field

from conjugate.backlash.cycle import fs_tooth_pieces, statistics
from conjugate.backlash.sector import SectorGap, engaged_backlash, quarter_check, two_space_pieces
from conjugate.profile.build import build_profile, fit_input
from conjugate.geometry.dca import DCAFlank
from conjugate.geometry.distance import Chain
from conjugate.motion.tabulated import precise_kinematics
from conjugate.geometry.manufacture import ToothBlank
from conjugate.envelope.solver import solve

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
    """``case`` with the tooth the search writes (``pipeline.optimise.search.design_raw``): the settings'
    tip round and the chosen root fillet, floored to 1 nm as in the written case file."""
    rf = math.floor(root_fillet * 1e6) / 1e6
    return dataclasses.replace(case, dca=dataclasses.replace(case.dca, tip_round=st.tip_round, root_fillet=rf))


def backlash_step(case, ts, zones_phi1_deg, st: EvalSettings, root_fillet: float):
    """The backlash of the CS tooth space ``ts`` against ``case``'s FS tooth (precise kinematics): the
    engaged statistics over the zones (µm, with ``range_um``) and the quarter-cycle check
    (:func:`conjugate.backlash.sector.quarter_check`, the FS chain with root fillets ``root_fillet`` and
    root land). Returns (statistics, check)."""
    kin = precise_kinematics(case)
    cs = Chain.from_pieces(ts.pieces, "right")
    sg = SectorGap(Chain.from_pieces(fs_tooth_pieces(DCAFlank.from_case(case)), "left"), cs, kin)
    b = engaged_backlash(sg, zones_phi1_deg, st.backlash_spacing_deg)
    s = statistics(b, case.backlash.contact_tol_um, case.backlash.interference_tol_um)
    s["range_um"] = s["max_um"] - s["min_um"]
    fs_full = (Chain.from_pieces(ToothBlank.from_case(case).pieces_with_root(root_fillet), "left")
               if root_fillet > 0 else sg.fs)
    cs2 = Chain.from_pieces(two_space_pieces(ts.pieces, case.gear.zc), "right")
    qc = quarter_check(SectorGap(fs_full, cs, kin), SectorGap(fs_full, cs2, kin), st.check_step_deg,
                       minor_window_deg=MINOR_WINDOW_DEG)
    return s, qc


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
        grids = dataclasses.replace(case.conjugate, n_flank=st.n_flank, n_wg=st.n_wg, zone_tol_deg=st.zone_tol_deg)
        res = solve(dataclasses.replace(case, conjugate=grids), "precise")
        right = [z for z in res.zones if z.flank == "right"]
        ev.zones_phi1_deg = [list(z.phi1_deg) for z in right]
        ev.zones_phi_deg = [list(z.phi_deg) for z in right]
        ev.zone_ends = [list(z.ends) for z in right]
        # both flanks on both major axes: 4 copies of the right flank's zones per cycle (no overlap)
        ev.coverage = 4 * sum(z.phi_deg[1] - z.phi_deg[0] for z in right) / 360.0
        q, edge = fit_input(res)      # the flank's points (fitted) and the edge breaks' paths (keep-out)
        ev.seconds["conjugate"] = time.perf_counter() - t

        step, t = "profile", time.perf_counter()
        fr, ts = build_profile(case, "precise", q, edge)
        ev.fit = {"rho_concave_mm": fr.fit.rho_c, "rho_convex_mm": fr.fit.rho_v, "line_mm": fr.fit.L,
                  "deviation_max_um": fr.max_um, "deviation_rms_um": fr.rms_um, "n_points": int(len(q)),
                  "vector": fr.fit.vector().tolist(), "r_tip_mm": ts.r_tip, "r_bottom_mm": ts.r_bottom}
        ev.seconds["profile"] = time.perf_counter() - t

        step, t = "backlash", time.perf_counter()
        ev.backlash, qc = backlash_step(case, ts, ev.zones_phi1_deg, st, ev.mfg["root_fillet_mm"])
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
