"""The search's objective and constraints on one evaluation (``docs/optimise.md``).

A design that breaks a constraint scores PENALTY + the sum of its normalised violations (any
feasible design beats any infeasible one, the less infeasible the better); a design whose
evaluation fails scores FAILED. Lengths mm, backlash µm, zones deg.
"""
from __future__ import annotations

import math

from casefile.schema import Optimise

PENALTY = 1.0e3     # added to the violations of an infeasible design
FAILED = 1.0e4      # a design whose evaluation failed (bad geometry, no fit, ...)
SEARCH_GAP_MARGIN_UM = 2e-4   # the search's no-interference limit, tightened by its check's sampling error


def constraints(ev: dict, opt: Optimise, m: float, gap_margin_um: float = 0.0) -> dict:
    """Each constraint as (value, limit, normalised violation ≥ 0) from an evaluation dict.

    ``gap_margin_um`` tightens the no-interference limit: the search uses SEARCH_GAP_MARGIN_UM, since
    its continuous-minimum check (0.25° sampling, then refined) can miss up to ~7e-5 µm of the
    verification's (0.05°; measured over the 30 best designs of the dca_mfg search, where the
    constraint is active) and the written design must pass the verification's plain limit."""
    if not ev.get("ok"):
        return {}
    f = ev["mfg"]
    rows = {
        "root_fillet_mm": (f["root_fillet_mm"], opt.min_root_fillet, m),
        "root_land_mm": (f["root_land_mm"], opt.min_root_land, m),
        "tip_thickness_mm": (f["tip_thickness_mm"], opt.min_tip_thickness, m),
        "tip_clearance_mm": (ev["tip_clearance_um"] * 1e-3, opt.min_tip_clearance, m),
        "min_gap_um": (ev["min_gap_um"], -opt.max_interference_um + gap_margin_um, 1.0),
    }
    if opt.tip_round > 0:
        rows["tip_flat_mm"] = (f["tip_flat_mm"], 0.0, m)
        rows["tip_round_above_A_mm"] = (f["tip_round_above_A_mm"], 0.0, m)
    return {k: {"value": v, "limit": lim, "violation": max(0.0, (lim - v) / s)} for k, (v, lim, s) in rows.items()}


def zone_mismatch(zones: list, target: tuple) -> float:
    """sqrt(Σ (bound − target bound)²) (deg) over the zones paired in order, plus 90° per missing or
    extra zone (a Euclidean distance: one smooth cone at the target, easy for Nelder–Mead)."""
    n = min(len(zones), len(target))
    d = sum((a - b) ** 2 for z, t in zip(zones[:n], target[:n]) for a, b in zip(z, t))
    return math.sqrt(d) + 90.0 * abs(len(zones) - len(target))


def score(ev: dict, opt: Optimise, m: float, gap_margin_um: float = 0.0) -> tuple[float, bool, float]:
    """(objective J to minimise, feasible, raw objective without penalty); ``gap_margin_um``: as in
    :func:`constraints` (the search's scores use SEARCH_GAP_MARGIN_UM, the verification none)."""
    if not ev.get("ok"):
        return FAILED, False, math.nan
    spread = ev["backlash"]["std_um" if opt.backlash_spread == "std" else "range_um"]
    c = ev["coverage"]
    if opt.objective == "contact":
        j = -c / opt.contact_scale
    elif opt.objective == "backlash":
        j = spread / opt.backlash_scale_um
    elif opt.objective == "mix":
        j = -opt.weight_contact * c / opt.contact_scale + opt.weight_backlash * spread / opt.backlash_scale_um
    else:
        j = zone_mismatch(ev["zones_phi1_deg"], opt.target_zones)
    viol = sum(r["violation"] for r in constraints(ev, opt, m, gap_margin_um).values())
    if viol > 0:
        return PENALTY + viol, False, j
    return j, True, j


