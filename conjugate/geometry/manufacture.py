"""Manufacturability of a DCA flexspline tooth: root fillet, root land, tip thickness, tip round.

Tooth frame S1 (mm, rad), as ``conjugate.geometry.dca``: the gear centre is O = (0, −r_m); the root
circle has radius R_r = r_m + y_root and the tip circle R_t = r_m + y_tip about O (the FS ring
that is meshed, ``spec/fea_model.md``; the DCA's tip and root *lines* of the conjugate stage lie
within R·(1 − cos θ) < 2 µm of these circles over the tooth). Polar angles about O are measured
from +Y1 towards +X1; tooth k + 1 is tooth k turned by 2π/zf.

- Root fillet of radius r_f: tangent internally to the concave arc (centre at distance ρf − r_f
  from Cf) and externally to the root circle (centre at distance R_r + r_f from O); its tangent
  point T_r on the root circle is at polar angle θ_r(r_f).
- Root land: the root-circle arc left between the fillets of two adjacent teeth,
  2·R_r·(π/zf − θ_r(r_f)) (mm). It shrinks as the fillet grows and vanishes at the largest
  fillet that fits (the one tangent to the tooth-space axis).
- Tip thickness: the tip-circle arc between the two tip corners, where the convex arcs meet the
  tip circle, 2·R_t·θ_T (mm), of the sharp profile.
- Tip round of radius r_t (meshing only): tangent internally to the convex arc and to the tip
  circle; it must end above the tangent point A on the convex arc and leave a tip flat
  2·R_t·θ_t > 0 between the two rounds.

The round and the fillet are those of :class:`conjugate.geometry.dca.DCAFlank` (``tip_round_at``,
``root_fillet_at``; their rules ``edge_violation``), the ones the casefile checks and
:mod:`meshing.fs_geometry` builds the ring from; this module measures lands and thicknesses on them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from conjugate.geometry.curves import Line
from conjugate.geometry.dca import DCAFlank
from conjugate.geometry.plane import reversed_piece, short_arc


def _polar(p, O) -> float:
    """Polar angle about O from +Y towards +X (rad)."""
    return math.atan2(p[0] - O[0], p[1] - O[1])


def _ang(v) -> float:
    return math.atan2(v[1], v[0])


@dataclass(frozen=True)
class ToothBlank:
    """The DCA tooth with its root and tip circles (S1, mm)."""

    flank: DCAFlank
    r_m: float
    zf: int

    @classmethod
    def from_case(cls, case) -> "ToothBlank":
        return cls(DCAFlank.from_case(case), case.r_m, case.gear.zf)

    @property
    def O(self) -> np.ndarray:
        return np.array([0.0, -self.r_m])

    @property
    def R_root(self) -> float:
        return self.r_m + self.flank.y_root

    @property
    def R_tip(self) -> float:
        return self.r_m + self.flank.y_tip

    @property
    def half_pitch(self) -> float:
        return math.pi / self.zf

    # ------------------------------------------------------------ root
    def fillet(self, rf: float):
        """Root fillet of radius rf: (centre, tangent point on the concave arc, on the root circle),
        the construction of :meth:`DCAFlank.root_fillet_at`.

        Raises ValueError if it does not fit on the flank (:meth:`DCAFlank.root_fillet_violation`
        without the next tooth's fillet: :meth:`root_land` measures that).
        """
        fl = self.flank
        if not rf > 0:
            raise ValueError(f"root fillet {rf} must be > 0")
        bad = fl.root_fillet_violation(rf, adjacent=False)
        if bad is not None:
            raise ValueError(bad[2])
        c, _, _, _ = fl.root_fillet_at(rf)
        Tf = fl.Cf + fl.rho_f * (c - fl.Cf) / np.linalg.norm(c - fl.Cf)
        Tr = self.O + self.R_root * (c - self.O) / np.linalg.norm(c - self.O)
        return c, Tf, Tr

    def root_land(self, rf: float) -> float:
        """Root-circle arc between the fillets of adjacent teeth (mm); < 0 if they overlap."""
        if rf <= 0:
            return 2 * self.R_root * (self.half_pitch - _polar(self.flank.root_corner(), self.O))
        _, _, Tr = self.fillet(rf)
        return 2 * self.R_root * (self.half_pitch - _polar(Tr, self.O))

    def max_fillet_axis(self) -> float:
        """Largest root fillet that fits (tangent to the tooth-space axis: root land 0), mm."""
        fl = self.flank
        e = np.array([math.sin(self.half_pitch), math.cos(self.half_pitch)])
        f = lambda r: float(np.linalg.norm(self.O + (self.R_root + r) * e - fl.Cf)) - (fl.rho_f - r)  # noqa: E731
        if f(0.0) >= 0:
            return 0.0
        return optimize.brentq(f, 0.0, fl.rho_f, xtol=1e-13)

    def max_fillet(self, land: float) -> float:
        """Largest root fillet (mm) that leaves a root land of at least ``land`` mm; 0 if none does."""
        if self.root_land(0.0) <= land:
            return 0.0
        hi = self.max_fillet_axis()

        def g(r):
            try:
                return self.root_land(r) - land
            except ValueError:
                return -1.0
        if land <= 0:
            return hi
        # aim 1e-9 mm above the land asked for, so that the root land at the result is >= it
        r = optimize.brentq(lambda r: g(r) - 1e-9, 0.0, hi * (1 - 1e-12), xtol=1e-14)
        return r if self.root_land(r) >= land else 0.0

    # ------------------------------------------------------------ tip
    def tip_corner(self) -> np.ndarray:
        """Right tip corner T: the convex arc meets the tip circle (S1, mm; :meth:`DCAFlank.tip_corner`)."""
        return self.flank.tip_corner()

    def tip_thickness(self) -> float:
        """Tip-circle arc between the tip corners of the sharp profile (mm)."""
        return 2 * self.R_tip * _polar(self.tip_corner(), self.O)

    def tip_round(self, rt: float):
        """Right tip round of radius rt: (centre, tangent point on the convex arc, on the tip circle,
        the tip flat left between both rounds in mm, the round's end above A in mm of convex arc), the
        construction of :meth:`DCAFlank.tip_round_at` (its rules: :meth:`DCAFlank.tip_round_violation`).
        ValueError if no such circle exists."""
        fl = self.flank
        c, _, _, _ = fl.tip_round_at(rt)
        Ta = fl.Ca + fl.rho_a * (c - fl.Ca) / np.linalg.norm(c - fl.Ca)
        Tt = self.O + self.R_tip * (c - self.O) / np.linalg.norm(c - self.O)
        flat = 2 * self.R_tip * _polar(Tt, self.O)
        above_a = fl.rho_a * (_ang(Ta - fl.Ca) - fl.delta)
        return c, Ta, Tt, flat, above_a

    # ------------------------------------------------------------ chain with the root
    def pieces_with_root(self, rf: float) -> tuple:
        """The FS tooth boundary in S1 from the middle of the left root land to the middle of the
        right one: root arc, fillet, concave arc, line, convex arc, tip line, and mirrored (the
        tooth material on the right of the running direction, as ``backlash.fs_tooth_pieces``)."""
        fl = self.flank
        mid = self.O + self.R_root * np.array([math.sin(self.half_pitch), math.cos(self.half_pitch)])
        if fl.rounded and fl.root_fillet > 0:   # the manufactured flank carries its round and fillet
            right = fl.pieces()
            right = right + (short_arc(self.O, self.R_root, np.array(right[-1].p1), mid),)
            left = tuple(reversed_piece(p.mirrored()) for p in reversed(right))
            return left + (fl.tip_piece(),) + right
        self.fillet(rf)                          # ValueError if it does not fit
        conv, line, _ = fl.pieces()              # the sharp tooth: its convex arc from the tip line
        conc, fil = fl.manufactured(0.0, rf).pieces()[-2:]
        root = short_arc(self.O, self.R_root, np.array(fil.p1), mid)
        right = (conv, line, conc, fil, root)
        left = tuple(reversed_piece(p.mirrored()) for p in reversed(right))
        tl, tr = left[-1].p1, right[0].p0
        return left + (Line(tuple(map(float, tl)), tuple(map(float, tr))),) + right
