"""Hertz line contact in plane stress: the contact a mesh cannot resolve, in closed form.

Two cylinders (radii R1, R2; a concave one negative) pressed by a force P per unit length
(N/mm): 1/R = 1/R1 + 1/R2, and in plane stress (no out-of-plane stress) 1/E* = 1/E1 + 1/E2
(no 1 − ν² factor). Half-width b = √(4PR/(πE*)), peak pressure p0 = 2P/(πb) = √(PE*/(πR)),
p(x) = p0·√(1 − x²/b²). McEwen's subsurface field in plane stress has its largest von Mises
stress at the surface centre, equal to p0 (σx = σz = −p0 there); plane strain would give
0.557·p0 at 0.70b deep. ``tests/test_fem_contact.py`` checks both against the FE model.

Used for the FS tooth tips: a loaded tip round of radius r_t touching a CS flank of radius ≥ 0.38 mm
(concave there, so ignoring it overestimates p0 by ≤ √(1/(1 − r_t/R_cs)) − 1 ≈ 4 % on dca160).
"""
from __future__ import annotations

import math


def e_star_plane_stress(E1: float, E2: float) -> float:
    """Contact modulus (MPa) of two plane-stress bodies: 1/E* = 1/E1 + 1/E2; a rigid body: E = inf."""
    return 1.0 / (1.0 / E1 + 1.0 / E2)


def line_contact(force_per_length: float, radius: float, e_star: float) -> tuple[float, float]:
    """(half-width b in mm, peak pressure p0 in MPa) of a Hertz line contact.

    ``force_per_length`` in N/mm, ``radius`` the effective radius R in mm (> 0), ``e_star`` in MPa."""
    if force_per_length <= 0:
        return 0.0, 0.0
    b = math.sqrt(4.0 * force_per_length * radius / (math.pi * e_star))
    return b, 2.0 * force_per_length / (math.pi * b)
