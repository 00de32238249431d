"""fem/tips.py: the tip-zone split of the pair contacts, on synthetic facets with known answers."""
import numpy as np

from fem.tips import TIP_RESOLVED_FACETS, tip_zones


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
    assert TIP_RESOLVED_FACETS == 10
    # a tip force below 1 % of the largest pair force is not a tip contact
    f2 = f.copy()
    f2[20:22] = 0.001
    out2 = tip_zones(mid, length, f2 > 0, f2, tooth, tips, 0.012, np.bincount(tooth, weights=f2))
    assert out2["tip_contacts"] == 1 and out2["tip_contacts_unresolved"] == []
