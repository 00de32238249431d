"""The report of a design search: ``report.md``, ``history.png`` and ``design.png``.

``design.png``: the start and the best design side by side: FS tooth and CS tooth space at the
major axis (S2, mm), the conjugate zones (φ1, right flank) and the no-load gap g(φ1) over a
quarter cycle (µm, precise kinematics, FS with its root fillets; ``conjugate.backlash.sector``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from casefile.output import save_figure, write_text


def _design_geometry(case, ev: dict):
    """(FS chain pieces S1, CS tooth space, kinematics, SectorGap over two spaces) of an evaluated design."""
    from conjugate.profile.arcfit import FlankFit
    from conjugate.backlash.cycle import fs_tooth_pieces
    from conjugate.backlash.sector import SectorGap, two_space_pieces
    from conjugate.geometry.dca import DCAFlank
    from conjugate.profile.toothspace import CSToothSpace
    from conjugate.geometry.distance import Chain
    from conjugate.motion.tabulated import precise_kinematics
    from conjugate.geometry.manufacture import ToothBlank

    fit = FlankFit.from_vector(ev["fit"]["vector"])
    ts = CSToothSpace.from_case(case, fit, "precise")
    rf = ev["mfg"]["root_fillet_mm"]
    fs = (ToothBlank.from_case(case).pieces_with_root(rf) if rf > 0 else fs_tooth_pieces(DCAFlank.from_case(case)))
    kin = precise_kinematics(case)
    sg = SectorGap(Chain.from_pieces(fs, "left"), Chain.from_pieces(two_space_pieces(ts.pieces, case.gear.zc),
                                                                      "right"), kin)
    return fs, ts, kin, sg


def _sample(pieces, ds=0.0005):
    from conjugate.geometry.curves import sample_chain

    return sample_chain(tuple(pieces), ds)


def design_figure(designs: list[tuple[str, object, dict]], path: Path) -> None:
    """designs: (label, case, evaluation dict) for the start and the best design."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from conjugate.motion.kinematics import rotate

    fig, ax = plt.subplots(1, 3, figsize=(17, 5.6), gridspec_kw={"width_ratios": [1.1, 0.9, 1.3]})
    cols = ("0.45", "C3")
    for k, ((label, case, ev), col) in enumerate(zip(designs, cols)):
        if not ev.get("ok"):
            ax[0].text(0.05, 0.9 - 0.1 * k, f"{label}: evaluation failed ({ev.get('failed_step')})",
                       transform=ax[0].transAxes, color=col)
            continue
        fs, ts, kin, sg = _design_geometry(case, ev)
        mo = kin(np.array([0.0]))
        p1 = _sample(fs)
        p2 = rotate(mo.beta[0], p1) + mo.p[0]
        cs = ts.sample(0.0005)
        ax[0].plot(cs["x2"], cs["y2"], color=col, lw=1.2, label=f"{label}: CS tooth space")
        ax[0].plot(p2[:, 0], p2[:, 1], "--", color=col, lw=1.0, label=f"{label}: FS tooth at φ1 = 0")
        for i, (lo, hi) in enumerate(ev["zones_phi1_deg"]):
            ax[1].barh(k, hi - lo, left=lo, color=col, alpha=0.8, edgecolor="k",
                       label=label if i == 0 else None)
            ax[1].text(0.5 * (lo + hi), k, f"{lo:.2f}–{hi:.2f}°", ha="center", va="center", fontsize=7,
                       color="w")
        x = np.radians(np.linspace(0.0, 90.0, 1801))
        g = sg.gap(x) * 1e3
        ax[2].plot(np.degrees(x), g, color=col, lw=1.0,
                   label=f"{label}: min {ev['min_gap_um']:.3g} µm, tip clearance {ev['tip_clearance_um']:.1f} µm")
        for lo, hi in ev["zones_phi1_deg"]:
            ax[2].axvspan(lo, hi, color=col, alpha=0.12)
    ax[0].set_aspect("equal")
    ax[0].set_xlabel("x2 (mm)")
    ax[0].set_ylabel("y2 (mm)")
    ax[0].set_title("FS tooth and CS tooth space at the major axis (S2)")
    ax[0].legend(fontsize=7, loc="lower center")
    ax[1].set_yticks(range(len(designs)), [d[0] for d in designs])
    ax[1].set_xlabel("φ1 (deg), right flank")
    ax[1].set_title("conjugate zones")
    ax[1].set_xlim(0, 60)
    ax[2].set_yscale("symlog", linthresh=0.1)
    ax[2].axhline(0, color="k", lw=0.6)
    ax[2].set_xlabel("φ1 (deg)")
    ax[2].set_ylabel("no-load gap (µm; < 0 interference)")
    ax[2].set_title("backlash over a quarter cycle (zones shaded)")
    ax[2].legend(fontsize=7)
    save_figure(fig, path)


def history_figure(report: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pipeline.optimise.objective import PENALTY

    h = report["history"]
    idx = np.array([r["index"] for r in h])
    j = np.array([r["j"] for r in h])
    ok = np.array([r["feasible"] for r in h])
    phase = np.array([r["phase"] for r in h])
    fig, ax = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    best = np.minimum.accumulate(np.where(ok, j, np.inf))
    ax[0].plot(idx, np.where(np.isfinite(best), best, np.nan), color="k", lw=1.2, label="best feasible so far")
    for ph, col in (("start", "C2"), ("de", "C0"), ("polish", "C3")):
        s = ok & (phase == ph)
        ax[0].plot(idx[s], j[s], ".", ms=2.5, color=col, label=f"{ph} (feasible)")
    if ok.any():
        lo, hi = np.nanmin(j[ok]), np.nanpercentile(j[ok], 90)
        ax[0].set_ylim(lo - 0.05 * (hi - lo + 1e-9), hi + 0.05 * (hi - lo + 1e-9))
    ax[0].set_ylabel(f"objective '{report['objective']}'")
    ax[0].legend(fontsize=7)
    ax[0].set_title(f"{report['case']}: design search, {len(h)} evaluations")
    for ph, col in (("start", "C2"), ("de", "C0"), ("polish", "C3")):
        s = phase == ph
        ax[1].plot(idx[s], j[s], ".", ms=2, color=col, label=ph)
    ax[1].axhline(PENALTY, color="0.5", lw=0.6, ls="--")
    ax[1].set_yscale("symlog", linthresh=1.0)
    ax[1].set_xlabel("evaluation")
    ax[1].set_ylabel("score (≥ 1000: infeasible)")
    ax[1].legend(fontsize=7)
    save_figure(fig, path)


def _fmt(v, nd=4):
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.{nd}g}" if abs(v) < 1e5 else f"{v:.3e}"
    return str(v)


def markdown(report: dict) -> str:
    s, b = report["start"], report["best"]
    se, be = s["eval"], b["eval"]
    L = [f"# Design search: {report['case']} → {report['name']}", "",
         f"Objective `{report['objective']}`; searched {', '.join(report['searched'])}; "
         f"written `{report['written']}`. Start and best re-evaluated with the case's own conjugate "
         f"settings and the backlash stage's sampling.", "",
         "| parameter | start | best | range |", "|---|---|---|---|"]
    for k in report["best_params"]:
        rng = report["bounds"].get(k)
        L.append(f"| {k} | {_fmt(report['start_params'][k], 6)} | {_fmt(report['best_params'][k], 6)} | "
                 f"{'fixed' if rng is None else f'{rng[0]:.4g} … {rng[1]:.4g}'} |")
    L += ["", "| result | start | best |", "|---|---|---|"]

    def zones(ev):
        return "; ".join(f"[{a:.4f}, {c:.4f}]" for a, c in ev.get("zones_phi1_deg", [])) or "–"
    rows = [("score", s["score"], b["score"]), ("zones φ1 (deg)", zones(se), zones(be)),
            ("coverage of the cycle", se.get("coverage"), be.get("coverage"))]
    for k in ("mean_um", "max_um", "min_um", "std_um", "range_um"):
        rows.append((f"backlash {k}", se.get("backlash", {}).get(k), be.get("backlash", {}).get(k)))
    rows += [("CS concave / convex radius (mm)",
              f"{_fmt(se.get('fit', {}).get('rho_concave_mm'))} / {_fmt(se.get('fit', {}).get('rho_convex_mm'))}",
              f"{_fmt(be.get('fit', {}).get('rho_concave_mm'))} / {_fmt(be.get('fit', {}).get('rho_convex_mm'))}")]
    for a, x, y in rows:
        L.append(f"| {a} | {_fmt(x)} | {_fmt(y)} |")
    L += ["", "| constraint | limit | start | best | best ok |", "|---|---|---|---|---|"]
    for k, r in b["constraints"].items():
        rs = s["constraints"].get(k, {})
        L.append(f"| {k} | ≥ {_fmt(r['limit'])} | {_fmt(rs.get('value'))} | {_fmt(r['value'])} | "
                 f"{'yes' if r['violation'] == 0 else 'NO'} |")
    rej = b.get("rejected_at_verification") or []
    if rej:
        worst = {k: max(r["violations"].get(k, 0.0) for r in rej) for r in rej for k in r["violations"]}
        L += ["", f"Verification rejected {len(rej)} design(s) the search had found feasible, best first "
              f"(largest violations: {', '.join(f'{k} {_fmt(v)}' for k, v in worst.items())}); the written "
              f"design is the next one, the best that passes."]
    sr = report["search"]
    L += ["", f"Search: {sr['evaluations']} evaluations ({sr['computed']} computed, {sr['from_cache']} from the "
          f"cache), {sr['seconds']:.0f} s; differential evolution {sr['de']['nit']} generations "
          f"({sr['de']['message']}); polish: {sr['polish']['message'] if sr['polish'] else 'none'}; "
          f"{_fmt(sr['evaluations_per_second_wall'])} computed evaluations per second of wall time.", "",
          "![history](history.png)", "", "![design](design.png)", ""]
    return "\n".join(L)


def write_report(report: dict, problem, xr, outdir: Path) -> None:
    import dataclasses

    outdir = Path(outdir)
    history_figure(report, outdir / "history.png")
    start_case = problem.design(problem.x0)
    best_case = dataclasses.replace(problem.design(xr), name=report["name"])
    design_figure([("start", start_case, report["start"]["eval"]), ("best", best_case, report["best"]["eval"])],
                  outdir / "design.png")
    write_text(outdir / "report.md", markdown(report))
