"""TEST FIXTURE ONLY (never a result): a CS tooth space that is not the conjugate profile.

Until ``conjugate/stages/profile.py`` exists, the meshing tests need "a chain of Line/Arc
pieces covering one CS pitch". This one is the FS tooth-0 flank placed at the major axis
of the deformed gear (S1 → S2 by +(0, a)), offset away from the tooth by ``gap`` (arcs
stay arcs: ρa + gap, ρf − gap; the line moves along its normal), between a tooth-space
bottom circle a + y_tip + c_tip and a CS tip circle ``a + y_tip − depth``, with fillets of
radius ``fillet`` at all four corners (exact circle–circle tangencies).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from conjugate.geometry.curves import Arc, Line
from conjugate.geometry.dca import DCAFlank
from conjugate.geometry.plane import fillet_between, reversed_piece
from meshing.chain import arc_between, mirror_piece


@dataclass(frozen=True)
class FixtureToothSpace:
    pieces: tuple
    labels: tuple


def fixture_tooth_space(case, gap: float = 0.05, depth: float = 0.4, fillet: float = 0.02) -> FixtureToothSpace:
    fl = DCAFlank.from_case(case)
    a, zc = case.a, case.gear.zc
    sh = np.array([0.0, a])
    ca, cf = fl.Ca + sh, fl.Cf + sh
    n = fl.nline
    A, F = fl.A + sh + gap * n, fl.F + sh + gap * n
    ra, rfl = fl.rho_a + gap, fl.rho_f - gap
    r_bot = a + fl.y_tip + case.cs_profile.c_tip
    r_tip = a + fl.y_tip - depth
    o = np.zeros(2)
    if not r_tip < F[1]:
        raise ValueError("fixture: the CS tip circle must lie below the offset line's end F (use a larger depth)")
    # bottom fillet: inside the bottom circle and inside the offset convex circle
    cb, tb_bot, tb_cvx = fillet_between(o, r_bot, -1, ca, ra, -1, fillet, near=(0.3, r_bot))
    # tip fillet: outside the CS tip circle and inside the offset concave circle
    ct, tt_tip, tt_ccv = fillet_between(o, r_tip, +1, cf, rfl, -1, fillet, near=(0.6, r_tip))
    right = [
        arc_between(o, r_bot, (0.0, r_bot), tb_bot),                 # half bottom (axis → fillet)
        arc_between(cb, fillet, tb_bot, tb_cvx),                      # bottom fillet
        arc_between(ca, ra, tb_cvx, A),                               # convex flank
        Line(tuple(A), tuple(F)),                                     # line
        arc_between(cf, rfl, F, tt_ccv),                              # concave flank
        arc_between(ct, fillet, tt_ccv, tt_tip),                      # tip fillet
    ]
    half = math.pi / zc
    right.append(arc_between(o, r_tip, tt_tip, (r_tip * math.sin(half), r_tip * math.cos(half))))
    labels_r = ["bottom", "fillet", "flank", "flank", "flank", "fillet", "tip"]
    left = [reversed_piece(mirror_piece(p)) for p in right][::-1]
    # merge the two half bottoms into one arc
    bottom = arc_between(o, r_bot, left[-1].p0, right[0].p1)
    pieces = tuple(left[:-1]) + (bottom,) + tuple(right[1:])
    labels = tuple(labels_r[::-1][:-1]) + ("bottom",) + tuple(labels_r[1:])
    return FixtureToothSpace(pieces, labels)
