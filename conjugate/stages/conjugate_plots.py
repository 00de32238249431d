"""Pictures of the conjugate stage (matplotlib, Agg)."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from conjugate.geometry.curves import sample_chain  # noqa: E402
from conjugate.envelope.meshing import to_s2  # noqa: E402
from conjugate.envelope.solver import ConjugateResult  # noqa: E402


def tooth_outline(flank) -> np.ndarray:
    """Closed outline of the tooth above the root line in S1 (mm): right flank, tip, left flank."""
    right = sample_chain(flank.pieces(), 0.002)          # tip → root
    left = right[::-1] * np.array([-1.0, 1.0])           # root → tip, mirrored
    return np.concatenate([left, right])[::-1]


def meshing_figure(res: ConjugateResult, n_positions: int = 13):
    """FS tooth at several WG positions in S2 with the valid CS conjugate points."""
    fig, ax = plt.subplots(figsize=(7.5, 7))
    outline = tooth_outline(res.flank)
    zr = [z for z in res.zones if z.flank == "right"]
    hi = max(z.x_deg[1] for z in zr) if zr else 60.0
    xs = np.radians(np.linspace(-hi, hi, n_positions))
    cmap = plt.get_cmap("viridis")
    for k in range(len(xs)):
        pts = to_s2(res.kinematics(xs[k:k + 1]), outline[:, None, :])[:, 0, :]
        ax.plot(pts[:, 0], pts[:, 1], color=cmap(k / max(1, len(xs) - 1)), lw=0.8,
                label=f"x = {np.degrees(xs[k]):.1f}°" if k in (0, len(xs) // 2, len(xs) - 1) else None)
    p = res.points()
    for sgn, lab in ((1, "CS conjugate points (right)"), (-1, "CS conjugate points (left, mirror)")):
        ax.plot(sgn * p["x2"], p["y2"], ".", ms=2.5, color="C3" if sgn > 0 else "C1", label=lab)
    ax.set_aspect("equal")
    ax.set_xlabel("X2 (mm)")
    ax.set_ylabel("Y2 (mm)")
    ax.set_title(f"{res.case.name} / {res.method}: FS tooth through the mesh (S2)")
    ax.legend(loc="lower center", fontsize=7)
    ax.grid(alpha=0.3)
    return fig


def branches_figure(res: ConjugateResult):
    """φ1 (method's WG variable) against the flank parameter u for every branch; zones shaded."""
    fig, ax = plt.subplots(figsize=(8, 5))
    for k, b in enumerate(res.branches):
        xd = np.degrees(b.x)
        ax.plot(b.u, np.where(b.valid, np.nan, xd), ":", color="0.5", lw=1.2,
                label="rejected (covered)" if k == 0 else None)
        ax.plot(b.u, np.where(b.valid, xd, np.nan), "-", color=f"C{k}", lw=2, label=f"branch {k} valid")
        for e in b.events:
            if e.kind in ("fold", "junction", "crossing", "tip_path", "tip", "root"):
                ax.plot(e.u, np.degrees(e.x), "o", ms=4, mfc="none", color="k")
                ax.annotate(e.kind, (e.u, np.degrees(e.x)), fontsize=7, xytext=(4, 3),
                            textcoords="offset points")
    for z in res.zones:
        if z.flank == "right":
            ax.axhspan(z.x_deg[0], z.x_deg[1], color="C2", alpha=0.12)
            ax.text(res.flank.length * 0.98, z.x_deg[1], f"zone [{z.x_deg[0]:.3f}°, {z.x_deg[1]:.3f}°]",
                    ha="right", va="bottom", fontsize=8)
    for ub in res.flank.breaks[1:-1]:
        ax.axvline(ub, color="0.7", lw=0.8)
    var = "φ1" if res.method == "precise" else "φ (undeformed angle)"
    ax.set_xlabel("FS flank parameter u, arc length from the tip (mm)")
    ax.set_ylabel(f"{var} (deg)")
    ax.set_title(f"{res.case.name} / {res.method}: roots of the equation of meshing (right flank)")
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    return fig
