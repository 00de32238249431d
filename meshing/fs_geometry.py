"""The flexspline ring outline, exactly: DCA flanks, root fillets, tip and root circles, bore.

Global frame (see :mod:`meshing.chain`): gear centre at the origin, tooth 0 axis on
+Y, tooth k axis at polar angle θ_k = 2πk/zf from +Y towards +X. A point r1 of the
tooth frame S1 maps to R(θ_k)·(r1 + (0, r_m)).

Tooth 0 (right half; the left half is its mirror x → −x) is the manufactured tooth of
:meth:`conjugate.geometry.dca.DCAFlank.manufactured`, built in S1 and translated by (0, r_m):

- tip: the arc of the tip circle R_t = r_m + y_tip between the two tip corners T,
  T' where each convex flank arc meets that circle (the DCA tip line y = y_tip touches the
  tip circle only on the axis, so the corner lies a little below the line and the convex arc
  is trimmed there);
- optional tip round of radius r_t (``dca.tip_round`` > 0) in place of that corner, tangent
  internally to the convex arc and to the tip circle; the tip arc and the convex arc then end
  at its tangent points T_t and T_a. A sharp corner against a CS flank is an edge contact
  whose pressure and stress are singular (they grow without bound as the mesh is refined);
  the round makes that contact a Hertzian one with a finite, mesh-convergent peak;
- convex arc → A, line A → F, concave arc F → T_f;
- root fillet of radius r_f (``dca.root_fillet``) tangent to the concave arc and to the root
  circle R_r = r_m + y_root; T_f and T_r are its tangent points;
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
from conjugate.geometry.plane import reversed_piece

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


def _placed(pc, r_m: float):
    """A piece of the tooth frame S1 in the global frame of tooth 0: translated by (0, r_m)."""
    if isinstance(pc, Line):
        return Line((pc.p0[0], pc.p0[1] + r_m), (pc.p1[0], pc.p1[1] + r_m))
    return Arc((pc.center[0], pc.center[1] + r_m), pc.radius, pc.theta0, pc.theta1)


def fs_tooth(case: Case, source: str = "") -> FSTooth:
    """Build and check tooth 0 of the FS ring (global frame, mm).

    The flank, its tip round (or its sharp corner on the tip circle) and its root fillet are the
    manufactured tooth of :meth:`conjugate.geometry.dca.DCAFlank.manufactured`, built in S1 and
    translated here; its rules are ``DCAFlank.violation`` and ``DCAFlank.edge_violation``."""
    fl = DCAFlank.from_case(case)
    g, d = case.gear, case.dca
    r_m, zf = case.r_m, g.zf
    bad = fl.violation() or fl.edge_violation(d.tip_round, d.root_fillet)
    if bad:
        key, value, rule = bad
        if key == "dca.root_fillet" and "adjacent" in rule:
            rule += (f"; the largest root fillet that fits this tooth is "
                     f"{_floor4(ToothBlank.from_case(case).max_fillet_axis())} mm")
        raise CaseError(key, value, rule, source)
    made = fl.manufactured(d.tip_round, d.root_fillet)
    piece = {n: _placed(pc, r_m) for n, pc in zip(made.segment_names, made.pieces())}
    right = tuple(piece.values())
    return FSTooth(zf=zf, r_m=r_m, r_bore=r_m - g.t / 2.0, r_root=r_m + fl.y_root, r_tip=r_m + fl.y_tip,
                   fillet=d.root_fillet, convex=piece["convex"], line=piece["line"], concave=piece["concave"],
                   root_fillet=piece["root_fillet"], tip_half_angle=float(polar_angle(right[0].p0)),
                   root_half_angle=float(polar_angle(right[-1].p1)), tip_round=piece.get("tip_round"))


def _floor4(x: float) -> str:
    """x (mm) rounded down to 4 decimals, as text: a suggested largest value is accepted itself."""
    return f"{math.floor(x * 1e4) / 1e4:.4f}"
