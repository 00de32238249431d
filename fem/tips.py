"""Which tooth-pair contacts sit at the FS tips, and whether the mesh resolves them.

Under load the flanks touch at the FS tips, where the convex arc meets the tip round: a Hertz
contact ~2b ≈ 2–4 µm wide (``docs/fem.md``, "Mesh convergence"). Its peak pressure, and the FS
von Mises maximum that equals it (plane stress, McEwen: p0 at the surface), are only trusted when
the contact spans about ten slave facets: the Hertz test (tests/test_fem_contact.py) gets the peak
pressure within 3 % and the von Mises peak within 5 % at that resolution. The a-priori resolved
cores of :mod:`meshing.patches` give that on the tips they cover; this module checks, after the
solve, that every loaded tip contact is one of them.
"""
from __future__ import annotations

import numpy as np

from .resolution import RESOLVED_FACETS as TIP_RESOLVED_FACETS   # facets across a resolved contact


def tip_zones(mid: np.ndarray, length: np.ndarray, touching: np.ndarray, facet_force: np.ndarray,
              tooth: np.ndarray, tips: np.ndarray, zone: float, pair_force: np.ndarray) -> dict:
    """Per FS tooth: the contact force and facets within ``zone`` (mm) of its tip points.

    Parameters
    ----------
    mid : (2, nf) reference midpoints of the FS slave facets (mm, global frame)
    length : (nf,) their arc lengths (mm)
    touching : (nf,) bool, the facet carries pressure
    facet_force : (nf,) normal force on each facet (N)
    tooth : (nf,) FS tooth index of each facet
    tips : (zf, s, 2) tip points of each tooth (mm, reference frame; s = 2 sides)
    zone : radius of a tip zone (mm)
    pair_force : (zf,) total contact force per tooth (N)

    Returns
    -------
    dict with per-tooth lists ``pair_tip_force_N``, ``pair_tip_contact_facets``,
    ``pair_tip_min_facet_um`` (smallest touching facet in the zone, 0 if none); ``tip_contacts``
    (teeth whose tip force exceeds 1 % of the largest pair force), ``tip_contacts_unresolved``
    (those with fewer than TIP_RESOLVED_FACETS touching facets), ``tip_force_unresolved_N``.
    """
    zf = tips.shape[0]
    d = np.linalg.norm(tips[tooth] - mid.T[:, None, :], axis=-1).min(axis=1)
    at_tip = d <= zone
    f_tip = np.bincount(tooth[at_tip], weights=facet_force[at_tip], minlength=zf)
    on = at_tip & touching
    n_tip = np.bincount(tooth[on], minlength=zf)
    h = np.full(zf, np.inf)
    np.minimum.at(h, tooth[on], length[on])
    h[~np.isfinite(h)] = 0.0
    fmax = float(np.max(pair_force)) if len(pair_force) else 0.0
    big = f_tip > 0.01 * fmax if fmax > 0 else np.zeros(zf, bool)
    unresolved = np.flatnonzero(big & (n_tip < TIP_RESOLVED_FACETS))
    return {"pair_tip_force_N": f_tip.tolist(), "pair_tip_contact_facets": n_tip.tolist(),
            "pair_tip_min_facet_um": (1e3 * h).tolist(), "tip_zone_mm": zone,
            "tip_contacts": int(big.sum()), "tip_contacts_unresolved": unresolved.tolist(),
            "tip_force_unresolved_N": float(f_tip[unresolved].sum())}
