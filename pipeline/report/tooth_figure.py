"""The figure of a case's DCA flexspline tooth and its parameters (``docs/tooth.md``).

``python -m pipeline.report.tooth_figure CASE PNG`` draws the tooth of ``CASE`` in its frame S1 (mm; origin on
the neutral curve, Y1 along the tooth axis) from the tool's own tooth geometry
(:class:`conjugate.geometry.dca.DCAFlank` for the construction, :class:`conjugate.geometry.manufacture.ToothBlank` for
the outline with its tip rounds and root fillets) and marks every [dca] key: ha, hf, sp, delta,
hla, hlf, rho_a, rho_f, and, in two magnified insets, tip_round and root_fillet. Every label gives
the value in mm and in module units. The frame follows the tooth (its outline and both arc centres).
"""
from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np

from casefile.cli import case_or_exit
from casefile.output import save_figure
from conjugate.geometry.dca import DCAFlank
from conjugate.geometry.manufacture import ToothBlank


def _sample(pieces, n: int = 200) -> np.ndarray:
    """Points along a chain of exact pieces (``conjugate.geometry.curves`` Line/Arc), ends included."""
    pts = [pc.point(np.linspace(0.0, pc.length, n)) for pc in pieces if pc.length > 0]
    return np.concatenate(pts)


def tooth_geometry(case) -> dict:
    """The points the figure draws (S1, mm): outline of the tooth (with its rounds), the sharp tooth's
    construction (P, A, F, Ca, Cf, tip and root lines, tip corner) and the round and fillet centres."""
    sharp = DCAFlank.from_case(dataclasses.replace(case, dca=dataclasses.replace(case.dca, tip_round=0.0)))
    made = ToothBlank.from_case(case)          # the manufactured tooth: its own flank kind
    d = case.dca
    out = {"flank": sharp, "outline": _sample(made.pieces_with_root(d.root_fillet)),
           "sharp_outline": _sample(ToothBlank(sharp, case.r_m, case.gear.zf).pieces_with_root(d.root_fillet)),
           "P": sharp.P, "A": sharp.A, "F": sharp.F, "Ca": sharp.Ca, "Cf": sharp.Cf,
           "y_p": sharp.y_p, "y_tip": sharp.y_tip, "y_root": sharp.y_root}
    blank = ToothBlank(sharp, case.r_m, case.gear.zf)
    out["fillet"] = blank.fillet(d.root_fillet)                      # centre, on concave arc, on root circle
    out["tip"] = blank.tip_round(d.tip_round)[:3] if d.tip_round > 0 else None   # centre, on convex arc, on tip
    return out


def _label(case, name: str, mm: float) -> str:
    return f"{name} = {mm:.4g} mm = {mm / case.gear.m:.4g}·m"


def draw_tooth(case, path: str | Path, dpi: int = 120) -> Path:
    """Write the figure of ``case``'s tooth to ``path`` (PNG at ``dpi``); returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = tooth_geometry(case)
    fl = g["flank"]
    h = fl.y_tip - fl.y_root                               # tooth height: the figure's length scale
    fig = plt.figure(figsize=(13, 5.6))
    gs = fig.add_gridspec(2, 2, width_ratios=(2.6, 1.0), wspace=0.12, hspace=0.45)
    ax = fig.add_subplot(gs[:, 0])
    xd, xl = _draw_outline(ax, g, h)
    _draw_construction(ax, case, g, h)
    _draw_heights(ax, case, g, h, xd)
    ol = g["outline"]
    ys_all = np.concatenate([ol[:, 1], [g["Ca"][1], g["Cf"][1], fl.y_tip + 0.2 * h]])
    ax.set_aspect("equal")
    ax.set_xlim(*xl)
    ax.set_ylim(ys_all.min() - 0.1 * h, ys_all.max() + 0.04 * h)
    ax.set_xlabel("X1 (mm)")
    ax.set_ylabel("Y1 (mm, from the neutral curve)")
    ax.set_title(f"{case.name}: the DCA flexspline tooth in its frame S1 (m = {case.gear.m:g} mm, zf = "
                 f"{case.gear.zf}, t = {case.gear.t:g} mm)", fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    _draw_corners(fig, gs, ax, case, g)
    return save_figure(fig, path, dpi=dpi)


def _draw_outline(ax, g: dict, h: float) -> tuple[float, tuple[float, float]]:
    """The tooth outline (filled), the sharp outline, the tip, pitch and root lines and the tooth
    axis; returns the x of the height dimensions and the x limits (mm)."""
    fl, Cf = g["flank"], g["Cf"]
    ol, so = g["outline"], g["sharp_outline"]
    ax.fill(ol[:, 0], ol[:, 1], color="0.88", zorder=0)
    ax.plot(ol[:, 0], ol[:, 1], color="k", lw=1.4, label="FS tooth (with tip rounds and root fillets)")
    ax.plot(so[:, 0], so[:, 1], color="k", lw=0.7, ls=":", label="sharp DCA tooth (tip_round = 0)")
    xd = ol[:, 0].min() - 0.12 * h                         # the height dimensions, left of the tooth
    xl = (xd - 0.75 * h, max(ol[:, 0].max(), Cf[0]) + 0.12 * h)
    for y, name in ((fl.y_tip, "tip line"), (fl.y_p, "pitch line"), (fl.y_root, "root line")):
        ax.axhline(y, color="0.5", lw=0.6, ls="--")
        ax.text(xl[0], y, f" {name}", va="bottom", ha="left", fontsize=8, color="0.35")
    ax.axvline(0.0, color="0.5", lw=0.6, ls="-.")
    ax.text(0.0, fl.y_tip + 0.13 * h, "tooth axis Y1", ha="center", fontsize=8, color="0.35")
    return xd, xl


def _draw_construction(ax, case, g: dict, h: float) -> None:
    """The right flank's construction: the common tangent through P, A and F, the arc centres and
    radii, hla and hlf along the tangent, delta at P."""
    fl, d = g["flank"], case.dca
    P, A, F, Ca, Cf = g["P"], g["A"], g["F"], g["Ca"], g["Cf"]
    up = fl.updir
    tl = np.array([F - 0.45 * h * up, A + 0.45 * h * up])
    ax.plot(tl[:, 0], tl[:, 1], color="tab:blue", lw=0.8)
    for pt, name, off in ((P, "P", (-12, -3)), (A, "A", (-12, 0)), (F, "F", (-12, -6)), (Ca, "Ca", (-18, -12)),
                          (Cf, "Cf", (6, -12))):
        ax.plot(*pt, "o", ms=4, color="tab:red")
        ax.annotate(name, pt, xytext=off, textcoords="offset points", fontsize=9, color="tab:red")
    th_a = 0.5 * (fl.delta + fl.theta_tip)                 # each radius drawn to the middle of its arc
    pa = Ca + d.rho_a * np.array([math.cos(th_a), math.sin(th_a)])
    ax.annotate("", pa, Ca, arrowprops=dict(arrowstyle="->", color="tab:red", lw=0.8))
    ax.text(*(0.5 * (Ca + pa)), _label(case, "rho_a", d.rho_a) + " (convex arc, A → tip)", fontsize=8,
            color="tab:red", ha="center", va="bottom", rotation=math.degrees(th_a), rotation_mode="anchor")
    th_f = 0.5 * (fl.delta + fl.theta_root)
    pf = Cf - d.rho_f * np.array([math.cos(th_f), math.sin(th_f)])
    ax.annotate("", pf, Cf, arrowprops=dict(arrowstyle="->", color="tab:red", lw=0.8))
    ax.text(*(pf + 0.45 * (Cf - pf)), _label(case, "rho_f", d.rho_f) + " (concave arc, F → root)", fontsize=8,
            color="tab:red", ha="center", va="bottom", rotation=math.degrees(th_f), rotation_mode="anchor")
    # hla, hlf along the tangent line, just outside it; labels to the right with leaders
    nrm = fl.nline * 0.05 * h
    xt = max(A[0], F[0]) + 0.3 * h
    for a, b, name, mm, dy in ((P, A, "hla", d.hla, 0.10 * h), (F, P, "hlf", d.hlf, -0.3 * h)):
        ax.annotate("", a + nrm, b + nrm, arrowprops=dict(arrowstyle="<->", color="tab:blue", lw=0.8))
        mid = 0.5 * (a + b) + nrm
        ax.annotate(_label(case, name, mm) + (" (P → A)" if name == "hla" else " (F → P)"), mid,
                    xytext=(xt, mid[1] + dy), fontsize=8, color="tab:blue", va="center",
                    arrowprops=dict(arrowstyle="-", color="tab:blue", lw=0.5))
    r = 0.3 * h                                            # delta: the tangent's inclination from Y1, at P
    arc = np.linspace(0.0, fl.delta, 30)
    ax.plot(P[0] - r * np.sin(arc), P[1] + r * np.cos(arc), color="tab:blue", lw=0.8)
    ax.plot([P[0], P[0]], [P[1], P[1] + 1.1 * r], color="tab:blue", lw=0.6, ls=":")
    ax.annotate(f"delta = {d.delta:g}° (tangent from Y1)", (P[0] - 0.5 * r * math.sin(fl.delta), P[1] + r),
                xytext=(xt, P[1] + 1.25 * r), fontsize=8, color="tab:blue", va="center",
                arrowprops=dict(arrowstyle="-", color="tab:blue", lw=0.5))


def _draw_heights(ax, case, g: dict, h: float, xd: float) -> None:
    """The addendum and dedendum left of the tooth (at x = xd), the thickness on the pitch line."""
    fl, d, P = g["flank"], case.dca, g["P"]
    for y0, y1, name, mm in ((fl.y_p, fl.y_tip, "ha", d.ha), (fl.y_root, fl.y_p, "hf", d.hf)):
        ax.annotate("", (xd, y0), (xd, y1), arrowprops=dict(arrowstyle="<->", color="tab:green", lw=0.8))
        ax.text(xd - 0.03 * h, 0.5 * (y0 + y1), _label(case, name, mm).replace(" = ", " =\n", 1), fontsize=8,
                color="tab:green", ha="right", va="center")
    ys = fl.y_p - 0.05 * h
    ax.annotate("", (-P[0], ys), (P[0], ys), arrowprops=dict(arrowstyle="<->", color="tab:green", lw=0.8))
    ax.text(0.0, ys - 0.03 * h, _label(case, "sp", d.sp) + "\n(thickness on the pitch line)", fontsize=8,
            color="tab:green", ha="center", va="top")


def _draw_corners(fig, gs, ax, case, g: dict) -> None:
    """The tip round and the root fillet, magnified about their centres in the right column (each
    framed in the main view)."""
    import matplotlib.patches

    d, ol, so = case.dca, g["outline"], g["sharp_outline"]
    for row, (corner, key, tag) in enumerate(((g["tip"], "tip_round", "a"), (g["fillet"], "root_fillet", "b"))):
        zoom = fig.add_subplot(gs[row, 1])
        if corner is None:
            zoom.set_axis_off()
            zoom.text(0.5, 0.5, f"{key} = 0: the sharp tip corner", ha="center", va="center", fontsize=9)
            continue
        c, p1, p2 = corner
        rad = getattr(d, key)
        w = 2.4 * rad
        zoom.fill(ol[:, 0], ol[:, 1], color="0.88")
        zoom.plot(ol[:, 0], ol[:, 1], color="k", lw=1.4)
        zoom.plot(so[:, 0], so[:, 1], color="k", lw=0.7, ls=":")
        tt = np.linspace(0, 2 * math.pi, 200)
        zoom.plot(c[0] + rad * np.cos(tt), c[1] + rad * np.sin(tt), color="tab:purple", lw=0.6, ls="--")
        zoom.plot(*c, "o", ms=3, color="tab:purple")
        zoom.annotate("", p1, c, arrowprops=dict(arrowstyle="->", color="tab:purple", lw=0.8))
        zoom.plot([p1[0], p2[0]], [p1[1], p2[1]], "s", ms=4, color="tab:purple")
        zoom.set_xlim(c[0] - w, c[0] + w)
        zoom.set_ylim(c[1] - w, c[1] + w)
        zoom.set_aspect("equal")
        zoom.tick_params(labelsize=7)
        zoom.set_title(f"({tag}) " + _label(case, key, rad) + "\n(squares: its tangent points)", fontsize=8,
                       color="tab:purple")
        ax.add_patch(matplotlib.patches.Rectangle((c[0] - w, c[1] - w), 2 * w, 2 * w, fill=False,
                                                  edgecolor="tab:purple", lw=0.8))
        ax.text(c[0] + w, c[1] + w, f" ({tag})", color="tab:purple", fontsize=8, va="bottom")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipeline.report.tooth_figure", description=__doc__.splitlines()[0])
    ap.add_argument("case", help="case file (TOML)")
    ap.add_argument("png", help="figure to write")
    args = ap.parse_args(argv)
    print(draw_tooth(case_or_exit(args.case), args.png))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
