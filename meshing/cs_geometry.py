"""The circular-spline ring: one fitted tooth-space chain replicated zc times, and its checks.

Input: a chain of exact pieces (conjugate.geometry.curves Line/Arc) in S2 (origin at the gear
centre, Y2 on the tooth-space axis, mm) covering one CS pitch from polar angle −π/zc to
+π/zc: tooth-tip middle → left flank → bottom → right flank → next tooth-tip middle
(``conjugate.stages.profile.CSToothSpace.pieces``). Tooth space k is that chain turned by
R(2πk/zc), i.e. its axis at polar angle 2πk/zc from +Y towards +X (the FS sense).

Each piece gets a physical group: ``cs_tips`` / ``cs_bottoms`` (arcs concentric with the
gear, on the inner / outer radius), ``cs_fillets`` and ``cs_flanks``. If the tooth space
carries names (an attribute ``names``, ``labels`` or ``kinds``, one string per piece containing
"fillet", "bottom", "tip", or "flank"/"convex"/"concave"/"line" — checked in that order) they are used; otherwise the pieces are classified
geometrically: concentric arcs are tips or bottoms, arcs of radius ``fillet`` (the case's
``cs_profile.fillet``, relative 1e-6) next to a tip or bottom are fillets, the rest flanks.
A fully rounded CS tip (no tip-circle piece: the two tip fillets meet on the tooth middle)
has its tip fillets, the first and last pieces of the chain, in ``cs_tips``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from casefile import Case, CaseError
from conjugate.geometry.curves import Arc, Line, sample_chain
from conjugate.geometry.plane import rot

from conjugate.profile.toothspace import MIN_PIECE_M

from .chain import Labelled, distance_to_chain, end, polar_angle, rotate_piece, signed_area, start

CS_GROUPS = ("cs_tips", "cs_fillets", "cs_flanks", "cs_bottoms")
OUTER_PITCH_RATIO = 1.25   # default CS outer radius, in pitch radii r_p = m·zf/2 (at least the tooth-space
                           # bottom + 4·t, the rule of CSRing.check)


def default_outer_radius(case: Case) -> float:
    """The CS outer radius that follows the gear (mm): OUTER_PITCH_RATIO·r_p, or the tooth-space bottom
    radius a + y_tip + c_tip plus 4·t if that is larger (``mesh.cs_outer_radius`` = 0 asks for it)."""
    from conjugate.geometry.dca import DCAFlank

    r_bottom = case.neutral.major_radius + DCAFlank.from_case(case).y_tip + case.cs_profile.c_tip
    return max(OUTER_PITCH_RATIO * case.gear.r_p, r_bottom + 4.0 * case.gear.t)


def outer_radius(case: Case) -> float:
    """``mesh.cs_outer_radius``, or :func:`default_outer_radius` when it is 0 (mm)."""
    r = case.mesh.cs_outer_radius
    return r if r > 0 else default_outer_radius(case)
MAX_CORNER = math.radians(30.0)   # largest direction change accepted where two pieces meet
SYMMETRY_TOL_M = 1e-9             # a tooth-space chain is mirror-symmetric about its axis if its mirror image lies
                                  # within this many modules of it (the profile stage's left flank is the exact
                                  # mirror of the right: round-off, ~1e-14 mm); an asymmetry below it moves an
                                  # assembly depth (meshing.interference.cs_depth) by less, ≤ 5e-10 mm on the gallery


def _tangent(pc, at_end: bool) -> np.ndarray:
    if isinstance(pc, Line):
        d = np.subtract(pc.p1, pc.p0)
        return d / np.linalg.norm(d)
    th = pc.theta1 if at_end else pc.theta0
    sg = math.copysign(1.0, pc.theta1 - pc.theta0)
    return sg * np.array([-math.sin(th), math.cos(th)])


def _turn(a, b) -> float:
    """Direction change (rad) from the end of piece a to the start of piece b."""
    ta, tb = _tangent(a, True), _tangent(b, False)
    return abs(math.atan2(ta[0] * tb[1] - ta[1] * tb[0], float(ta @ tb)))


def _group_of_label(label: str) -> str:
    s = label.lower()
    for key, grp in (("fillet", "cs_fillets"), ("bottom", "cs_bottoms"), ("tip", "cs_tips"),
                     ("flank", "cs_flanks"), ("convex", "cs_flanks"), ("concave", "cs_flanks"),
                     ("line", "cs_flanks")):
        if key in s:
            return grp
    raise ValueError(f"CS piece label {label!r} names none of tip, bottom, fillet, flank")


def classify(pieces, fillet: float | None) -> list[str]:
    """Physical group of each piece of one tooth-space chain (see the module docstring)."""
    ds = 0.05 * max(p.length for p in pieces)
    radii = np.concatenate([np.hypot(*np.asarray(sample_chain((p,), ds)).T) for p in pieces])
    r_mid = 0.5 * (radii.min() + radii.max())
    groups = []
    for p in pieces:
        if isinstance(p, Arc) and math.hypot(*p.center) < 1e-9 * p.radius:
            groups.append("cs_tips" if p.radius < r_mid else "cs_bottoms")
        else:
            groups.append(None)
    for i, p in enumerate(pieces):
        if groups[i] is not None:
            continue
        nb = [groups[j] for j in (i - 1, i + 1) if 0 <= j < len(pieces)]
        is_fillet = (isinstance(p, Arc) and fillet is not None
                     and abs(p.radius - fillet) <= 1e-6 * fillet
                     and any(g in ("cs_tips", "cs_bottoms") for g in nb))
        groups[i] = "cs_fillets" if is_fillet else "cs_flanks"
    return groups


@dataclass(frozen=True)
class CSRing:
    """The CS ring: zc tooth spaces (global frame = S2 at φ2 = 0, mm) and the outer circle."""

    zc: int
    pieces: tuple          # one pitch, S2
    groups: tuple          # physical group per piece
    outer_radius: float
    names: tuple = ()      # a name per piece (the tooth space's, or piece<i>)
    module: float = 0.3175  # the gear's module m (mm): the checks' sampling follows it

    @classmethod
    def from_tooth_space(cls, tooth_space, case: Case, source: str = "") -> "CSRing":
        """Check a tooth-space chain (object with ``.pieces`` or a sequence) and build the ring."""
        pieces = tuple(getattr(tooth_space, "pieces", tooth_space))
        if callable(pieces):  # tolerate a method
            pieces = tuple(pieces())
        labels = (getattr(tooth_space, "names", None) or getattr(tooth_space, "labels", None)
                  or getattr(tooth_space, "kinds", None))
        zc = case.gear.zc
        if not pieces:
            raise ValueError("CS tooth space has no pieces")
        shortest = MIN_PIECE_M * case.gear.m
        for i, p in enumerate(pieces):
            if not isinstance(p, (Line, Arc)):
                raise ValueError(f"CS tooth-space piece {i} is {type(p).__name__}, not Line/Arc")
            if p.length < shortest:
                name = f" ({labels[i]})" if labels and i < len(labels) else ""
                raise ValueError(f"CS tooth-space piece {i}{name} is {p.length:.3e} mm long, shorter than "
                                 f"{MIN_PIECE_M:g}·m = {shortest:.3e} mm (conjugate.profile.toothspace.MIN_PIECE_M): gmsh "
                                 "would mesh it with degenerate triangles; rerun the profile stage, which never "
                                 "builds such a piece")
            if isinstance(p, Arc) and abs(p.theta1 - p.theta0) >= math.pi:
                raise ValueError(f"CS tooth-space piece {i}: arcs must turn less than 180°")
        a0, a1 = float(polar_angle(start(pieces[0]))), float(polar_angle(end(pieces[-1])))
        if a0 > a1:  # given in the other sense: reverse the chain
            from conjugate.geometry.plane import reversed_piece
            pieces = tuple(reversed_piece(p) for p in pieces[::-1])
            labels = tuple(labels[::-1]) if labels else None
            a0, a1 = a1, a0
        half = math.pi / zc
        if abs(a0 + half) > 1e-9 or abs(a1 - half) > 1e-9:
            raise ValueError(f"CS tooth space must run from polar angle −π/zc to +π/zc "
                             f"(±{math.degrees(half):.6f}°), got {math.degrees(a0):.6f}° to "
                             f"{math.degrees(a1):.6f}°")
        for i in range(len(pieces) - 1):
            gap = float(np.linalg.norm(end(pieces[i]) - start(pieces[i + 1])))
            if gap > 1e-8:
                raise ValueError(f"CS tooth space: piece {i} and {i + 1} do not meet (gap {gap:.3e} mm)")
        for i in range(len(pieces)):
            turn = _turn(pieces[i], pieces[(i + 1) % len(pieces)])
            if turn > MAX_CORNER:
                raise ValueError(f"CS tooth space: the chain turns by {math.degrees(turn):.1f}° between piece {i} "
                                 f"and {(i + 1) % len(pieces)} (a cusp or fold-back; at most "
                                 f"{math.degrees(MAX_CORNER):.0f}° accepted, the fitted chain is G1)")
        close = float(np.linalg.norm(rot(2 * half, start(pieces[0])) - end(pieces[-1])))
        if close > 1e-8:
            raise ValueError(f"CS tooth space does not close the ring: its end is {close:.3e} mm "
                             "from the next pitch's start")
        if labels:
            if len(labels) != len(pieces):
                raise ValueError("CS tooth space: one label per piece needed")
            groups = tuple(_group_of_label(str(lb)) for lb in labels)
        else:
            groups = tuple(classify(pieces, case.cs_profile.fillet))
        if "cs_tips" not in groups:
            # fully rounded CS tip (no tip-circle piece): the tip fillets at both chain ends are the tips
            groups = list(groups)
            for i in (0, len(groups) - 1):
                if groups[i] == "cs_fillets":
                    groups[i] = "cs_tips"
            groups = tuple(groups)
        names = tuple(str(x) for x in labels) if labels else tuple(f"piece{i}" for i in range(len(pieces)))
        ring = cls(zc=zc, pieces=pieces, groups=groups, outer_radius=outer_radius(case), names=names,
                   module=case.gear.m)
        ring.check(case, source)
        return ring

    # ------------------------------------------------------------ checks
    def _ds(self) -> float:
        """Sampling step of the checks (mm): 2 µm at ``sizes.CALIBRATION_MODULE`` (dca160), in proportion
        to the module (the chain's length scales with it)."""
        from .sizes import CALIBRATION_MODULE

        return 0.002 * self.module / CALIBRATION_MODULE

    def radii(self) -> tuple[float, float]:
        pts = sample_chain(self.pieces, self._ds())
        r = np.hypot(pts[:, 0], pts[:, 1])
        return float(r.min()), float(r.max())

    def check(self, case: Case, source: str = "") -> None:
        """Outer radius beyond the teeth; the replicated outline simple (no self-intersection)."""
        import shapely

        r_in, r_out = self.radii()
        need = r_out + 4 * case.gear.t
        if self.outer_radius < need:
            raise CaseError("mesh.cs_outer_radius", self.outer_radius, "must exceed the CS tooth-space "
                            f"bottom radius {r_out:.4f} mm by at least 4·t: use >= {math.ceil(need * 1e4) / 1e4:.4f} "
                            f"mm (the radius that follows this gear is {default_outer_radius(case):.4f} mm: "
                            f"1.25·r_p or the bottom + 4·t)", source)
        pitch = sample_chain(self.pieces, self._ds())[:-1]
        ring = np.concatenate([rot(2 * math.pi * k / self.zc, pitch) for k in range(self.zc)])
        if not shapely.LinearRing(ring).is_simple:
            raise ValueError("the CS tooth spaces overlap or the tooth-space chain crosses itself "
                             "(replicated outline is not simple)")
        if "cs_flanks" not in self.groups:
            raise ValueError("CS tooth space has no flank pieces")

    @cached_property
    def mirror_symmetric(self) -> bool:
        """Whether the tooth-space chain is its own mirror image about its axis (x → −x, within
        SYMMETRY_TOL_M·m): then the ring is symmetric about every half-pitch line, which
        :func:`meshing.interference.cs_depth` uses to measure against one pitch instead of three."""
        pts = sample_chain(self.pieces, self._ds())
        return bool(distance_to_chain(self.pieces, pts * np.array([-1.0, 1.0])).max()
                    <= SYMMETRY_TOL_M * self.module)

    # ------------------------------------------------------------ replication
    def ring(self) -> list[Labelled]:
        """All zc tooth spaces as one closed chain, in increasing polar angle."""
        out = []
        for k in range(self.zc):
            th = 2 * math.pi * k / self.zc
            out += [Labelled(rotate_piece(p, th), g, nm, k)
                    for p, g, nm in zip(self.pieces, self.groups, self.names)]
        return out

    def area(self) -> float:
        """Exact CS area (mm²): outer disc minus the toothed inner outline (Green's theorem)."""
        inner = abs(signed_area([lp.piece for lp in self.ring()]))
        return math.pi * self.outer_radius**2 - inner
