"""Whether the mesh resolves each contact zone of the tooth pairs, tip or flank.

A Hertzian contact patch needs about ten slave facets across it for its peak pressure (and so the
surface von Mises that equals it) and its compliance to be mesh-independent: the Hertz test
(tests/test_fem_contact.py) meets 3 % at that resolution. A contact spanning one or two facets
is a near point load on a P2 element, whose local approach grows like ln(1/h) as the mesh is
refined: its force, and the load shared with the other pairs, then move with the mesh
(``docs/fem.md``, "Mesh convergence"). :mod:`fem.tips` checks the FS tips; this module checks every
contiguous zone of touching slave facets, wherever it lies on the flank.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

RESOLVED_FACETS = 10   # touching slave facets across a contact zone for it to count as resolved
LOADED_SHARE = 0.01    # a zone counts when it carries more than this share of the largest pair force


def contact_zones(vertices: np.ndarray, touching: np.ndarray, facet_force: np.ndarray, tooth: np.ndarray,
                  mid: np.ndarray, pair_force: np.ndarray) -> dict:
    """Contiguous contact zones on the slave surface and the ones the mesh does not resolve.

    Parameters
    ----------
    vertices : (2, nf) mesh vertex indices of the slave facets (a zone: touching facets that
        share vertices)
    touching : (nf,) bool, the facet carries pressure
    facet_force : (nf,) normal force on each facet (N)
    tooth : (nf,) FS tooth index of each facet
    mid : (2, nf) reference midpoints of the facets (mm, global frame)
    pair_force : (zf,) total contact force per tooth pair (N)

    Returns
    -------
    dict: ``contact_zones`` (zones carrying > LOADED_SHARE of the largest pair force),
    ``contact_zones_unresolved`` (those with fewer than RESOLVED_FACETS facets: a list of
    {tooth, facets, force_N, r_mm}), ``force_unresolved_N`` and ``force_unresolved_share``
    (of the total tooth force).
    """
    on = np.flatnonzero(touching)
    empty = {"contact_zones": 0, "contact_zones_unresolved": [], "force_unresolved_N": 0.0,
             "force_unresolved_share": 0.0, "resolved_facets": RESOLVED_FACETS}
    if on.size == 0:
        return empty
    v, inv = np.unique(vertices[:, on].ravel(), return_inverse=True)
    n = on.size
    rows = np.tile(np.arange(n), 2)              # inv: all first vertices, then all second
    g = coo_matrix((np.ones(2 * n), (rows, n + inv)), shape=(n + v.size, n + v.size))
    _, label = connected_components(g, directed=False)
    zone = np.unique(label[:n], return_inverse=True)[1]
    nz = zone.max() + 1
    f = np.bincount(zone, weights=facet_force[on], minlength=nz)
    count = np.bincount(zone, minlength=nz)
    # the zone's tooth and radius: those of its most loaded facet
    order = np.lexsort((-facet_force[on], zone))
    first = order[np.r_[0, np.flatnonzero(np.diff(zone[order])) + 1]]
    fmax = float(np.max(pair_force)) if len(pair_force) else 0.0
    big = f > LOADED_SHARE * fmax if fmax > 0 else np.zeros(nz, bool)
    bad = np.flatnonzero(big & (count < RESOLVED_FACETS))
    bad = bad[np.argsort(-f[bad])]
    r = np.hypot(*mid[:, on[first]])
    total = float(np.sum(facet_force))
    fu = float(f[bad].sum())
    return {"contact_zones": int(big.sum()),
            "contact_zones_unresolved": [{"tooth": int(tooth[on[first[k]]]), "facets": int(count[k]),
                                          "force_N": float(f[k]), "r_mm": float(r[k])} for k in bad],
            "force_unresolved_N": fu, "force_unresolved_share": fu / total if total > 0 else 0.0,
            "resolved_facets": RESOLVED_FACETS}
