"""Element sizes of a mesh level, and the case keys that override them (mm).

A level fixes a target size on the engaged flanks, a number of elements along each engaged
root fillet, sizes for the other teeth, the FS rim, the CS far field and the cam, and the
largest chord sagitta accepted on the engaged flank arcs and on the large circles (tip,
root, bottom, CS outer, cam contour): an arc of radius ρ gets at most h = √(8·ρ·sag), so a
linear boundary edge deviates from the exact arc by ≤ sag. On the engaged flanks this keeps
the contact surfaces within a fraction of the sub-micrometre backlash the FEA resolves; on
the large circles it keeps the meshed areas exact (see ``curve_size``). A level's lengths follow the
module (``CALIBRATION_MODULE``). Explicit ``[mesh]`` keys (non-zero, mm) replace the level's values;
``h_rim`` is always capped at t/4 (at least 4 elements through the rim).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from casefile import Case

# per level: h_flank (mm), fillet elements, h_tooth (mm), rim divisions, h_cs_max, h_cam (mm), sag (µm),
# h_patch (mm, inside the tip-contact patches of meshing.patches), h_tip (mm, on the surface of the
# resolved tip-contact cores of meshing.patches, ≈ b/10 of dca160's tip contacts; 0: none — coarse
# leaves the tip contacts unresolved, fem/tips.py lists them), h_flank_core (mm, on the surface of the
# resolved flank-contact cores: at 1 µm the lightest flank contacts counted as loaded, ~1 N with
# b ≈ 2–3 µm, and those up to 16 N span 4–9 facets, the 37–91 N ones 12–99 on dca160; fine halves it).
# fillet_div 12 / 18 (≈ 1.35 / 0.9 µm on dca160's 16 µm fillet): the peak root stress sits low in the
# fillet beside the 5.9 µm root land; a sweep of mesh.h_fillet at default converged from 2.7 µm down
# (1.35 vs 0.9 µm: ≤ 0.46 % over the loaded teeth), while 3–4 elements (5.4 / 4.05 µm) scattered ±3 %.
LEVELS = {
    "coarse": dict(h_flank=0.05, fillet_div=1, h_tooth=0.10, rim_div=4, h_cs_max=1.2, h_cam=1.5, sag_um=0.5,
                   h_patch=0.012, h_tip=0.0, h_flank_core=0.0),
    "default": dict(h_flank=0.025, fillet_div=12, h_tooth=0.06, rim_div=5, h_cs_max=0.8, h_cam=1.0,
                    sag_um=0.1, h_patch=0.006, h_tip=0.0002, h_flank_core=0.001),
    "fine": dict(h_flank=0.012, fillet_div=18, h_tooth=0.04, rim_div=7, h_cs_max=0.5, h_cam=0.8, sag_um=0.03,
                 h_patch=0.003, h_tip=0.0001, h_flank_core=0.0005),
}
LENGTH_KEYS = ("h_flank", "h_tooth", "h_cs_max", "h_cam", "sag_um", "h_patch", "h_tip", "h_flank_core")
# The lengths above (mm, sag_um in µm) were calibrated on dca160, whose module is CALIBRATION_MODULE; a gear
# of module m gets them times m/CALIBRATION_MODULE (the counts fillet_div and rim_div are kept), so a gear
# scaled by k in every length gets the same mesh scaled by k, and dca160 its validated sizes exactly.
CALIBRATION_MODULE = 0.3175
FAR_SAG = 4.0     # sagitta factor on the flanks outside the engagement sectors
GROWTH = 0.5      # size increase per unit distance away from a refined curve (mm/mm)


@dataclass(frozen=True)
class MeshSizes:
    """Resolved sizes (mm) of one mesh; ``sag`` in mm."""

    level: str
    h_flank: float
    h_fillet: float
    h_tooth: float
    h_rim: float
    h_cs_max: float
    h_cam: float
    sag: float
    h_patch: float = 0.0
    h_tip: float = 0.0
    h_flank_core: float = 0.0
    growth: float = GROWTH

    def arc_size(self, radius: float, h: float) -> float:
        """The smaller of h and the sagitta-limited size √(8·ρ·sag) of an arc of that radius."""
        return min(h, math.sqrt(8.0 * radius * self.sag))

    def to_dict(self) -> dict:
        return asdict(self)


def sizes_for(case: Case, fillet_length: float, level: str | None = None) -> MeshSizes:
    """Sizes of ``level`` (default: the case's ``mesh.level``), its lengths times m/CALIBRATION_MODULE,
    with the case's explicit overrides.

    ``fillet_length`` (mm) is the arc length of one FS root fillet: the fillet gets
    ``fillet_div`` elements along it unless ``mesh.h_fillet`` says otherwise.
    """
    mk = case.mesh
    scale = case.gear.m / CALIBRATION_MODULE
    lv = {k: v * scale if k in LENGTH_KEYS else v for k, v in LEVELS[level or mk.level].items()}
    t = case.gear.t
    pick = lambda key, val: getattr(mk, key) if getattr(mk, key) > 0 else val  # noqa: E731
    h_flank = pick("h_flank", lv["h_flank"])
    h_fillet = pick("h_fillet", min(h_flank, fillet_length / lv["fillet_div"]))
    h_rim = min(pick("h_rim", t / lv["rim_div"]), t / 4.0)
    h_tooth = min(pick("h_tooth", lv["h_tooth"]), h_rim)
    return MeshSizes(level=level or mk.level, h_flank=h_flank, h_fillet=h_fillet, h_tooth=h_tooth,
                     h_rim=h_rim, h_cs_max=pick("h_cs_max", lv["h_cs_max"]), h_cam=pick("h_cam", lv["h_cam"]),
                     sag=pick("sag_um", lv["sag_um"]) * 1e-3, h_patch=pick("h_patch", lv["h_patch"]),
                     h_tip=pick("h_tip", lv["h_tip"]), h_flank_core=pick("h_flank_core", lv["h_flank_core"]))


SAG_GROUPS = ("fs_tips", "fs_roots", "fs_bore", "cs_tips", "cs_bottoms", "cs_outer", "cam_contour")


def curve_size(group: str, radius: float | None, engaged: bool, sizes: MeshSizes, h_cap: float) -> float:
    """Target element size on one boundary curve (mm).

    Engaged flanks: h_flank, sagitta-limited on arcs (other flanks: h_tooth, limited by a
    FAR_SAG times looser sagitta); engaged fillets: h_fillet; other tooth
    curves: h_tooth; tip/root/bottom circles, bore, CS outer circle, cam: the body's cap,
    sagitta-limited. Never above the body's cap ``h_cap``.
    """
    if group.endswith("flanks"):
        h = sizes.h_flank if engaged else sizes.h_tooth
        if radius is not None:   # the other teeth: a 4× looser sagitta (meshed area, not contact)
            h = min(h, math.sqrt(8.0 * radius * sizes.sag * (1.0 if engaged else FAR_SAG)))
    elif group.endswith("fillets"):
        h = sizes.h_fillet if engaged else sizes.h_tooth
    elif group in SAG_GROUPS:
        h = h_cap if group in ("fs_bore", "cs_outer", "cam_contour") else sizes.h_tooth
        if radius is not None:
            h = sizes.arc_size(radius, h)
    else:
        raise ValueError(f"no size rule for curve group {group!r}")
    return min(h, h_cap)
