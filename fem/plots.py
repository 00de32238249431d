"""PNG plots of one design's FEA (matplotlib, Agg): stresses near the major axis, load share,
root stress per tooth, contact pressure along one flank."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.tri as mtri  # noqa: E402
import numpy as np  # noqa: E402

from casefile.output import save_figure  # noqa: E402


def von_mises_major_axis(path: Path, model, fields: dict, title: str, scale: float = 1.0,
                         half_width_mm: float = 1.5, r_band: tuple[float, float] = (24.3, 26.2)) -> Path:
    """Von Mises (MPa) on the deformed shape in a window around +Y (the major-axis engagement):
    elements with |x| < half_width and reference radius in r_band (mm)."""
    m = model.mesh
    nv = m.nvertices
    U = fields["U"][:, :nv]
    P = m.doflocs[:, :nv]
    x = P + scale * U
    cen = x[:, m.t].mean(axis=1)
    rr = np.hypot(*P[:, m.t].mean(axis=1))
    sel = (np.abs(cen[0]) < half_width_mm) & (cen[1] > 0) & (rr > r_band[0]) & (rr < r_band[1])
    tri = mtri.Triangulation(x[0], x[1], m.t[:, sel].T)
    fig, ax = plt.subplots(figsize=(10, 4.5))
    tpc = ax.tripcolor(tri, fields["vm"][:nv], shading="gouraud", cmap="jet")
    fig.colorbar(tpc, ax=ax, label="von Mises stress (MPa)")
    ax.set_aspect("equal")
    ax.set_xlim(-half_width_mm, half_width_mm)
    ys = x[1, np.unique(m.t[:, sel])]
    ax.set_ylim(ys.min() - 0.05, ys.max() + 0.05)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"{title}: von Mises on the deformed shape (displacement ×{scale:g}), major axis +Y")
    return save_figure(fig, path)


def load_share(path: Path, contact: dict, title: str, zf: int) -> Path:
    share = np.asarray(contact["load_share"])
    k = np.arange(zf)
    ang = np.where(k > zf // 2, k - zf, k) * 360.0 / zf
    o = np.argsort(ang)
    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.bar(ang[o], 100 * share[o], width=360.0 / zf * 0.8)
    ax.set_xlabel("FS tooth angle from the major axis (deg)")
    ax.set_ylabel("load share (%)")
    ax.set_title(f"{title}: load share per tooth pair ({contact['loaded_pairs']} pairs > 1 % of the largest)")
    nz = np.flatnonzero(share > 0)
    if nz.size:
        a = ang[nz]
        ax.set_xlim(a.min() - 10, a.max() + 10)
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def root_stress(path: Path, root: dict, title: str, zf: int) -> Path:
    k = np.arange(zf)
    ang = np.where(k > zf // 2, k - zf, k) * 360.0 / zf
    o = np.argsort(ang)
    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.plot(ang[o], np.asarray(root["max_principal_MPa"])[o], ".-", label="max principal σ1")
    ax.plot(ang[o], np.asarray(root["von_mises_MPa"])[o], ".-", label="von Mises")
    ax.set_xlabel("FS tooth angle from the major axis (deg)")
    ax.set_ylabel("root fillet stress (MPa)")
    ax.set_title(f"{title}: root-fillet stress per FS tooth")
    ax.legend()
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def flank_pressure(path: Path, gear, fields: dict, tooth: int, title: str) -> Path:
    """Contact pressure (MPa) along the flanks of one FS tooth versus radius."""
    from .gear_model import tooth_index

    pair = gear.flanks
    st = fields["flank_state"]
    ft = tooth_index(pair.slave.X[:, 2], gear.case.gear.zf)
    sel = ft == tooth
    Xq = pair.Xq[:, sel]
    r = np.hypot(*Xq).ravel()
    side = np.sign(np.cross(np.stack([np.sin(2 * np.pi * tooth / gear.case.gear.zf),
                                      np.cos(2 * np.pi * tooth / gear.case.gear.zf)]).T[None, :],
                            Xq.reshape(2, -1).T)).ravel()
    p = st.p[sel].ravel()
    fig, ax = plt.subplots(figsize=(7, 4))
    for sgn, lab in ((1, "flank A"), (-1, "flank B")):
        m = side == sgn
        o = np.argsort(r[m])
        ax.plot(r[m][o], p[m][o], ".-", ms=3, label=lab)
    ax.set_xlabel("radius of the undeformed flank point (mm)")
    ax.set_ylabel("contact pressure (MPa)")
    ax.set_title(f"{title}: contact pressure along FS tooth {tooth}")
    ax.legend()
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def von_mises_pair(path: Path, model, fields: dict, metrics: dict, title: str, zf: int,
                   teeth_each_side: int = 1, scale: float = 1.0) -> Path:
    """Von Mises (MPa) around the most loaded tooth pair, coloured on the FS body-stress scale.

    The window holds the most loaded FS tooth (largest pair force; the major-axis tooth if no pair
    carries load), ``teeth_each_side`` neighbours each side and their root fillets, on the deformed
    shape. The colour scale ends at the FS body maximum outside the contact patches
    (``metrics["body_stresses"]``, SPR); higher values — the contact peaks — are drawn in the
    "over" colour (white) and every loaded pair's contact is marked with its peak pressure.
    Only whole elements inside the window are drawn (no triangles past the edges); FS and CS
    outlines are drawn on the deformed shape.
    """
    m = model.mesh
    nv = m.nvertices
    P = m.doflocs[:, :nv]
    x = P + scale * fields["U"][:, :nv]
    c = metrics.get("contact", {})
    force = np.asarray(c.get("pair_force_N", [0.0]))
    k = int(np.argmax(force)) if force.size and force.max() > 0 else 0
    th = 2 * np.pi * k / zf
    # window in the tooth's own frame: ±(teeth_each_side + ½) pitches wide, from the rim to beyond the tip
    cth, sth = np.cos(th), np.sin(th)
    loc = np.stack([cth * x[0] - sth * x[1], sth * x[0] + cth * x[1]])
    cen = loc[:, m.t].mean(axis=1)
    r_ref = np.hypot(*P[:, m.t].mean(axis=1))
    r_p = float(np.median(np.hypot(*P)))
    half = (teeth_each_side + 0.5) * 2 * np.pi * r_p / zf
    bs = metrics.get("body_stresses", {})
    rim = bs.get("spr", {}).get("rim", {}).get("von_mises", {})
    vmax_body = bs.get("spr", {}).get("fs", {}).get("von_mises", {}).get("MPa")
    lo_r = r_p - 1.2
    hi_r = r_p + 0.9
    inside = (np.abs(cen[0]) < half) & (r_ref > lo_r) & (r_ref < hi_r)
    corners = loc[:, m.t]
    inside &= np.all(np.abs(corners[0]) < half, axis=0)
    tri = mtri.Triangulation(loc[0], loc[1], m.t[:, inside].T)
    vm = fields["vm"][:nv]
    vtop = float(vmax_body) if vmax_body else float(np.percentile(vm[np.unique(m.t[:, inside])], 99))
    cmap = plt.get_cmap("viridis").copy()
    cmap.set_over("white")
    fig, ax = plt.subplots(figsize=(10, 6))
    tpc = ax.tripcolor(tri, vm, shading="gouraud", cmap=cmap, vmin=0.0, vmax=vtop)
    cb = fig.colorbar(tpc, ax=ax, extend="max",
                      label="von Mises (MPa); white: above the FS body maximum (contact peaks)")
    cb.ax.tick_params(labelsize=8)
    # outlines: boundary facets of each body inside the window
    for name, col in (("fs", "k"), ("cs", "0.4")):
        el = np.flatnonzero(inside & (model.body == model.body_names.index(name))) if name in model.body_names \
            else np.zeros(0, int)
        if not el.size:
            continue
        edges = np.sort(np.concatenate([m.t[[0, 1]][:, el], m.t[[1, 2]][:, el], m.t[[2, 0]][:, el]], axis=1), axis=0)
        u, cnt = np.unique(edges, axis=1, return_counts=True)
        bnd = u[:, cnt == 1]
        segs = np.stack([loc[:, bnd[0]].T, loc[:, bnd[1]].T], axis=1)
        from matplotlib.collections import LineCollection
        ax.add_collection(LineCollection(segs, colors=col, linewidths=0.6))
    # contact marks: every loaded pair in the window, at its force centroid, with its peak pressure
    pairs = metrics.get("contact_pairs", {}).get("pairs", {})
    for tk, pr in pairs.items():
        xy = np.asarray(pr["centroid_mm"])
        q = np.array([cth * xy[0] - sth * xy[1], sth * xy[0] + cth * xy[1]])
        if abs(q[0]) < half and lo_r < np.hypot(*xy) < hi_r:
            ax.plot(*q, "r+", ms=10, mew=1.5)
            ax.annotate(f"{pr['peak_pressure_MPa']:.0f} MPa\n{pr['force_N']:.1f} N", q, xytext=(6, 6),
                        textcoords="offset points", color="r", fontsize=7)
    ax.set_aspect("equal")
    ax.set_xlim(-half, half)
    ys = loc[1, np.unique(m.t[:, inside])]
    ax.set_ylim(ys.min(), ys.max())
    ax.set_xlabel("x along the pitch (mm), most loaded tooth's axis vertical")
    ax.set_ylabel("y (mm)")
    sub = f"FS body max {vtop:.0f} MPa (outside contact patches, SPR)" if vmax_body else "body scale: 99th percentile"
    if rim.get("MPa"):
        sub += f"; rim max {rim['MPa']:.0f} MPa"
    ax.set_title(f"{title}: tooth {k} (most loaded pair, {force[k] if force.size else 0:.1f} N)\n{sub}",
                 fontsize=9)
    return save_figure(fig, path)
