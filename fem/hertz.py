"""Hertz line contact in plane stress: the contact a mesh cannot resolve, in closed form.

Two cylinders (radii R1, R2; a concave one negative) pressed by a force P per unit length
(N/mm): 1/R = 1/R1 + 1/R2, and in plane stress (no out-of-plane stress) 1/E* = 1/E1 + 1/E2
(no 1 − ν² factor). Half-width b = √(4PR/(πE*)), peak pressure p0 = 2P/(πb) = √(PE*/(πR)),
p(x) = p0·√(1 − x²/b²). McEwen's subsurface field in plane stress has its largest von Mises
stress at the surface centre, equal to p0 (σx = σz = −p0 there); plane strain would give
0.557·p0 at 0.70b deep. ``tests/test_fem_contact.py`` checks both against the FE model.

Used for the FS tooth tips (:func:`tip_round_contacts`): a loaded tip round of radius r_t on a CS
flank of radius R_cs. The CS curvature is left out; that changes p0 by the factor
√(1 ± r_t/R_cs) (lower if the CS flank is concave there, higher if convex): ≤ 4 % for the CS radii
≥ 0.38 mm of dca160 with r_t = 0.03 mm.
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


def tip_round_contacts(forces_n, face_width: float, tip_round: float, E_fs: float,
                       E_cs: float = math.inf) -> list[tuple[float, float]]:
    """(b, p0) per tooth pair of each pair force (N) carried on an FS tip round of radius
    ``tip_round`` (mm) across the face width (mm); ``E_cs = inf`` for a rigid CS."""
    es = e_star_plane_stress(E_fs, E_cs)
    return [line_contact(F / face_width, tip_round, es) for F in forces_n]
