"""The double-circular-arc (DCA) flexspline tooth, exactly (``spec/dca_profile.md``).

Frame S1: origin on the neutral curve, Y1 along the tooth axis, outward; mm.
The right (working) flank runs tip → root: convex arc, straight line A–F,
concave arc. It is parametrised by arc length ``u`` (mm) from the tip corner
(u = 0) to the root line (u = L). Segment ids: 0 convex, 1 line, 2 concave.

For every u the flank gives the point r1, the unit outward normal n1 (angle θ
from +X1), the unit tangent t1 = dr1/du = (n_y, −n_x) and the curvature k with
dn1/du = k·t1 (k = +1/ρa on the convex arc, 0 on the line, −1/ρf on the
concave arc). The left flank is the mirror image x → −x.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .curves import Arc, Line

SEGMENT_NAMES = ("convex", "line", "concave")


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
    @classmethod
    def from_case(cls, case) -> "DCAFlank":
        d, g = case.dca, case.gear
        return cls(y_p=d.hf + g.t / 2.0, ha=d.ha, hf=d.hf, sp=d.sp, delta=math.radians(d.delta),
                   hla=d.hla, hlf=d.hlf, rho_a=d.rho_a, rho_f=d.rho_f,
                   pitch_half_angle=math.pi / g.zf, y_neutral_radius=case.r_m)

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
