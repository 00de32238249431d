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

    pair = gear.whole_flanks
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


def _pair_window(model, fields: dict, metrics: dict, zf: int, teeth_each_side: int, scale: float):
    """The view of :func:`von_mises_pair`: the most loaded tooth k, the pair forces, the vertices
    turned so that tooth k's axis is vertical (deformed shape, displacements × ``scale``), the
    window's half-width along the pitch, the elements wholly inside it, the contacts in it
    [(position, contact half-width, pair record)] and the circles' pad (mm). The window spans
    teeth_each_side + ½ pitches each side and, radially, from 3.8 modules inside the pitch circle
    (the rim's bore) to 2.8 outside (the CS tooth roots), the module taken as 2·r_p/zf with r_p
    the median nodal radius: the frame follows the gear, not one gear's millimetres."""
    m = model.mesh
    nv = m.nvertices
    P = m.doflocs[:, :nv]
    U = scale * fields["U"][:, :nv]
    c = metrics.get("contact", {})
    force = np.asarray(c.get("pair_force_N", [0.0]))
    k = int(np.argmax(force)) if force.size and force.max() > 0 else 0
    th = 2 * np.pi * k / zf
    cth, sth = np.cos(th), np.sin(th)
    rot = lambda v: np.stack([cth * v[0] - sth * v[1], sth * v[0] + cth * v[1]])  # noqa: E731
    loc = rot(P + U)
    cen = loc[:, m.t].mean(axis=1)
    r_ref = np.hypot(*P[:, m.t].mean(axis=1))
    r_p = float(np.median(np.hypot(*P)))
    module = 2.0 * r_p / zf
    half = (teeth_each_side + 0.5) * 2 * np.pi * r_p / zf
    lo_r, hi_r = r_p - 3.8 * module, r_p + 2.8 * module
    inside = (np.abs(cen[0]) < half) & (cen[1] > 0) & (r_ref > lo_r) & (r_ref < hi_r)
    inside &= np.all(np.abs(loc[0][m.t]) < half, axis=0)
    # contacts in the window, placed on the deformed shape (the nearest vertex's displacement)
    marks = []
    for pr in metrics.get("contact_pairs", {}).get("pairs", {}).values():
        xy = np.asarray(pr["centroid_mm"])
        j = int(np.argmin(np.hypot(P[0] - xy[0], P[1] - xy[1])))
        q = rot(xy + U[:, j])
        if abs(q[0]) < half and q[1] > 0 and lo_r < np.hypot(*xy) < hi_r:
            b = 1e-3 * max(pr.get("half_width_um") or 0.0, np.nan_to_num(pr.get("hertz_half_width_um") or 0.0))
            marks.append((q, b, pr))
    return k, force, loc, half, inside, marks, 0.03 * module


def von_mises_pair(path: Path, model, fields: dict, metrics: dict, title: str, zf: int,
                   teeth_each_side: int = 1, scale: float = 1.0, exclusion: float = 10.0) -> Path:
    """Von Mises (MPa) around the most loaded tooth pair, coloured on the FS body-stress scale.

    The window holds the most loaded FS tooth (largest pair force; tooth 0 if no pair carries
    load), ``teeth_each_side`` neighbours each side and their root fillets, on the deformed shape,
    the tooth's axis vertical. The colour scale ends at the largest FS von Mises in the window
    outside ``exclusion`` contact half-widths of every pair's contact (the body-stress rule of
    :mod:`fem.stress_maxima`); higher values — the contact peaks — are drawn in the "over" colour
    (white), and every contact in the window is marked with its peak pressure and force. Only whole
    elements inside the window are drawn (no triangles past the edges); FS and CS outlines are
    drawn. The title gives the whole FS body maximum (``metrics["body_stresses"]``) too.
    """
    from matplotlib.collections import LineCollection

    m = model.mesh
    k, force, loc, half, inside, marks, pad = _pair_window(model, fields, metrics, zf, teeth_each_side, scale)
    vm = fields["vm"][:m.nvertices]
    fs_el = inside & (model.body == model.body_names.index("fs"))
    nodes = np.unique(m.t[:, fs_el])
    keep = np.ones(nodes.size, bool)
    for q, b, _ in marks:
        keep &= np.hypot(loc[0, nodes] - q[0], loc[1, nodes] - q[1]) >= exclusion * b + pad
    vtop = float(vm[nodes[keep]].max()) if keep.any() else float(vm[nodes].max())
    tri = mtri.Triangulation(loc[0], loc[1], m.t[:, inside].T)
    cmap = plt.get_cmap("viridis").copy()
    cmap.set_over("white")
    fig, ax = plt.subplots(figsize=(10, 6))
    tpc = ax.tripcolor(tri, vm, shading="gouraud", cmap=cmap, vmin=0.0, vmax=vtop)
    cb = fig.colorbar(tpc, ax=ax, extend="max", label="von Mises (MPa); white: above the body scale (contacts)")
    cb.ax.tick_params(labelsize=8)
    for name, col in (("fs", "k"), ("cs", "0.35")):
        if name not in model.body_names:
            continue
        el = np.flatnonzero(inside & (model.body == model.body_names.index(name)))
        if not el.size:
            continue
        edges = np.sort(np.concatenate([m.t[[0, 1]][:, el], m.t[[1, 2]][:, el], m.t[[2, 0]][:, el]], axis=1), axis=0)
        u, cnt = np.unique(edges, axis=1, return_counts=True)
        bnd = u[:, cnt == 1]
        ax.add_collection(LineCollection(np.stack([loc[:, bnd[0]].T, loc[:, bnd[1]].T], axis=1), colors=col,
                                         linewidths=0.6))
    for q, b, pr in marks:
        ax.add_patch(plt.Circle(q, exclusion * b + pad, fill=False, color="r", lw=0.6, ls="--"))
        ax.annotate(f"{pr['peak_pressure_MPa']:.0f} MPa, {pr['force_N']:.1f} N", q, xytext=(8, -14),
                    textcoords="offset points", color="r", fontsize=7)
    ax.set_aspect("equal")
    ax.set_xlim(-half, half)
    ys = loc[1, np.unique(m.t[:, inside])]
    ax.set_ylim(ys.min(), ys.max())
    ax.set_xlabel("x along the pitch (mm), the most loaded tooth's axis vertical")
    ax.set_ylabel("y (mm)")
    bs = metrics.get("body_stresses", {})
    glob = bs.get(bs.get("recovery", {}).get("reported", "spr"), {}).get("fs", {}).get("von_mises", {})
    sub = f"colour scale: FS von Mises in this view outside the contact circles (dashed), {vtop:.0f} MPa"
    if glob.get("MPa"):
        sub += f"; whole FS body max {glob['MPa']:.0f} MPa at {glob['angle_deg']:.1f}°"
    ax.set_title(f"{title}: tooth {k} (most loaded pair, {force[k] if force.size else 0:.1f} N)\n{sub}", fontsize=9)
    return save_figure(fig, path)
