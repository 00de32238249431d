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
