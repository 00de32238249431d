"""fem/tips.py: the tip-zone split of the pair contacts, on synthetic facets with known answers."""
import numpy as np

from fem.resolution import RESOLVED_FACETS, contact_zones
from fem.tips import tip_zones


def _facets(x0: float, n: int, h: float):
    """n facets of length h along y = 1 from x0 (mm), midpoints (2, n)."""
    x = x0 + h * (np.arange(n) + 0.5)
    return np.stack([x, np.ones(n)]), np.full(n, h)


def test_split_counts_forces_and_flags_unresolved_tips():
    """Two teeth with a tip point at (0, 1): tooth 0 touches with 20 facets of 0.2 µm inside the
    zone (resolved), tooth 1 with 2 facets of 5 µm (unresolved), and tooth 1 also touches far
    from its tip (counted in its pair force, not in its tip force)."""
    tips = np.array([[[0.0, 1.0], [9.0, 9.0]], [[0.0, 1.0], [9.0, 9.0]]])
    m0, l0 = _facets(-0.002, 20, 0.0002)           # 4 µm around the tip point
    m1, l1 = _facets(-0.005, 2, 0.005)
    m2, l2 = _facets(0.5, 3, 0.005)                 # 0.5 mm away: a flank contact
    mid = np.hstack([m0, m1, m2])
    length = np.concatenate([l0, l1, l2])
    tooth = np.array([0] * 20 + [1] * 5)
    f = np.concatenate([np.full(20, 0.5), np.full(2, 1.0), np.full(3, 10.0)])
    pair = np.bincount(tooth, weights=f)
    out = tip_zones(mid, length, f > 0, f, tooth, tips, 0.012, pair)
    assert np.allclose(out["pair_tip_force_N"], [10.0, 2.0])
    assert out["pair_tip_contact_facets"] == [20, 2]
    assert np.allclose(out["pair_tip_min_facet_um"], [0.2, 5.0])
    assert out["tip_contacts"] == 2 and out["tip_contacts_unresolved"] == [1]
    assert out["tip_force_unresolved_N"] == 2.0
    # the threshold is the contact zones' rule (fem/resolution.py, checked on contact_zones below): a tip
    # zone of exactly RESOLVED_FACETS facets is resolved, one fewer is not
    for n, unresolved in ((RESOLVED_FACETS, []), (RESOLVED_FACETS - 1, [0])):
        mm, ll = _facets(-0.002, n, 0.0002)
        ff = np.full(n, 1.0)
        o = tip_zones(mm, ll, ff > 0, ff, np.zeros(n, int), tips[:1], 0.012, np.array([ff.sum()]))
        assert o["tip_contacts_unresolved"] == unresolved
    # a tip force below 1 % of the largest pair force is not a tip contact
    f2 = f.copy()
    f2[20:22] = 0.001
    out2 = tip_zones(mid, length, f2 > 0, f2, tooth, tips, 0.012, np.bincount(tooth, weights=f2))
    assert out2["tip_contacts"] == 1 and out2["tip_contacts_unresolved"] == []


def test_contact_zones_split_by_connectivity_and_flag_the_thin_ones():
    """fem/resolution.py on one chain of 40 facets (vertex k to k+1) along y = 25 mm: touching runs
    of 12 facets (tooth 3, 6 N, resolved), 2 facets (tooth 3 again, its flank: 3 N, unresolved
    although its pair has 14 touching facets in all), 1 facet of 0.01 N (< 1 % of the largest
    pair force: not a zone), and 2 facets of tooth 7 (1 N, unresolved). Touching facets that
    share no vertex are separate zones even when consecutive in the arrays."""
    n = 40
    vertices = np.stack([np.arange(n), np.arange(n) + 1])
    touching = np.zeros(n, bool)
    force = np.zeros(n)
    tooth = np.full(n, 3)
    tooth[30:] = 7
    touching[0:12], force[0:12] = True, 0.5
    touching[15:17], force[15:17] = True, [1.0, 2.0]
    touching[20], force[20] = True, 0.01
    touching[30:32], force[30:32] = True, 0.5
    mid = np.stack([0.001 * np.arange(n), np.full(n, 25.0)])
    pair = np.bincount(tooth, weights=force, minlength=8)
    out = contact_zones(vertices, touching, force, tooth, mid, pair)
    # the threshold, as for the tip zones above: a run of exactly RESOLVED_FACETS facets is resolved, one
    # fewer is not
    for k, n_bad in ((RESOLVED_FACETS, 0), (RESOLVED_FACETS - 1, 1)):
        run = np.arange(n) < k
        o = contact_zones(vertices, run, np.where(run, 1.0, 0.0), np.full(n, 3), mid,
                          np.bincount(np.full(n, 3), weights=np.where(run, 1.0, 0.0), minlength=8))
        assert o["contact_zones"] == 1 and len(o["contact_zones_unresolved"]) == n_bad, k
    assert out["contact_zones"] == 3
    bad = out["contact_zones_unresolved"]
    assert [(z["tooth"], z["facets"]) for z in bad] == [(3, 2), (7, 2)]          # largest force first
    assert np.allclose([z["force_N"] for z in bad], [3.0, 1.0])
    assert np.isclose(bad[0]["r_mm"], np.hypot(0.016, 25.0))                     # its most loaded facet
    assert np.isclose(out["force_unresolved_N"], 4.0)
    assert np.isclose(out["force_unresolved_share"], 4.0 / force.sum())
    # reorder the facets: the zones are the same (connectivity, not array order)
    perm = np.random.default_rng(0).permutation(n)
    out2 = contact_zones(vertices[:, perm], touching[perm], force[perm], tooth[perm], mid[:, perm], pair)
    assert out2["contact_zones_unresolved"] == bad
    none = contact_zones(vertices, np.zeros(n, bool), force * 0, tooth, mid, pair * 0)
    assert none["contact_zones"] == 0 and none["contact_zones_unresolved"] == []
