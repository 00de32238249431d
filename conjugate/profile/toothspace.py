"""The complete CS tooth space as an exact chain of lines and arcs (frame S2, mm, rad).

One CS pitch, from S2 angle −π/zc to +π/zc (S2 angles from +Y2 towards +X2):
tip circle (left CS tooth, from its middle) → tip fillet → left flank (convex arc, line,
concave arc) → bottom fillet → tooth-space bottom circle → bottom fillet → right flank
(concave arc, line, convex arc) → tip fillet → tip circle to the middle of the right CS tooth.
The flanks come from :class:`conjugate.profile.arcfit.FlankFit`; the bottom and tip circles give the
radial clearance ``c_tip`` to the FS tip and root at the major axis:

    R_bottom = a + y_tip + c_tip,   R_tip = a + y_root + c_tip

(a: semi-major axis of the neutral curve; y_tip, y_root: FS tip / root heights in S1). The
fillets (radius ``fillet``) are tangent to their two neighbours, so the chain is exactly G1:
the bottom fillet's centre lies in the tooth space (|F| = R_bottom − f, |F − Cc| = ρc − f),
the tip fillet's centre in the CS material (|F| = R_tip + f, |F − Cv| = ρv − f).
Walking the chain in its order, the tooth space (free side) is on the right.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from conjugate.geometry.curves import Arc, Line, Piece
from conjugate.geometry.plane import fillet_between, reversed_piece, short_arc, tangent_at
from conjugate.profile.arcfit import FlankFit

PIECE_NAMES_RIGHT = ("bottom_fillet", "concave", "line", "convex", "tip_fillet", "tip")


def _ang(v) -> float:
    return math.atan2(v[1], v[0])


def _fillet(C_flank, rho, R, f, inside_space: bool, near) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fillet of radius f tangent to the flank circle (C_flank, rho) and the circle (O, R).

    inside_space: True for the bottom fillet (centre in the tooth space, internally tangent to
    both circles), False for the tip fillet (centre in the material: internally tangent to the
    convex flank circle, externally to the tip circle). Returns (centre, point on the flank
    circle, point on the (O, R) circle); of the two solutions the one whose centre lies nearest
    ``near`` (a point on the flank circle) is taken. ValueError if there is none.
    """
    sol = fillet_between((0.0, 0.0), R, -1 if inside_space else 1, C_flank, rho, -1, f, near)
    if sol is None:
        raise ValueError("no fillet circle of this radius")
    centre, on_circle, _ = sol
    u = (centre - C_flank) / np.linalg.norm(centre - C_flank)   # (in this order: the fits' bits do not move)
    return centre, C_flank + rho * u, on_circle


MIN_PIECE_M = 1e-3   # shortest CS tooth-space piece, in modules: a shorter one is never built (a mesher cannot
                     # take it: gmsh's geometric tolerance is ~1e-8 of the model, 0.2–2 nm on catalogue gears)
TIP_MIDDLE_TOL_RAD = 1e-12  # S2 angle by which a fully rounded tip's fillet may end short of the tooth middle: its end
                     # is recomputed here from the tip circle that tip_construction bisected until the fillet ends
                     # past the middle, so it lands on it to round-off (measured −1.4e-14 … +8.7e-13 rad on dca160
                     # and the gallery); an angle, so it scales with no gear (1e-12·r_tip as a length, ≤ 4e-11 mm
                     # for the gallery, 1e-7 of the shortest piece MIN_PIECE_M·m)
TIP_RULES = {
    "c_tip": "tip circle at clearance c_tip, filleted to the convex arc",
    "raised": "tip circle raised above the smallest fitting one until the tip fillet and tip arc are at least "
              "the shortest piece",
    "fully_rounded": "fully rounded CS tip (the two tip fillets meet on the tooth middle)",
    "tangent": "tip circle tangent to the convex arc at its innermost point (the convex circle stays outside the "
               "c_tip circle; no tip fillet)",
}


def _tip_end_margin(fit: FlankFit, zc: int, R: float, f: float) -> float:
    """S2-angle margin (rad) between the tip fillet's end on the tip circle R and the tooth middle."""
    try:
        centre, _, on_circle = _fillet(fit.Cv, fit.rho_v, R, f, False, fit.V)
    except ValueError:
        return -np.inf
    if (_ang(centre - fit.Cv) - _ang(fit.V - fit.Cv)) % (2 * math.pi) >= math.pi:
        return -np.inf          # it would touch the convex circle before V, off the arc
    return _ang(on_circle) - (math.pi / 2 - math.pi / zc)


def _tip_fillets(fit: FlankFit, zc: int, R: np.ndarray, f: float) -> tuple[np.ndarray, np.ndarray]:
    """For an array of tip-circle radii R (mm), in one vectorised pass: the S2-angle margin (rad)
    between the tip fillet's end on the circle R and the tooth middle (:func:`_tip_end_margin`) and
    the fillet's arc length (mm); the tip fillet circle (radius f, externally tangent to the circle R,
    internally to the convex arc) by the two-circle intersection of its centre; margin −inf and
    length 0 where there is none."""
    Cv = fit.Cv
    R = np.asarray(R, float)
    r1, r2 = R + f, fit.rho_v - f
    d = float(np.hypot(*Cv))
    e = Cv / d
    a = (r1**2 - r2**2 + d**2) / (2 * d)
    h2 = r1**2 - a**2
    ok = (d <= r1 + r2) & (d >= np.abs(r1 - r2)) & (h2 >= 0) & (r2 > 0)
    h = np.sqrt(np.maximum(h2, 0.0))
    perp = np.array([-e[1], e[0]])
    m = a[:, None] * e[None, :]
    c1, c2 = m + h[:, None] * perp, m - h[:, None] * perp
    a_near = math.atan2(fit.V[1] - Cv[1], fit.V[0] - Cv[0])

    def dist(c):
        ang = np.arctan2(c[:, 1] - Cv[1], c[:, 0] - Cv[0])
        return np.abs((ang - a_near + np.pi) % (2 * np.pi) - np.pi)

    best = np.where((dist(c1) <= dist(c2))[:, None], c1, c2)
    on = R[:, None] * best / np.linalg.norm(best, axis=1)[:, None]
    marg = np.arctan2(on[:, 1], on[:, 0]) - (math.pi / 2 - math.pi / zc)
    # the fillet must touch the convex arc beyond V, where the chain runs on from V (angle about Cv grows
    # along the flank direction d: V − Cv = ρv·n and d is n turned by +90°)
    a_t = np.arctan2(best[:, 1] - Cv[1], best[:, 0] - Cv[0])
    ok = ok & ((a_t - a_near) % (2 * np.pi) < np.pi)
    u_flank = (best - Cv) / np.linalg.norm(best - Cv, axis=1)[:, None]     # towards the fillet centre
    u_circle = -best / np.linalg.norm(best, axis=1)[:, None]               # from the centre to the circle
    turn = np.arccos(np.clip(np.sum(u_flank * u_circle, axis=1), -1.0, 1.0))
    return np.where(ok, marg, -np.inf), np.where(ok, f * turn, 0.0)


def _tip_end_margins(fit: FlankFit, zc: int, R: np.ndarray, f: float) -> np.ndarray:
    """:func:`_tip_end_margin` for an array of tip-circle radii R (mm) in one vectorised pass."""
    return _tip_fillets(fit, zc, R, f)[0]


def innermost_point(fit: FlankFit) -> np.ndarray:
    """The convex circle's point nearest the gear centre (S2, mm): where a tip circle is tangent to it."""
    Cv = fit.Cv
    return Cv * (1.0 - fit.rho_v / float(np.hypot(*Cv)))


def tip_construction(fit: FlankFit, zc: int, r_nominal: float, f: float, min_piece: float = 0.0) -> tuple[str, float]:
    """How the CS tooth ends at its tip: (rule, tip-circle radius R in mm); rules :data:`TIP_RULES`.

    In order: ``c_tip`` — the nominal circle (clearance c_tip) if the convex arc, filleted to it,
    ends inside the tooth, leaving a tip arc; ``tangent`` — if the convex circle stays outside the
    nominal circle and its innermost point lies inside the tooth, the tip circle through that point
    (tangent to the arc: G1 without a fillet); ``fully_rounded`` — the smallest larger radius at which
    the tip fillet still ends inside the tooth (the fillets of the two flanks meet on the middle).
    Every piece is at least ``min_piece`` long (mm): when the rule's fillet or tip arc would be shorter,
    the radius is ``raised`` to the smallest one at which both are at least that (scan, bisection to
    1e-12 mm). ValueError when no radius works (the message names the geometric cause).
    """
    th_mid = math.pi / 2 - math.pi / zc

    def pieces_ok(R: np.ndarray) -> np.ndarray:
        marg, flen = _tip_fillets(fit, zc, R, f)
        return (marg > 0) & (marg * R >= min_piece) & (flen >= min_piece)

    def smallest(pred, lo: float) -> float:
        """Smallest R > lo with pred(R), pred monotone over the scan (2ρv beyond lo)."""
        grid = lo + np.linspace(0.0, 2 * fit.rho_v, 4001)[1:]
        ok = np.nonzero(pred(grid))[0]
        if len(ok) == 0:
            raise ValueError("no CS tip circle fits: the convex arc never ends inside the CS tooth")
        i = ok[0]
        a, b = (grid[i - 1] if i else lo), grid[i]
        for _ in range(200):
            mid = 0.5 * (a + b)
            a, b = (a, mid) if pred(np.array([mid]))[0] else (mid, b)
            if b - a < 1e-12:
                break
        return float(b)

    marg0 = _tip_end_margin(fit, zc, r_nominal, f)
    if marg0 > 0:
        if pieces_ok(np.array([r_nominal]))[0]:
            return "c_tip", r_nominal
        return "raised", smallest(pieces_ok, r_nominal)
    r_in = float(np.hypot(*fit.Cv)) - fit.rho_v
    p_in = innermost_point(fit)
    beyond_v = (_ang(p_in - fit.Cv) - _ang(fit.V - fit.Cv)) % (2 * math.pi) < math.pi
    if r_in >= r_nominal and beyond_v and (_ang(p_in) - th_mid) * r_in >= max(min_piece, 1e-9):
        return "tangent", r_in
    lo = max(r_nominal, r_in)
    R = smallest(lambda R: _tip_fillets(fit, zc, R, f)[0] > 0, lo)
    if _tip_fillets(fit, zc, np.array([R]), f)[1][0] >= min_piece:
        return "fully_rounded", R
    return "raised", smallest(pieces_ok, R)


def _floor3(x: float) -> float:
    """x rounded down to 3 significant digits (a suggested limit must itself be accepted)."""
    if x <= 0:
        return 0.0
    e = math.floor(math.log10(x)) - 2
    return math.floor(x / 10**e) * 10**e


def _largest(works, hi: float, n: int = 40) -> float | None:
    """Largest v in (0, hi] with works(v), assuming works holds below some limit and fails above it:
    hi, then hi·2^(−j/2) down to hi/2²⁰ until one works, bisection (n steps) up to the first failing one,
    rounded down to 3 significant digits and checked; None if none of them works."""
    if works(hi):
        return hi
    bad, good = hi, None
    for j in range(1, 41):
        v = hi * 2.0 ** (-j / 2)
        if works(v):
            good = v
            break
        bad = v
    if good is None:
        return None
    for _ in range(n):
        mid = 0.5 * (good + bad)
        good, bad = (mid, bad) if works(mid) else (good, mid)
    v = _floor3(good)
    while v > 0 and not works(v):
        v = _floor3(v * (1 - 1e-3))
    return v


def refusal(case, fit: FlankFit, reason: str):
    """The :class:`casefile.CaseError` for a tooth space that cannot be built around ``fit``: which
    ``[cs_profile]`` key causes it and the value that would work, found by rebuilding with that key
    changed alone (in order: ``offset`` — the flank moved into the material, ``c_tip`` — tip and bottom
    circles that leave no tooth, ``fillet`` — a fillet that does not fit), or else the design itself
    (named by ``gear.w0_star``)."""
    from casefile import CaseError

    from conjugate.geometry.dca import DCAFlank

    cp, zc, mp = case.cs_profile, case.gear.zc, MIN_PIECE_M * case.gear.m
    fl = DCAFlank.from_case(case)
    a = case.neutral.major_radius
    where = f"CS tooth space ({reason})"

    def works(ft: FlankFit, c: float, f: float) -> bool:
        try:
            rule, r_tip = tip_construction(ft, zc, a + fl.y_root + c, f, mp)
            CSToothSpace(fit=ft, zc=zc, r_bottom=a + fl.y_tip + c, r_tip=r_tip, fillet=f, tip_rule=rule,
                         min_piece=mp)
            return True
        except ValueError:
            return False

    f, c, off = cp.fillet, cp.c_tip, cp.offset
    if off > 0:
        base = fit.offset(-off)
        if works(base, c, f):
            v = _largest(lambda d: works(base.offset(d), c, f), off)
            return CaseError("cs_profile.offset", off, f"moving the CS flank {off * 1e3:.3g} µm into the material "
                             f"leaves no CS tooth: {where}; the largest offset that does not is {(v or 0.0):.3g} mm")
    r_fit = min(fit.rho_c, fit.rho_v)
    if f < r_fit and not works(fit, c, f):
        v = _largest(lambda x: works(fit, x, f), c)
        if v is not None and v < c:
            return CaseError("cs_profile.c_tip", c, f"the tip and bottom circles at clearance c_tip (radii "
                             f"{a + fl.y_root + c:.4f} and {a + fl.y_tip + c:.4f} mm) leave no CS tooth around the "
                             f"fitted flank: {where}; use cs_profile.c_tip <= {v:.3g}")
    if not works(fit, c, f):
        v = _largest(lambda x: works(fit, c, x), min(f, r_fit * (1 - 1e-9)))
        if v is not None and v < f:
            return CaseError("cs_profile.fillet", f, f"the CS fillets of this radius do not fit the fitted flank "
                             f"(they must be smaller than its radii, concave {fit.rho_c:.4g} mm and convex "
                             f"{fit.rho_v:.4g} mm, and end inside the CS tooth): {where}; use "
                             f"cs_profile.fillet <= {v:.3g}")
    return CaseError("gear.w0_star", case.gear.w0_star, f"no CS tooth can be built around the fitted flank "
                     f"(concave {fit.rho_c:.4g} mm, line {fit.L * 1e3:.3g} µm, convex {fit.rho_v:.4g} mm) with any "
                     f"cs_profile.c_tip, fillet or offset: {where}; the conjugate zones of this gear leave no CS "
                     "tooth: change the deformation (gear.w0_star) or the FS tooth ([dca])")


@dataclass(frozen=True)
class CSToothSpace:
    """One CS tooth space (S2, mm): fitted flank, clearance circles and fillets.

    Attributes
    ----------
    fit : the right flank (concave–line–convex) in S2; the left flank is its mirror
    zc : CS teeth (the chain spans S2 angles −π/zc … +π/zc)
    r_bottom, r_tip : tooth-space bottom and CS tip circle radii (mm)
    fillet : fillet radius (mm)
    method, case_name : provenance labels
    tip_rule : how the tooth ends at its tip (:data:`TIP_RULES`, :func:`tip_construction`)
    min_piece : shortest piece (mm): a chain with a shorter one is refused (ValueError)
    pieces : the chain (built in ``__post_init__``), left tip middle → right tip middle
    names : a name for each piece
    """

    fit: FlankFit
    zc: int
    r_bottom: float
    r_tip: float
    fillet: float
    method: str = ""
    case_name: str = ""
    tip_rule: str = ""          # TIP_RULES key ("" read from an older file: a tip fillet, as "c_tip")
    min_piece: float = 0.0      # shortest piece accepted (mm), MIN_PIECE_M·m
    pieces: tuple[Piece, ...] = field(default=(), compare=False)
    names: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self):
        pieces, names = self._build()
        object.__setattr__(self, "pieces", pieces)
        object.__setattr__(self, "names", names)

    # ------------------------------------------------------------ construction
    @classmethod
    def from_case(cls, case, fit: FlankFit, method: str = "") -> "CSToothSpace":
        """The tooth space of a case around a fitted flank; a construction that fails raises
        :class:`casefile.CaseError` naming the ``[cs_profile]`` key to change (:func:`refusal`)."""
        from conjugate.geometry.dca import DCAFlank

        fl = DCAFlank.from_case(case)
        c, f, zc = case.cs_profile.c_tip, case.cs_profile.fillet, case.gear.zc
        a = case.neutral.major_radius           # the cam's major radius (= case.a for ellipse, four_arc)
        mp = MIN_PIECE_M * case.gear.m
        try:
            rule, r_tip = tip_construction(fit, zc, a + fl.y_root + c, f, mp)
            return cls(fit=fit, zc=zc, r_bottom=a + fl.y_tip + c, r_tip=r_tip, fillet=f, method=method,
                       case_name=case.name, tip_rule=rule, min_piece=mp)
        except ValueError as exc:
            raise refusal(case, fit, str(exc)) from None

    def _build(self) -> tuple[tuple[Piece, ...], tuple[str, ...]]:
        ft, f = self.fit, self.fillet
        if not (ft.rho_c > f and ft.rho_v > f):
            raise ValueError(f"fillet radius {f} mm must be smaller than both fitted radii "
                             f"(concave {ft.rho_c:.4f}, convex {ft.rho_v:.4f} mm)")
        T, V, Cc, Cv = ft.T, ft.V, ft.Cc, ft.Cv
        try:
            Fb, kb_fl, kb_c = _fillet(Cc, ft.rho_c, self.r_bottom, f, True, T)
        except ValueError:
            raise ValueError(f"the concave arc (centre {Cc}, radius {ft.rho_c:.4f}) cannot be filleted to the "
                             f"bottom circle R = {self.r_bottom:.4f} mm") from None
        if self.tip_rule == "tangent":   # the tip circle touches the convex arc: no fillet
            Ft = kt_fl = kt_c = innermost_point(ft)
        else:
            try:
                Ft, kt_fl, kt_c = _fillet(Cv, ft.rho_v, self.r_tip, f, False, V)
            except ValueError:
                raise ValueError(f"the convex arc (centre {Cv}, radius {ft.rho_v:.4f}) cannot be filleted to the "
                                 f"tip circle R = {self.r_tip:.4f} mm") from None
        th_b = _ang(kb_c)
        th_t = _ang(kt_c)
        th_mid = math.pi / 2 - math.pi / self.zc
        if not th_t >= th_mid - TIP_MIDDLE_TOL_RAD:    # a fully rounded tip ends on the middle, to round-off
            raise ValueError(f"the CS tooth is too thin: the tip fillet ends at S2 angle "
                             f"{math.degrees(math.pi / 2 - th_t):.4f}° beyond the tooth middle "
                             f"{180 / self.zc:.4f}°")
        if not th_b < math.pi / 2:
            raise ValueError("the bottom fillet crosses the tooth-space axis Y2")
        right: list[Piece] = [short_arc(Fb, f, kb_c, kb_fl), short_arc(Cc, ft.rho_c, kb_fl, T)]
        names = ["bottom_fillet", "concave"]
        if ft.L > 0:
            right.append(Line((float(T[0]), float(T[1])), (float(V[0]), float(V[1]))))
            names.append("line")
        right.append(short_arc(Cv, ft.rho_v, V, kt_fl))
        names.append("convex")
        if self.tip_rule != "tangent":
            right.append(short_arc(Ft, f, kt_fl, kt_c))
            names.append("tip_fillet")
        if (th_t - th_mid) * self.r_tip > 1e-9:   # else: fully rounded tip, the fillet ends on the middle
            right.append(Arc((0.0, 0.0), self.r_tip, th_t, th_mid))
            names.append("tip")
        left = [reversed_piece(p.mirrored()) for p in reversed(right)]
        bottom = Arc((0.0, 0.0), self.r_bottom, math.pi - th_b, th_b)
        pieces = tuple(left) + (bottom,) + tuple(right)
        all_names = tuple("left_" + n for n in reversed(names)) + ("bottom",) + tuple("right_" + n for n in names)
        short = [(n, p.length) for p, n in zip(pieces, all_names) if p.length < self.min_piece]
        if short:
            raise ValueError(f"the CS tooth space would have a piece shorter than {self.min_piece:.3g} mm "
                             f"(MIN_PIECE_M = {MIN_PIECE_M:g} modules): "
                             + ", ".join(f"{n} {ln:.3g} mm" for n, ln in short))
        return pieces, all_names

    # ------------------------------------------------------------ queries
    def g1_defect(self) -> tuple[float, float]:
        """Largest gap (mm) and tangent-angle jump (rad) between consecutive pieces."""
        gaps, kinks = [], []
        for a, b in zip(self.pieces[:-1], self.pieces[1:]):
            gaps.append(float(np.hypot(*np.subtract(a.p1, b.p0))))
            ta, tb = tangent_at(a, 1), tangent_at(b, 0)
            kinks.append(abs(math.atan2(ta[0] * tb[1] - ta[1] * tb[0], ta @ tb)))
        return max(gaps), max(kinks)

    def sample(self, ds: float = 0.0005) -> dict[str, np.ndarray]:
        """Dense samples: arc length s (mm), x2, y2 (mm), piece index; spacing ≤ ds."""
        out_s, out_p, out_i = [], [], []
        s0 = 0.0
        for k, pc in enumerate(self.pieces):
            n = max(2, int(math.ceil(pc.length / ds)) + 1)
            s = np.linspace(0.0, pc.length, n)
            if k:
                s = s[1:]
            out_s.append(s0 + s)
            out_p.append(pc.point(s))
            out_i.append(np.full(len(s), k))
            s0 += pc.length
        xy = np.concatenate(out_p)
        return {"s": np.concatenate(out_s), "x2": xy[:, 0], "y2": xy[:, 1], "piece": np.concatenate(out_i)}

    # ------------------------------------------------------------ JSON
    def to_json(self) -> dict:
        """Parameters and the explicit pieces (the ``tooth_space`` block of cs_profile.json)."""
        def pc(p, name):
            if isinstance(p, Line):
                return {"name": name, "type": "line", "p0": list(p.p0), "p1": list(p.p1)}
            return {"name": name, "type": "arc", "center": list(p.center), "radius": p.radius,
                    "theta0": p.theta0, "theta1": p.theta1}
        return {
            "method": self.method, "case_name": self.case_name, "zc": self.zc,
            "r_bottom_mm": self.r_bottom, "r_tip_mm": self.r_tip, "fillet_mm": self.fillet,
            "tip_rule": self.tip_rule, "min_piece_mm": self.min_piece,
            "flank": {"xT": self.fit.xT, "yT": self.fit.yT, "alpha_rad": self.fit.alpha, "L_mm": self.fit.L,
                      "rho_concave_mm": self.fit.rho_c, "rho_convex_mm": self.fit.rho_v},
            "pieces": [pc(p, n) for p, n in zip(self.pieces, self.names)],
        }

    @classmethod
    def from_dict(cls, d: dict) -> "CSToothSpace":
        fl = d["flank"]
        ts = cls(fit=FlankFit(fl["xT"], fl["yT"], fl["alpha_rad"], fl["L_mm"], fl["rho_concave_mm"],
                              fl["rho_convex_mm"]),
                 zc=int(d["zc"]), r_bottom=d["r_bottom_mm"], r_tip=d["r_tip_mm"], fillet=d["fillet_mm"],
                 method=d.get("method", ""), case_name=d.get("case_name", ""), tip_rule=d.get("tip_rule", ""),
                 min_piece=float(d.get("min_piece_mm", 0.0)))
        stored = d.get("pieces")
        if stored is not None:  # the rebuilt chain must be the stored one
            mine = ts.to_json()["pieces"]
            def flat(pc):
                return np.hstack([np.ravel(v) for k, v in sorted(pc.items()) if k not in ("name", "type")])
            if len(mine) != len(stored) or any(
                    a["type"] != b["type"] or not np.allclose(flat(a), flat(b), rtol=0, atol=1e-12)
                    for a, b in zip(mine, stored)):
                raise ValueError("stored tooth-space pieces do not match the ones rebuilt from its parameters")
        return ts

    @classmethod
    def from_json(cls, path: str | Path) -> "CSToothSpace":
        """Read results/<case>/<method>/cs_profile.json (its ``tooth_space`` block)."""
        d = json.loads(Path(path).read_text())
        return cls.from_dict(d["tooth_space"] if "tooth_space" in d else d)
