"""PNG views of the mesh: the whole assembly and a close-up of the tooth pair on the major axis."""
from __future__ import annotations

import numpy as np

from casefile.output import save_figure

COLORS = {"fs": "#4c72b0", "cs": "#dd8452", "cam": "#8c8c8c"}


def _fig(figsize):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=figsize)


def assembly_png(mesh, path, title: str) -> None:
    """The three bodies filled (one colour each) with their boundaries; axes in mm."""
    from matplotlib.collections import LineCollection
    from matplotlib.colors import ListedColormap

    fig, ax = _fig((8, 8))
    code = np.zeros(mesh.t.shape[1])
    for i, name in enumerate(("fs", "cs", "cam")):
        code[mesh.subdomains[name]] = i
    ax.tripcolor(mesh.p[0], mesh.p[1], mesh.t.T, facecolors=code, cmap=ListedColormap(list(COLORS.values())),
                 vmin=0, vmax=2, alpha=0.55, edgecolors="none")
    f = np.concatenate([mesh.boundaries[n] for n in mesh.boundaries])
    seg = mesh.p[:, mesh.facets[:, f]].transpose(2, 1, 0)
    ax.add_collection(LineCollection(seg, colors="k", linewidths=0.3))
    for name, c in COLORS.items():
        ax.plot([], [], color=c, lw=6, alpha=0.55, label=name.upper())
    ax.legend(loc="upper right")
    ax.set_aspect("equal")
    ax.set_xlabel("X (mm)")
    ax.set_ylabel("Y (mm)")
    ax.set_title(title)
    save_figure(fig, path)


def closeup_png(mesh, path, window, assembled_outline: np.ndarray | None, title: str) -> None:
    """Triangle edges of FS and CS inside ``window`` = (x0, x1, y0, y1) mm; optional dashed outline
    of the FS tooth in its assembled pose (φ2 = 0)."""
    from matplotlib.collections import LineCollection

    x0, x1, y0, y1 = window
    fig, ax = _fig((9, 7))
    for name in ("fs", "cs", "cam"):
        t = mesh.t[:, mesh.subdomains[name]]
        c = mesh.p[:, t].mean(1)
        sel = t[:, (c[0] > x0 - 0.2) & (c[0] < x1 + 0.2) & (c[1] > y0 - 0.2) & (c[1] < y1 + 0.2)]
        if sel.shape[1] == 0:
            continue
        e = np.concatenate([sel[[0, 1]], sel[[1, 2]], sel[[2, 0]]], axis=1)
        seg = mesh.p[:, e].transpose(2, 1, 0)
        ax.add_collection(LineCollection(seg, colors=COLORS[name], linewidths=0.35))
        ax.plot([], [], color=COLORS[name], label=f"{name.upper()} mesh")
    if assembled_outline is not None:
        ax.plot(assembled_outline[:, 0], assembled_outline[:, 1], "k--", lw=0.9,
                label="FS tooth 0 assembled (φ2 = 0)")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("X (mm)")
    ax.set_ylabel("Y (mm)")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(title)
    save_figure(fig, path)
