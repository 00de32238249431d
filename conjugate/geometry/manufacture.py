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

These are the rules :mod:`meshing.fs_geometry` applies when it builds the ring;
``tests/test_design_eval.py`` compares the two.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from conjugate.geometry.curves import Arc, Line
from conjugate.geometry.dca import DCAFlank
from conjugate.geometry.plane import circle_intersections, nearest_by_angle, reversed_piece, short_arc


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
    def _root_corner_angle(self) -> float:
        """Angle about Cf of the concave arc's intersection with the root circle (rad)."""
        fl = self.flank
        pts = circle_intersections(self.O, self.R_root, fl.Cf, fl.rho_f)
        c0 = nearest_by_angle(pts, fl.Cf, math.pi + fl.theta_root)
        return _ang(c0 - fl.Cf) % (2 * math.pi)

    def fillet(self, rf: float):
        """Root fillet of radius rf: (centre, tangent point on the concave arc, on the root circle).

        Raises ValueError if it does not fit (no tangent circle, or its tangent point on the
        concave arc is not between F and the root circle).
        """
        fl = self.flank
        if not 0 < rf < fl.rho_f:
            raise ValueError(f"root fillet {rf} must lie in (0, rho_f = {fl.rho_f})")
        psi_root = self._root_corner_angle()
        cands = circle_intersections(self.O, self.R_root + rf, fl.Cf, fl.rho_f - rf)
        c = nearest_by_angle(cands, fl.Cf, psi_root)
        psi_t = _ang(c - fl.Cf) % (2 * math.pi)
        if not (math.pi + fl.delta < psi_t < psi_root):
            raise ValueError("root fillet tangent point not on the concave arc")
        Tf = fl.Cf + fl.rho_f * (c - fl.Cf) / np.linalg.norm(c - fl.Cf)
        Tr = self.O + self.R_root * (c - self.O) / np.linalg.norm(c - self.O)
        return c, Tf, Tr

    def root_land(self, rf: float) -> float:
        """Root-circle arc between the fillets of adjacent teeth (mm); < 0 if they overlap."""
        if rf <= 0:
            pts = circle_intersections(self.O, self.R_root, self.flank.Cf, self.flank.rho_f)
            c0 = nearest_by_angle(pts, self.flank.Cf, math.pi + self.flank.theta_root)
            return 2 * self.R_root * (self.half_pitch - _polar(c0, self.O))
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
        """Right tip corner T: the convex arc meets the tip circle (S1, mm)."""
        fl = self.flank
        pts = circle_intersections(self.O, self.R_tip, fl.Ca, fl.rho_a)
        return nearest_by_angle(pts, fl.Ca, fl.theta_tip)

    def tip_thickness(self) -> float:
        """Tip-circle arc between the tip corners of the sharp profile (mm)."""
        return 2 * self.R_tip * _polar(self.tip_corner(), self.O)

    def tip_round(self, rt: float):
        """Right tip round of radius rt: (centre, tangent point on the convex arc, on the tip circle,
        the tip flat left between both rounds in mm, the round's end above A in mm of convex arc).
        The round fits when both lengths are > 0."""
        fl = self.flank
        T = self.tip_corner()
        cands = circle_intersections(self.O, self.R_tip - rt, fl.Ca, fl.rho_a - rt)
        c = nearest_by_angle(cands, fl.Ca, _ang(T - fl.Ca))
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
        c, Tf, Tr = self.fillet(rf)
        conv, line, _ = fl.pieces()
        psi_t = _ang(Tf - fl.Cf) % (2 * math.pi)
        conc = Arc((float(fl.Cf[0]), float(fl.Cf[1])), fl.rho_f, math.pi + fl.delta, psi_t)
        fil = short_arc(c, rf, Tf, Tr)
        mid = self.O + self.R_root * np.array([math.sin(self.half_pitch), math.cos(self.half_pitch)])
        root = short_arc(self.O, self.R_root, Tr, mid)
        right = (conv, line, conc, fil, root)
        left = tuple(reversed_piece(p.mirrored()) for p in reversed(right))
        tl, tr = left[-1].p1, right[0].p0
        return left + (Line(tuple(map(float, tl)), tuple(map(float, tr))),) + right
