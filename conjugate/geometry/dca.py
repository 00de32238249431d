"""The double-circular-arc (DCA) flexspline tooth, exactly (``spec/dca_profile.md``).

Frame S1: origin on the neutral curve, Y1 along the tooth axis, outward; mm.
The right (working) flank runs tip → root: convex arc, straight line A–F,
concave arc. It is parametrised by arc length ``u`` (mm) from the tip corner
(u = 0) to the root line (u = L). Segment ids: 0 convex, 1 line, 2 concave.

For every u the flank gives the point r1, the unit outward normal n1 (angle θ
from +X1), the unit tangent t1 = dr1/du = (n_y, −n_x) and the curvature k with
dn1/du = k·t1 (k = +1/ρa on the convex arc, 0 on the line, −1/ρf on the
concave arc). The left flank is the mirror image x → −x.

With a tip round (``dca.tip_round`` > 0) the flank is the manufactured one,
:class:`RoundedDCAFlank`: tip round, convex arc, line, concave arc and (with
``dca.root_fillet`` > 0) root fillet, from the tip circle to the root circle, every
piece an exact arc or line; the segment ids are then positions along the flank
(``segment_names`` names them). ``tip_round = 0`` keeps the spec's sharp tooth
(this class, unchanged).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from conjugate.geometry.curves import Arc, Line
from conjugate.geometry.plane import circle_intersections, nearest_by_angle

SEGMENT_NAMES = ("convex", "line", "concave")
#: every segment name in flank order (tip → root), for sorting names of either flank kind
ALL_SEGMENT_NAMES = ("tip_round", "convex", "line", "concave", "root_fillet")


@dataclass(frozen=True)
class DCAFlank:
    """Right flank of a DCA tooth in S1 (mm, radians internally)."""

    y_p: float      # pitch line height above the neutral curve
    ha: float
    hf: float
    sp: float
    delta: float    # radians
    hla: float
    hlf: float
    rho_a: float
    rho_f: float
    pitch_half_angle: float   # π/zf, for the root overlap check (rad)
    y_neutral_radius: float   # r_m, for the root overlap check (mm)

    # ------------------------------------------------------------ construction
    segment_names = SEGMENT_NAMES
    rounded = False

    @classmethod
    def from_case(cls, case) -> "DCAFlank":
        """The case's flank: the sharp DCA tooth, or :class:`RoundedDCAFlank` if ``dca.tip_round`` > 0."""
        d, g = case.dca, case.gear
        kw = dict(y_p=d.hf + g.t / 2.0, ha=d.ha, hf=d.hf, sp=d.sp, delta=math.radians(d.delta),
                  hla=d.hla, hlf=d.hlf, rho_a=d.rho_a, rho_f=d.rho_f,
                  pitch_half_angle=math.pi / g.zf, y_neutral_radius=case.r_m)
        tr = float(getattr(d, "tip_round", 0.0) or 0.0)
        if cls is DCAFlank and tr > 0:
            rf = d.root_fillet if isinstance(d.root_fillet, (int, float)) else 0.0
            return RoundedDCAFlank(**kw, tip_round=tr, root_fillet=float(rf))
        return cls(**kw)

    def on_tip(self, local: np.ndarray) -> np.ndarray:
        """Whether S1 points lie on the tooth top (the tip line y = y_tip, to 1 nm)."""
        return np.abs(np.asarray(local)[..., 1] - self.y_tip) < 1e-6

    # ------------------------------------------------------------ derived points
    @cached_property
    def y_root(self) -> float:
        return self.y_p - self.hf

    @cached_property
    def y_tip(self) -> float:
        return self.y_p + self.ha

    @cached_property
    def P(self) -> np.ndarray:
        return np.array([self.sp / 2.0, self.y_p])

    @cached_property
    def updir(self) -> np.ndarray:
        return np.array([-math.sin(self.delta), math.cos(self.delta)])

    @cached_property
    def nline(self) -> np.ndarray:
        return np.array([math.cos(self.delta), math.sin(self.delta)])

    @cached_property
    def A(self) -> np.ndarray:
        return self.P + self.hla * self.updir

    @cached_property
    def F(self) -> np.ndarray:
        return self.P - self.hlf * self.updir

    @cached_property
    def Ca(self) -> np.ndarray:
        return self.A - self.rho_a * self.nline

    @cached_property
    def Cf(self) -> np.ndarray:
        return self.F + self.rho_f * self.nline

    @cached_property
    def theta_tip(self) -> float:
        """Normal angle of the convex arc at the tip line (rad)."""
        s = (self.y_tip - self.Ca[1]) / self.rho_a
        return math.asin(min(1.0, max(-1.0, s)))

    @cached_property
    def theta_root(self) -> float:
        """Normal angle of the concave arc at the root line (rad)."""
        s = (self.Cf[1] - self.y_root) / self.rho_f
        return math.asin(min(1.0, max(-1.0, s)))

    @cached_property
    def breaks(self) -> np.ndarray:
        """Arc-length positions [0, u_A, u_F, L] of tip, A, F and root (mm)."""
        la = self.rho_a * (self.theta_tip - self.delta)
        ll = self.hla + self.hlf
        lf = self.rho_f * (self.theta_root - self.delta)
        return np.array([0.0, la, la + ll, la + ll + lf])

    @cached_property
    def length(self) -> float:
        return float(self.breaks[-1])

    def pieces(self) -> tuple[Arc, Line, Arc]:
        """The flank tip → root as exact pieces (S1, mm)."""
        ca, cf = self.Ca, self.Cf
        return (
            Arc((ca[0], ca[1]), self.rho_a, self.theta_tip, self.delta),
            Line(tuple(self.A), tuple(self.F)),
            Arc((cf[0], cf[1]), self.rho_f, math.pi + self.delta, math.pi + self.theta_root),
        )

    # ------------------------------------------------------------ checks
    def violation(self) -> tuple[str, float, str] | None:
        """The first rule of ``spec/dca_profile.md`` the tooth breaks, as (case key, its value, rule),
        or None for a valid DCA tooth (the loader turns it into a ``casefile.CaseError``)."""
        ya, yf = self.A[1], self.F[1]
        if ya >= self.y_tip:
            return ("dca.hla", self.hla, f"tangent point A (y = {ya:.4f} mm) must lie below the "
                    f"tip line y_tip = {self.y_tip:.4f} mm")
        if yf <= self.y_root:
            return ("dca.hlf", self.hlf, f"tangent point F (y = {yf:.4f} mm) must lie above the "
                    f"root line y_root = {self.y_root:.4f} mm")
        if self.y_tip - self.Ca[1] > self.rho_a:
            return ("dca.rho_a", self.rho_a, "the convex arc must reach the tip line "
                    f"(needs rho_a >= {self.y_tip - self.Ca[1]:.4f} mm)")
        if self.Cf[1] - self.y_root > self.rho_f:
            return ("dca.rho_f", self.rho_f, "the concave arc must reach the root line "
                    f"(needs rho_f >= {self.Cf[1] - self.y_root:.4f} mm)")
        x_tip = self.Ca[0] + self.rho_a * math.cos(self.theta_tip)
        if x_tip <= 0:
            return ("dca.sp", self.sp, f"the tooth must have positive thickness at the tip "
                    f"(half-width there is {x_tip:.4f} mm)")
        if self.theta_tip > math.pi / 2 - 1e-9 or self.theta_root > math.pi / 2 - 1e-9:
            return ("dca.delta", math.degrees(self.delta), "the flank must be single-valued in y (no overhang)")
        x_root = self.Cf[0] - self.rho_f * math.cos(self.theta_root)
        gap = 2 * self.pitch_half_angle * (self.y_neutral_radius + self.y_root)
        if 2 * x_root >= gap:
            return ("dca.sp", self.sp, f"adjacent teeth overlap at the root circle: tooth width "
                    f"{2 * x_root:.4f} mm >= pitch there {gap:.4f} mm")
        return None

    # ------------------------------------------------------------ the blank: tip and root circles, round, fillet
    # The gear centre is O = (0, −r_m), the tip circle R_t = r_m + y_tip and the root circle
    # R_r = r_m + y_root about O (the FS ring that is meshed). These constructions are the only ones of
    # the tooth's tip corner, tip round and root fillet: RoundedDCAFlank, conjugate.geometry.manufacture,
    # casefile's checks and meshing.fs_geometry use them.
    @cached_property
    def O(self) -> np.ndarray:
        return np.array([0.0, -self.y_neutral_radius])

    @cached_property
    def R_tip(self) -> float:
        return self.y_neutral_radius + self.y_tip

    @cached_property
    def R_root(self) -> float:
        return self.y_neutral_radius + self.y_root

    def tip_corner(self) -> np.ndarray:
        """The right tip corner T of the sharp tooth: the convex arc meets the tip circle (S1, mm);
        ValueError if they do not meet."""
        return _meet(self.O, self.R_tip, self.Ca, self.rho_a, self.Ca, self.theta_tip)

    def tip_round_at(self, rt: float):
        """The right tip round of radius ``rt`` (mm), tangent internally to the convex arc (centre at
        ρa − rt from Ca) and to the tip circle (at R_t − rt from O): (centre, normal angle of its
        tangent point T_a on the convex arc, polar angle from +X of T_t about O, normal angle of the
        corner T) (rad). ``rt`` = 0 gives the corner itself. ValueError if no such circle exists."""
        ca = self.Ca
        corner = self.tip_corner()
        a_corner = math.atan2(corner[1] - ca[1], corner[0] - ca[0])
        c = _meet(self.O, self.R_tip - rt, ca, self.rho_a - rt, ca, a_corner)
        th_a = math.atan2(c[1] - ca[1], c[0] - ca[0])
        th_t = math.atan2(c[1] - self.O[1], c[0] - self.O[0])
        return c, th_a, th_t, a_corner

    def root_corner(self) -> np.ndarray:
        """The right root corner of the sharp tooth: the concave arc meets the root circle (S1, mm);
        ValueError if they do not meet."""
        return _meet(self.O, self.R_root, self.Cf, self.rho_f, self.Cf, math.pi + self.theta_root)

    def root_corner_angle(self) -> float:
        """Angle ψ_root about Cf (in [0, 2π)) of :meth:`root_corner` (rad)."""
        cf, corner = self.Cf, self.root_corner()
        return math.atan2(corner[1] - cf[1], corner[0] - cf[0]) % (2 * math.pi)

    def root_fillet_at(self, rf: float):
        """The right root fillet of radius ``rf`` (mm), tangent internally to the concave arc (centre
        at ρf − rf from Cf) and externally to the root circle (at R_r + rf from O): (centre, outward
        normal angle of the concave arc at its tangent point T_f, polar angle from +X of T_r about O,
        ψ_root of :meth:`root_corner_angle`) (rad). ValueError if no such circle exists."""
        cf = self.Cf
        psi_root = self.root_corner_angle()
        c = _meet(self.O, self.R_root + rf, cf, self.rho_f - rf, cf, psi_root)
        psi_t = math.atan2(c[1] - cf[1], c[0] - cf[0]) % (2 * math.pi)
        th_f = psi_t - math.pi                       # the concave arc's outward normal at T_f
        th_r = math.atan2(c[1] - self.O[1], c[0] - self.O[0])
        return c, th_f, th_r, psi_root

    def edge_violation(self, tip_round: float, root_fillet: float) -> tuple[str, float, str] | None:
        """The rules of the manufactured tooth's edges, as (case key, its value, rule) or None: the
        convex arc meets the tip circle above A with a positive tooth thickness there; the tip round
        (``tip_round`` > 0) is smaller than ρa, exists, ends on the convex arc between A and the corner
        and leaves a flat on the tip circle; the root fillet (``root_fillet`` > 0) is smaller than ρf,
        exists, touches the concave arc between F and the root circle and stays clear of the next
        tooth's fillet (its tangent point T_r within half the pitch: a root land > 0)."""
        ca, deg = self.Ca, math.degrees
        try:
            T = self.tip_corner()
        except ValueError:
            return ("dca.rho_a", self.rho_a, "the convex arc does not reach the tip circle")
        th_T = math.atan2(T[1] - ca[1], T[0] - ca[0])
        # the tip circle lies below the tip line (touching it on the axis only): th_T <= θ_tip up to rounding
        if not self.delta < th_T <= self.theta_tip + 1e-12:
            return ("dca.ha", self.ha, "the tip circle must meet the convex arc above its tangent point A "
                    f"(corner at normal angle {deg(th_T):.3f}°, A at {deg(self.delta):.3f}°)")
        tip_half = math.atan2(T[0] - self.O[0], T[1] - self.O[1])
        if not tip_half > 0:
            return ("dca.sp", self.sp, "the tooth must have positive thickness on the tip circle "
                    f"(half-angle {deg(tip_half):.4f}°)")
        if tip_round > 0 and (bad := self.tip_round_violation(tip_round)) is not None:
            return bad
        if root_fillet > 0:
            return self.root_fillet_violation(root_fillet)
        return None

    def tip_round_violation(self, rt: float) -> tuple[str, float, str] | None:
        """The tip round's rules (see :meth:`edge_violation`), for ``rt`` > 0."""
        deg = math.degrees
        if not rt < self.rho_a:
            return ("dca.tip_round", rt, "the tip round must be smaller than the convex arc radius "
                    f"rho_a = {self.rho_a} mm")
        try:
            _, th_a, th_t, a_corner = self.tip_round_at(rt)
        except ValueError:
            return ("dca.tip_round", rt, "no circle of this radius is tangent to both the convex arc and "
                    "the tip circle")
        if not self.delta < th_a < a_corner:
            return ("dca.tip_round", rt, "the tip round does not fit on the convex arc: its tangent point "
                    f"(normal angle {deg(th_a):.3f}°) must lie above A ({deg(self.delta):.3f}°)")
        if not th_t < math.pi / 2:
            return ("dca.tip_round", rt, "the tip rounds of the two flanks overlap: the tip circle keeps no "
                    f"flat (tangent point at polar angle {deg(math.pi / 2 - th_t):.4f}°)")
        return None

    def root_fillet_violation(self, rf: float, adjacent: bool = True) -> tuple[str, float, str] | None:
        """The root fillet's rules (see :meth:`edge_violation`), for ``rf`` > 0; ``adjacent``: with the
        rule against the next tooth's fillet (without it, the fillet's own fit on this flank)."""
        deg = math.degrees
        if not rf < self.rho_f:
            return ("dca.root_fillet", rf, "the root fillet does not fit: its radius must be smaller than "
                    f"the concave arc radius rho_f = {self.rho_f} mm")
        try:
            self.root_corner_angle()
        except ValueError:
            return ("dca.rho_f", self.rho_f, "the concave arc does not reach the root circle")
        try:
            _, th_f, th_r, psi_root = self.root_fillet_at(rf)
        except ValueError:
            return ("dca.root_fillet", rf, "the root fillet does not fit between the concave arc and the "
                    "root circle (no tangent circle of that radius)")
        if not self.delta < th_f < psi_root - math.pi:
            return ("dca.root_fillet", rf, "the root fillet does not fit: its tangent point on the concave "
                    f"arc (normal angle {deg(th_f):.3f}°) must lie between F ({deg(self.delta):.3f}°) and the "
                    f"root circle ({deg(psi_root - math.pi):.3f}°)")
        root_half = math.pi / 2 - th_r                  # T_r's polar angle about O from +Y
        if adjacent and not root_half < self.pitch_half_angle:
            return ("dca.root_fillet", rf, "the root fillet does not fit: fillets of adjacent teeth overlap "
                    f"(this one reaches the root circle at {deg(root_half):.4f}°, beyond half the pitch "
                    f"{deg(self.pitch_half_angle):.4f}°)")
        return None

    def manufactured(self, tip_round: float, root_fillet: float) -> "RoundedDCAFlank":
        """This tooth with the tip round ``tip_round`` (0: the sharp corner on the tip circle) and the
        root fillet ``root_fillet`` (0: none), as a :class:`RoundedDCAFlank` (itself if it is that one)."""
        if self.rounded and (self.tip_round, self.root_fillet) == (tip_round, root_fillet):
            return self
        kw = {f: getattr(self, f) for f in ("y_p", "ha", "hf", "sp", "delta", "hla", "hlf", "rho_a", "rho_f",
                                             "pitch_half_angle", "y_neutral_radius")}
        return RoundedDCAFlank(**kw, tip_round=float(tip_round), root_fillet=float(root_fillet))

    # ------------------------------------------------------------ evaluation
    def segment(self, u: np.ndarray) -> np.ndarray:
        """Segment id (0 convex, 1 line, 2 concave) of each u."""
        b = self.breaks
        return np.clip(np.searchsorted(b, np.asarray(u), side="right") - 1, 0, 2)

    def _seg(self, u: np.ndarray, seg: int | None) -> np.ndarray:
        return self.segment(u) if seg is None else np.full(np.shape(u), seg)

    def theta(self, u: np.ndarray, seg: int | None = None) -> np.ndarray:
        """Normal angle θ(u) (rad): n1 = (cos θ, sin θ). ``seg`` forces one segment's formula (its
        analytic continuation beyond the segment), as for every method below."""
        u = np.asarray(u, dtype=float)
        b = self.breaks
        th_a = self.theta_tip - u / self.rho_a
        th_f = self.delta + (u - b[2]) / self.rho_f
        if seg is not None:
            return (th_a, np.full(u.shape, self.delta), th_f)[seg]
        return np.where(u < b[1], th_a, np.where(u <= b[2], self.delta, th_f))

    def curvature(self, u: np.ndarray, seg: int | None = None) -> np.ndarray:
        """k(u) with dn1/du = k·t1 (1/mm)."""
        return np.choose(self._seg(u, seg), [1.0 / self.rho_a, 0.0, -1.0 / self.rho_f])

    def point(self, u: np.ndarray, seg: int | None = None) -> np.ndarray:
        """Flank points r1(u), shape (..., 2) (mm)."""
        u = np.asarray(u, dtype=float)
        b = self.breaks
        th = self.theta(u, seg)
        c, s = np.cos(th), np.sin(th)
        conv = np.stack([self.Ca[0] + self.rho_a * c, self.Ca[1] + self.rho_a * s], -1)
        lin = self.A + (u - b[1])[..., None] * (-self.updir)
        conc = np.stack([self.Cf[0] - self.rho_f * c, self.Cf[1] - self.rho_f * s], -1)
        sg = self._seg(u, seg)[..., None]
        return np.where(sg == 0, conv, np.where(sg == 1, lin, conc))

    def normal(self, u: np.ndarray, seg: int | None = None) -> np.ndarray:
        """Unit outward normals n1(u), shape (..., 2)."""
        th = self.theta(u, seg)
        return np.stack([np.cos(th), np.sin(th)], -1)

    def tangent(self, u: np.ndarray, seg: int | None = None) -> np.ndarray:
        """Unit tangents t1 = dr1/du (pointing towards the root), shape (..., 2)."""
        th = self.theta(u, seg)
        return np.stack([np.sin(th), -np.cos(th)], -1)

    def frame(self, u: np.ndarray, seg: int | None = None):
        """(r1, n1, t1, k) at u in one pass: point, normal, tangent, curvature (as the methods above)."""
        u = np.asarray(u, dtype=float)
        b = self.breaks
        sg = self._seg(u, seg)
        th = self.theta(u, seg)
        c, s = np.cos(th), np.sin(th)
        r1 = np.empty(u.shape + (2,))
        if seg is None or seg == 0:
            r1[..., 0] = self.Ca[0] + self.rho_a * c
            r1[..., 1] = self.Ca[1] + self.rho_a * s
        if seg is None or seg == 1:
            lin = self.A + (u - b[1])[..., None] * (-self.updir)
            if seg is None:
                r1 = np.where((sg == 1)[..., None], lin, r1)
            else:
                r1 = lin
        if seg is None or seg == 2:
            conc = np.stack([self.Cf[0] - self.rho_f * c, self.Cf[1] - self.rho_f * s], -1)
            r1 = np.where((sg == 2)[..., None], conc, r1) if seg is None else conc
        n1 = np.empty(u.shape + (2,))
        n1[..., 0], n1[..., 1] = c, s
        t1 = np.empty(u.shape + (2,))
        t1[..., 0], t1[..., 1] = s, -c
        k = np.choose(sg, [1.0 / self.rho_a, 0.0, -1.0 / self.rho_f])
        return r1, n1, t1, k

    # ------------------------------------------------------------ tooth region
    def half_width(self, y: np.ndarray) -> np.ndarray:
        """Right-flank x at height y, for y_root <= y <= y_tip (mm); clamped outside."""
        y = np.clip(np.asarray(y, dtype=float), self.y_root, self.y_tip)
        xa = self.Ca[0] + np.sqrt(np.maximum(self.rho_a**2 - (y - self.Ca[1]) ** 2, 0.0))
        xl = self.sp / 2.0 - (y - self.y_p) * math.tan(self.delta)
        xf = self.Cf[0] - np.sqrt(np.maximum(self.rho_f**2 - (y - self.Cf[1]) ** 2, 0.0))
        return np.where(y >= self.A[1], xa, np.where(y >= self.F[1], xl, xf))

    def inside_depth(self, xy: np.ndarray) -> np.ndarray:
        """How far points lie inside the tooth (mm): > 0 inside, < 0 outside.

        The tooth is {y_root ≤ y ≤ y_tip, |x| ≤ half_width(y)}; the depth is
        min(half_width(y) − |x|, y − y_root, y_tip − y), exact on the boundary.
        """
        x, y = xy[..., 0], xy[..., 1]
        return np.minimum(np.minimum(self.half_width(y) - np.abs(x), y - self.y_root), self.y_tip - y)


# ---------------------------------------------------------------------------- the manufactured flank
def _meet(c1, r1: float, c2, r2: float, center, angle: float) -> np.ndarray:
    """The intersection of circles (c1, r1) and (c2, r2) whose angle about ``center`` is nearest
    ``angle`` (rad); ValueError if they do not intersect."""
    pts = circle_intersections(c1, r1, c2, r2)
    if len(pts) == 0:
        raise ValueError("circles do not intersect")
    return nearest_by_angle(pts, center, angle)


@dataclass(frozen=True)
class RoundedDCAFlank(DCAFlank):
    """The manufactured right flank in S1: tip round, convex arc, line, concave arc, root fillet.

    The gear centre is O = (0, −r_m) (r_m = ``y_neutral_radius``), the tip circle R_t = r_m + y_tip
    and the root circle R_r = r_m + y_root about O, as the FS ring that is meshed
    (:mod:`meshing.fs_geometry`, the same construction):

    - tip round of radius r_t, tangent internally to the convex arc (centre at distance ρa − r_t
      from Ca) and to the tip circle (at distance R_t − r_t from O), from its tangent point T_t on
      the tip circle (u = 0) to T_a on the convex arc;
    - convex arc T_a → A, line A → F, concave arc F → T_f;
    - root fillet of radius r_f (if ``root_fillet`` > 0), tangent internally to the concave arc
      (centre at distance ρf − r_f from Cf) and externally to the root circle (at R_r + r_f from
      O), T_f → T_r; without it the concave arc ends on the root line, as the sharp tooth.

    u is the arc length from T_t; the segment ids are positions (``segment_names``). Every
    method has the meaning of :class:`DCAFlank`'s; ``seg`` forces one piece's formulas (its
    analytic continuation). The tooth region is bounded by the flanks, the tip circle (between
    the two rounds) and the root circle.
    """

    tip_round: float = 0.0
    root_fillet: float = 0.0
    rounded = True

    # ------------------------------------------------------------ construction
    @cached_property
    def _round(self):
        """(centre, T_a normal angle on the convex arc, T_t normal angle, the corner's) of the tip round."""
        return self.tip_round_at(self.tip_round)

    @cached_property
    def _fillet(self):
        """(centre, T_f normal angle on the concave arc, T_r normal angle, ψ_root) of the root fillet."""
        return self.root_fillet_at(self.root_fillet)

    @cached_property
    def _table(self) -> dict:
        """Per piece: kind (+1 convex arc, 0 line, −1 concave arc), centre, radius, start normal angle.
        With ``tip_round`` = 0 the tooth keeps its sharp corner on the tip circle (no tip_round piece:
        the convex arc starts at the corner, which is what the round of radius 0 reduces to)."""
        rc, th_a, th_t, _ = self._round
        names, kinds, cen, rad, th0 = ["tip_round", "convex", "line", "concave"], [1, 1, 0, -1], \
            [rc, self.Ca, self.A, self.Cf], [self.tip_round, self.rho_a, 0.0, self.rho_f], \
            [th_t, th_a, self.delta, self.delta]
        lens = [self.tip_round * (th_t - th_a), self.rho_a * (th_a - self.delta), self.hla + self.hlf]
        if self.tip_round == 0:
            names, kinds, cen, rad, th0, lens = names[1:], kinds[1:], cen[1:], rad[1:], th0[1:], lens[1:]
        if self.root_fillet > 0:
            fc, th_f, th_r, _ = self._fillet
            lens += [self.rho_f * (th_f - self.delta), self.root_fillet * (th_r - th_f)]
            names.append("root_fillet"), kinds.append(-1), cen.append(fc), rad.append(self.root_fillet)
            th0.append(th_f)
        else:
            lens.append(self.rho_f * (self.theta_root - self.delta))
        k = np.array([(1.0 / r if kd > 0 else -1.0 / r) if kd else 0.0 for kd, r in zip(kinds, rad)])
        return {"names": tuple(names), "kind": np.array(kinds), "center": np.array(cen, float),
                "radius": np.array(rad, float), "theta0": np.array(th0, float), "k": k,
                "breaks": np.concatenate([[0.0], np.cumsum(lens)])}

    @property
    def segment_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return self._table["names"]

    @cached_property
    def breaks(self) -> np.ndarray:
        """Arc-length positions of T_t, T_a, A, F, (T_f,) and the flank's root end (mm)."""
        return self._table["breaks"]

    def pieces(self) -> tuple:
        """The flank tip → root as exact pieces (S1, mm)."""
        t = self._table
        out = []
        for i, kd in enumerate(t["kind"]):
            th0 = t["theta0"][i]
            th1 = th0 - t["k"][i] * (t["breaks"][i + 1] - t["breaks"][i])
            c, r = t["center"][i], float(t["radius"][i])
            if kd > 0:
                out.append(Arc((float(c[0]), float(c[1])), r, float(th0), float(th1)))
            elif kd < 0:
                out.append(Arc((float(c[0]), float(c[1])), r, float(th0 + math.pi), float(th1 + math.pi)))
            else:
                out.append(Line(tuple(map(float, self.A)), tuple(map(float, self.F))))
        return tuple(out)

    def tip_piece(self) -> Arc:
        """The tooth top: the tip-circle arc from the left T_t' to the right T_t (S1)."""
        _, _, th_t, _ = self._round
        return Arc((0.0, float(self.O[1])), self.R_tip, math.pi - th_t, th_t)

    # ------------------------------------------------------------ checks
    def violation(self) -> tuple[str, float, str] | None:
        """The sharp tooth's rules, then the round's and the fillet's (:meth:`DCAFlank.edge_violation`):
        (case key, value, rule) or None."""
        bad = super().violation()
        if bad is not None:
            return bad
        if self.y_neutral_radius <= 0:
            return ("dca.tip_round", self.tip_round, "the rounded tooth needs the neutral radius r_m > 0")
        return self.edge_violation(self.tip_round, self.root_fillet)

    # ------------------------------------------------------------ evaluation
    def segment(self, u: np.ndarray) -> np.ndarray:
        b = self.breaks
        return np.clip(np.searchsorted(b, np.asarray(u), side="right") - 1, 0, len(b) - 2)

    def theta(self, u: np.ndarray, seg: int | None = None) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        t = self._table
        sg = self._seg(u, seg)
        return t["theta0"][sg] - t["k"][sg] * (u - t["breaks"][sg])

    def curvature(self, u: np.ndarray, seg: int | None = None) -> np.ndarray:
        return self._table["k"][self._seg(u, seg)]

    def frame(self, u: np.ndarray, seg: int | None = None):
        u = np.asarray(u, dtype=float)
        t = self._table
        sg = self._seg(u, seg)
        th = t["theta0"][sg] - t["k"][sg] * (u - t["breaks"][sg])
        c, s = np.cos(th), np.sin(th)
        n1 = np.empty(u.shape + (2,))
        n1[..., 0], n1[..., 1] = c, s
        t1 = np.empty(u.shape + (2,))
        t1[..., 0], t1[..., 1] = s, -c
        kind = t["kind"][sg]
        rs = np.where(kind > 0, 1.0, -1.0) * t["radius"][sg]          # r1 = centre ± ρ·n1 on an arc
        r1 = t["center"][sg] + rs[..., None] * n1
        lin = self.A + (u - t["breaks"][2])[..., None] * t1
        r1 = np.where((kind == 0)[..., None], lin, r1)
        return r1, n1, t1, t["k"][sg]

    def point(self, u: np.ndarray, seg: int | None = None) -> np.ndarray:
        return self.frame(u, seg)[0]

    def normal(self, u: np.ndarray, seg: int | None = None) -> np.ndarray:
        return self.frame(u, seg)[1]

    def tangent(self, u: np.ndarray, seg: int | None = None) -> np.ndarray:
        return self.frame(u, seg)[2]

    # ------------------------------------------------------------ tooth region
    @cached_property
    def _ybreaks(self) -> np.ndarray:
        """Heights of the piece ends, tip → root (decreasing: every piece is single-valued in y)."""
        return self.point(self.breaks)[:, 1]

    @cached_property
    def _height_table(self) -> tuple[np.ndarray, ...]:
        """Per piece, the coefficients of :meth:`_on_height`: x = A + S·root + B·(y − Y0) and
        n_x = C + root / Q, root = √(max(P² − (y − cy)², 0)). An arc: A = its centre's x, S = ±1,
        B = Y0 = C = 0, P = Q = its radius; the line: A = sp/2, B = −tan δ, Y0 = y_p, C = cos δ,
        S = 0, P = 1, Q = ∞ (root finite and unused). The same operations as the piecewise formulas,
        so the same bits."""
        t = self._table
        kind, c, r = np.asarray(t["kind"]), np.asarray(t["center"], float), np.asarray(t["radius"], float)
        line = kind == 0
        A = np.where(line, self.sp / 2.0, c[:, 0])
        S = np.where(line, 0.0, np.where(kind > 0, 1.0, -1.0))
        B = np.where(line, -math.tan(self.delta), 0.0)
        Y0 = np.where(line, self.y_p, 0.0)
        C = np.where(line, math.cos(self.delta), 0.0)
        P = np.where(line, 1.0, r)
        Q = np.where(line, np.inf, r)
        cy = np.where(line, 0.0, c[:, 1])
        return A, S, B, Y0, C, P, Q, cy

    def _on_height(self, y: np.ndarray):
        """(x, n_x) of the right flank at heights y, clamped to the flank's height range."""
        yb = self._ybreaks
        y = np.clip(np.asarray(y, dtype=float), yb[-1], yb[0])
        sg = np.clip(np.searchsorted(-yb, -y, side="left") - 1, 0, len(yb) - 2)
        A, S, B, Y0, C, P, Q, cy = (np.take(a, sg) for a in self._height_table)
        root = np.sqrt(np.maximum(P**2 - (y - cy) ** 2, 0.0))
        return A + S * root + B * (y - Y0), C + root / Q

    def half_width(self, y: np.ndarray) -> np.ndarray:
        """Right-flank x at height y over the flank's height range (mm); clamped outside."""
        return self._on_height(y)[0]

    def inside_depth(self, xy: np.ndarray) -> np.ndarray:
        """How far points lie inside the tooth (mm): > 0 inside, < 0 outside, 0 on the boundary.

        min((half_width(y) − |x|)·n_x(y), R_t − |r − O|, |r − O| − R_r): the flank term is the
        horizontal gap times the normal's x component, the normal distance to first order (the round
        is nearly horizontal near the tip circle, where the horizontal gap alone would overstate it).
        """
        x, y = xy[..., 0], xy[..., 1]
        hw, nx = self._on_height(y)
        rho = np.hypot(x - self.O[0], y - self.O[1])
        return np.minimum(np.minimum((hw - np.abs(x)) * nx, self.R_tip - rho), rho - self.R_root)

    def on_tip(self, local: np.ndarray) -> np.ndarray:
        """Whether S1 points lie on the tooth top (the tip circle between the rounds, to 1 nm)."""
        local = np.asarray(local)
        rho = np.hypot(local[..., 0] - self.O[0], local[..., 1] - self.O[1])
        x_t = self.point(np.array(0.0))[0]
        return (np.abs(rho - self.R_tip) < 1e-6) & (np.abs(local[..., 0]) <= x_t + 1e-9)
