"""The flexspline ring outline, exactly: DCA flanks, root fillets, tip and root circles, bore.

Global frame (see :mod:`meshing.chain`): gear centre at the origin, tooth 0 axis on
+Y, tooth k axis at polar angle θ_k = 2πk/zf from +Y towards +X. A point r1 of the
tooth frame S1 maps to R(θ_k)·(r1 + (0, r_m)).

Construction of tooth 0 (right half; the left half is its mirror x → −x):

- tip: the arc of the tip circle R_t = r_m + y_tip between the two tip corners T,
  T' where each convex flank arc meets that circle (circle–circle intersection;
  the DCA tip line y = y_tip touches the tip circle only on the axis, so the corner
  lies a little below the line and the convex arc is trimmed there);
- optional tip round of radius r_t (``dca.tip_round`` > 0) in place of that corner, tangent
  internally to the convex arc (centre at distance ρa − r_t from Ca) and to the tip circle
  (centre at distance R_t − r_t from the origin); the tip arc and the convex arc then end
  at its tangent points T_t and T_a. A sharp corner against a CS flank is an edge contact
  whose pressure and stress are singular (they grow without bound as the mesh is refined);
  the round makes that contact a Hertzian one with a finite, mesh-convergent peak;
- convex arc T → A, line A → F, concave arc F → T_f (DCAFlank pieces);
- root fillet of radius r_f (``dca.root_fillet``) tangent to the concave arc
  (internally: centre at distance ρf − r_f from Cf) and to the root circle
  R_r = r_m + y_root (externally: centre at distance R_r + r_f from the origin);
  T_f and T_r are its tangent points;
- root: the arc of the root circle from T_r of tooth k to T_r' of tooth k + 1.

Every geometric rule (``DCAFlank.violation``, ``DCAFlank.edge_violation``) is checked with a
:class:`casefile.CaseError` naming the key.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from casefile import Case, CaseError
from conjugate.geometry.curves import Arc, Line
from conjugate.geometry.dca import DCAFlank
from conjugate.geometry.manufacture import ToothBlank
from conjugate.geometry.plane import circle_intersections, fillet_between, nearest_by_angle, reversed_piece

from .chain import Labelled, arc_between, mirror_piece, polar_angle, rotate_piece, signed_area


@dataclass(frozen=True)
class FSTooth:
    """Tooth 0 of the FS in the global frame (mm), with the derived radii and angles."""

    zf: int
    r_m: float
    r_bore: float
    r_root: float
    r_tip: float
    fillet: float
    convex: Arc          # right flank, T → A
    line: Line           # A → F
    concave: Arc         # F → T_f
    root_fillet: Arc     # T_f → T_r
    tip_half_angle: float    # polar angle of T, or of T_t with a tip round (rad)
    root_half_angle: float   # polar angle of T_r (rad)
    tip_round: Arc | None = None   # right tip round T_t → T_a (None: sharp corner T)

    # ------------------------------------------------------------ pieces
    def right(self) -> tuple:
        """The right flank from the tip circle down to the root circle, tip end first."""
        flank = (self.convex, self.line, self.concave, self.root_fillet)
        return flank if self.tip_round is None else (self.tip_round,) + flank

    def roles(self) -> tuple:
        """Roles of :meth:`right`'s pieces (without the side prefix)."""
        r = ("convex", "line", "concave", "fillet")
        return r if self.tip_round is None else ("tip_round",) + r

    def tip(self) -> Arc:
        """Tip arc from the left corner T' (or T_t') to the right one (increasing polar angle)."""
        t = self.right()[0].p0
        return arc_between((0.0, 0.0), self.r_tip, (-t[0], t[1]), t)

    def root(self) -> Arc:
        """Root-circle arc from T_r of tooth 0 to the left T_r' of tooth 1."""
        p0 = self.root_fillet.p1
        p1 = rotate_piece(mirror_piece(self.root_fillet), 2 * math.pi / self.zf).p1
        return arc_between((0.0, 0.0), self.r_root, p0, p1)

    def pitch(self) -> list[tuple]:
        """Tooth 0 plus the following root arc, in increasing polar angle, as (piece, group, role)."""
        left = [reversed_piece(mirror_piece(p)) for p in self.right()][::-1]
        roles = self.roles()[::-1]
        out = [(p, "fs_root_fillets" if r == "fillet" else "fs_flanks", "left_" + r)
               for p, r in zip(left, roles)]
        out.append((self.tip(), "fs_tips", "tip"))
        out += [(p, "fs_flanks" if r != "fillet" else "fs_root_fillets", "right_" + r)
                for p, r in zip(self.right(), roles[::-1])]
        out.append((self.root(), "fs_roots", "root"))
        return out

    def ring(self) -> list[Labelled]:
        """All zf teeth: one closed chain of labelled pieces in increasing polar angle."""
        base = self.pitch()
        out = []
        for k in range(self.zf):
            th = 2 * math.pi * k / self.zf
            out += [Labelled(rotate_piece(p, th), g, r, k) for p, g, r in base]
        return out

    def outline_s1(self) -> list:
        """The tooth's outline fillet to fillet (no root arcs) in S1 (origin on the neutral curve)."""
        sh = np.array([0.0, self.r_m])
        out = []
        for p, _, role in self.pitch()[:-1]:
            if isinstance(p, Line):
                out.append(Line(tuple(np.asarray(p.p0) - sh), tuple(np.asarray(p.p1) - sh)))
            else:
                out.append(Arc(tuple(np.asarray(p.center) - sh), p.radius, p.theta0, p.theta1))
        return out

    # ------------------------------------------------------------ exact area
    def area(self) -> float:
        """Exact area of the FS ring (mm²): outline by Green's theorem minus the bore disc."""
        outer = abs(signed_area([lp.piece for lp in self.ring()]))
        return outer - math.pi * self.r_bore**2


def _angle_on(center, p) -> float:
    return math.atan2(p[1] - center[1], p[0] - center[0])


def fs_tooth(case: Case, source: str = "") -> FSTooth:
    """Build and check tooth 0 of the FS ring (global frame, mm); its rules are
    ``DCAFlank.violation`` and ``DCAFlank.edge_violation`` (:mod:`conjugate.geometry.dca`)."""
    fl = DCAFlank.from_case(case)
    g = case.gear
    r_m, zf = case.r_m, g.zf
    rf = case.dca.root_fillet
    bad = fl.violation() or fl.edge_violation(case.dca.tip_round, rf)
    if bad:
        key, value, rule = bad
        if key == "dca.root_fillet" and "adjacent" in rule:
            rule += (f"; the largest root fillet that fits this tooth is "
                     f"{_floor4(ToothBlank.from_case(case).max_fillet_axis())} mm")
        raise CaseError(key, value, rule, source)
    r_tip, r_root, r_bore = r_m + fl.y_tip, r_m + fl.y_root, r_m - g.t / 2.0
    sh = np.array([0.0, r_m])
    ca, cf = fl.Ca + sh, fl.Cf + sh
    A, F = fl.A + sh, fl.F + sh

    # --- tip corner T: convex circle ∩ tip circle, the solution nearest the S1 tip corner
    pts = circle_intersections((0.0, 0.0), r_tip, ca, fl.rho_a)
    T = nearest_by_angle(pts, ca, fl.theta_tip)
    th_T = _angle_on(ca, T)
    tip_half = float(polar_angle(T))
    rt, round_arc = case.dca.tip_round, None
    if rt > 0:
        th_T, tip_half, round_arc = _tip_round(ca, fl, r_tip, rt, T)
    convex = Arc((float(ca[0]), float(ca[1])), fl.rho_a, th_T, fl.delta)
    line = Line(tuple(A), tuple(F))

    # --- root fillet: centre on circle(0, R_r + rf) ∩ circle(Cf, ρf − rf)
    psi_F = math.pi + fl.delta                       # angle of F on the concave circle
    corner = circle_intersections((0.0, 0.0), r_root, cf, fl.rho_f)
    C0 = nearest_by_angle(corner, cf, math.pi + fl.theta_root)
    psi_root = _angle_on(cf, C0) % (2 * math.pi)
    cands = circle_intersections((0.0, 0.0), r_root + rf, cf, fl.rho_f - rf)
    c = nearest_by_angle(cands, cf, psi_root)
    psi_t = _angle_on(cf, c) % (2 * math.pi)
    Tf = cf + fl.rho_f * (c - cf) / np.linalg.norm(c - cf)
    Tr = c * r_root / np.linalg.norm(c)
    concave = Arc((float(cf[0]), float(cf[1])), fl.rho_f, psi_F, psi_t)
    # the fillet turns the opposite way to the concave arc (it is internally tangent): from Tf to Tr
    fillet = arc_between(c, rf, Tf, Tr)
    root_half = float(polar_angle(Tr))
    return FSTooth(zf=zf, r_m=r_m, r_bore=r_bore, r_root=r_root, r_tip=r_tip, fillet=rf, convex=convex,
                   line=line, concave=concave, root_fillet=fillet, tip_half_angle=tip_half,
                   root_half_angle=root_half, tip_round=round_arc)


def _tip_round(ca: np.ndarray, fl: DCAFlank, r_tip: float, rt: float, T: np.ndarray) -> tuple[float, float, Arc]:
    """The right tip round of radius ``rt`` (mm) replacing the corner T (global frame).

    Returns the normal angle of its tangent point T_a on the convex circle (rad, the new start
    of the convex arc), the polar angle of its tangent point T_t on the tip circle (rad, the new
    tip half-angle) and the round itself, T_t → T_a.
    """
    c, Ta, Tt = fillet_between(ca, fl.rho_a, -1, (0.0, 0.0), r_tip, -1, rt, near=T)
    return _angle_on(ca, Ta), float(polar_angle(Tt)), arc_between(c, rt, Tt, Ta)


def _floor4(x: float) -> str:
    """x (mm) rounded down to 4 decimals, as text: a suggested largest value is accepted itself."""
    return f"{math.floor(x * 1e4) / 1e4:.4f}"
