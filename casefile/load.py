"""Read a TOML case, check every key, resolve defaults, run the geometric checks."""
from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

from .budget import check_mesh_budget, check_torque
from .schema import (ADVANCED, ADVANCED_SECTION, OPTIONAL_SECTIONS, REQUIRED_SECTIONS, SECTIONS, TOP_LEVEL, Case,
                     CaseError, is_advanced)


def _typename(kind: type) -> str:
    return {float: "a number", int: "an integer", str: "a string", list: "a list"}[kind]


def _coerce(key: str, value: Any, kind: type, source: str) -> Any:
    """Check a raw TOML value against the field's kind (ints are accepted as floats)."""
    ok = (
        (kind is float and isinstance(value, (int, float)) and not isinstance(value, bool))
        or (kind is int and isinstance(value, int) and not isinstance(value, bool))
        or (kind is str and isinstance(value, str))
        or (kind is list and isinstance(value, list))
    )
    if not ok:
        raise CaseError(key, value, f"must be {_typename(kind)}, not {type(value).__name__}", source)
    if kind is float:
        value = float(value)
        if not math.isfinite(value):
            raise CaseError(key, value, "must be finite", source)
    if kind is list:
        value = tuple(value)
    return value


def _resolve_expr(key: str, expr: str, m: float, source: str) -> float:
    """Defaults like '0.3*m' are multiples of the module."""
    coef, _, var = expr.partition("*")
    if var != "m":
        raise CaseError(key, expr, "a string default must read '<number>*m'", source)
    return float(coef) * m


def _merge_advanced(name: str, cls: type, raw: Any, adv: Any, source: str) -> Any:
    """The section's keys from ``[name]`` and ``[advanced.name]`` in one table."""
    if not isinstance(raw, dict):
        raise CaseError(name, raw, "must be a table ([" + name + "])", source)
    if adv is None:
        return raw
    if not isinstance(adv, dict):
        raise CaseError(f"{ADVANCED_SECTION}.{name}", adv, f"must be a table ([{ADVANCED_SECTION}.{name}])", source)
    allowed = ADVANCED.get(name, ())
    for k in adv:
        if k not in allowed:
            user = k in {f.name for f in dataclasses.fields(cls)}
            raise CaseError(f"{ADVANCED_SECTION}.{name}.{k}", adv[k],
                            (f"is a designer's key: set it in [{name}]" if user else "unknown key")
                            + f"; allowed in [{ADVANCED_SECTION}.{name}]: {', '.join(allowed)}", source)
        if k in raw:
            raise CaseError(f"{name}.{k}", raw[k], f"is given twice, in [{name}] and in [{ADVANCED_SECTION}.{name}]",
                            source)
    return {**raw, **adv}


def _section(name: str, cls: type, raw: Any, m: float | None, source: str):
    if not isinstance(raw, dict):
        raise CaseError(name, raw, "must be a table ([" + name + "])", source)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for k in raw:
        if k not in fields:
            user = [f for f in fields if not is_advanced(name, f)]
            adv = ADVANCED.get(name, ())
            raise CaseError(f"{name}.{k}", raw[k], f"unknown key; allowed in [{name}]: {', '.join(user)}"
                            + (f"; in [{ADVANCED_SECTION}.{name}]: {', '.join(adv)}" if adv else ""), source)
    values = {}
    for fname, f in fields.items():
        key = f"{name}.{fname}"
        md = f.metadata
        if fname in raw:
            v = _coerce(key, raw[fname], md["kind"], source)
            # Strings given where numbers are expected are not allowed; "0.3*m" only as default.
        elif "default" in md:
            v = md["default"]
            if isinstance(v, str) and md["kind"] is float:
                v = _resolve_expr(key, v, m, source)
            elif isinstance(v, tuple) and md["kind"] is list:   # e.g. ("0.6*m", "1.1*m")
                v = tuple(_resolve_expr(key, x, m, source) if isinstance(x, str) and x.endswith("*m") else x
                          for x in v)
        else:
            raise CaseError(key, None, f"is required ({md['rule']})", source)
        if not md["check"](v):
            raise CaseError(key, list(v) if isinstance(v, tuple) else v, md["rule"], source)
        values[fname] = v
    return cls(**values)


def load_case_dict(raw: dict, source: str = "") -> Case:
    """Validate a parsed case dictionary and return the resolved :class:`Case`."""
    for k in raw:
        if k not in SECTIONS and k not in TOP_LEVEL and k != ADVANCED_SECTION:
            raise CaseError(k, raw[k], "unknown top-level key; allowed: "
                            + ", ".join((*TOP_LEVEL, *SECTIONS, ADVANCED_SECTION)), source)
    advanced = raw.get(ADVANCED_SECTION, {})
    if not isinstance(advanced, dict):
        raise CaseError(ADVANCED_SECTION, advanced, f"must be a table ([{ADVANCED_SECTION}])", source)
    for k in advanced:
        if k not in ADVANCED:
            raise CaseError(f"{ADVANCED_SECTION}.{k}", advanced[k], f"unknown section of [{ADVANCED_SECTION}]; "
                            f"allowed: {', '.join(ADVANCED)}", source)
    name = raw.get("name")
    if not isinstance(name, str) or not name or not name.replace("_", "").replace("-", "").isalnum():
        raise CaseError("name", name, "is required: a non-empty string of letters, digits, '-' or '_'",
                        source)
    desc = raw.get("description", "")
    if not isinstance(desc, str):
        raise CaseError("description", desc, "must be a string", source)
    for s in REQUIRED_SECTIONS:
        if s not in raw:
            raise CaseError(s, None, f"section [{s}] is required", source)
    gear = _section("gear", SECTIONS["gear"], raw["gear"], None, source)
    parts = {s: _section(s, cls, _merge_advanced(s, cls, raw.get(s, {}), advanced.get(s), source), gear.m, source)
             for s, cls in SECTIONS.items() if s != "gear" and (s in raw or s not in OPTIONAL_SECTIONS)}
    case = Case(name=name, description=desc, gear=gear, **parts)
    _check_cam_keys(raw.get("cam", {}), case.cam.shape, source)
    check_geometry(case, source)
    check_blank(case, source)
    check_cs_outer(case, source)
    check_mesh_budget(case, source)
    check_torque(case, source)
    object.__setattr__(case, "_raw", copy.deepcopy(raw))   # the file's own keys, for write.with_overrides
    return case


# keys of [cam] that only one shape reads: giving them with another shape is a mistake
_CAM_SHAPE_KEYS = {"join_deg": "four_arc", "fourier": "fourier"}


def _check_cam_keys(raw_cam: dict, shape: str, source: str) -> None:
    for k, owner in _CAM_SHAPE_KEYS.items():
        if k in raw_cam and shape != owner:
            raise CaseError(f"cam.{k}", raw_cam[k], f"is read only with cam.shape = '{owner}' "
                            f"(cam.shape is '{shape}')", source)


def load_case(path: str | Path) -> Case:
    """Load and validate a TOML case file."""
    path = Path(path)
    if not path.is_file():
        raise CaseError("case", str(path), "case file does not exist")
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise CaseError("case", str(path), f"is not valid TOML ({exc})") from exc
    return load_case_dict(raw, source=str(path))


def check_geometry(case: Case, source: str = "") -> None:
    """The physical and geometric rules of ``spec/dca_profile.md``."""
    from conjugate.dca import DCAFlank  # the tooth geometry (imports no casefile module)

    g = case.gear
    if g.zc <= g.zf:
        raise CaseError("gear.zc", g.zc, f"must be greater than gear.zf = {g.zf}", source)
    if (g.zc - g.zf) % 2:
        raise CaseError("gear.zc", g.zc,
                        f"zc − zf = {g.zc - g.zf} must be even (two-lobe elliptical cam)", source)
    if case.mesh.symmetry == "half" and g.zf % 2:
        raise CaseError("mesh.symmetry", "half", f"needs zf and zc even (a half ring of whole teeth turned "
                        f"by 180°); here zf = {g.zf}, zc = {g.zc}: use 'full'", source)
    if case.r_m <= g.t:
        raise CaseError("gear.t", g.t, f"neutral radius r_m = {case.r_m:.4g} mm must exceed t", source)
    if g.w0_star * g.m >= 0.2 * case.r_m:
        raise CaseError("gear.w0_star", g.w0_star,
                        "w0*·m must be below 0.2·r_m (the ellipse model is for small deformation)", source)
    bad = DCAFlank.from_case(case).violation()
    if bad:
        raise CaseError(*bad, source)
    check_cam(case, source)


def check_cam(case: Case, source: str = "") -> None:
    """The cam's rules (``docs/cams.md``): it exists (inextensibility solvable), is convex, has two
    lobes with its maxima on the major axis (ρ' < 0 on (0°, 90°)), and a flexspline rim of wall t can
    follow it: peak bending stress E_fs·t/2·max|κ − 1/r_m| ≤ cam.max_bending_ratio·fea.yield_fs."""
    cam = case.cam
    key = {"four_arc": "cam.join_deg", "fourier": "cam.fourier"}.get(cam.shape, "gear.w0_star")
    val = {"four_arc": cam.join_deg, "fourier": list(cam.fourier)}.get(cam.shape, case.gear.w0_star)
    try:
        curve = case.neutral
    except (ValueError, RuntimeError) as exc:
        raise CaseError(key, val, f"no inextensible {cam.shape} cam with these parameters ({exc})", source) from None
    kmin, _ = curve.curvature_range()
    if not kmin > 0:
        raise CaseError(key, val, f"the {cam.shape} neutral curve must be convex (its smallest curvature is "
                        f"{kmin:.4g} 1/mm)", source)
    slope = curve.max_radius_slope()
    if not slope < 0:
        raise CaseError(key, val, f"the {cam.shape} neutral curve must have two lobes with its maxima on the major "
                        f"axis: ρ(φ) decreasing on (0°, 90°) (max dρ/dφ there is {slope:.4g} mm/rad)", source)
    bend = curve.bending(case.gear.t, case.fea.E_fs)
    limit = cam.max_bending_ratio * case.fea.yield_fs
    if bend["stress_mpa"] > limit:
        raise CaseError(key, val, f"the rim cannot follow this cam: peak bending stress E_fs·t/2·|Δκ| = "
                        f"{bend['stress_mpa']:.1f} MPa (at φ = {bend['at_phi_deg']:.2f}°) exceeds "
                        f"cam.max_bending_ratio·fea.yield_fs = {limit:.1f} MPa", source)


def check_blank(case: Case, source: str = "") -> None:
    """The FS root fillet and tip round fit the tooth (the rules ``meshing.fs_geometry`` builds by).

    Root fillet: smaller than ρf, tangent to the concave arc between F and the root circle, and
    clear of the next tooth's fillet (root land > 0). Tip round (if > 0): smaller than ρa,
    tangent to the convex arc above A and to the tip circle, leaving a tip flat between the two.
    """
    from conjugate.manufacture import ToothBlank  # the tooth geometry (imports no casefile module)

    tb = ToothBlank.from_case(case)
    fl, rf, rt = tb.flank, case.dca.root_fillet, case.dca.tip_round
    if rf >= fl.rho_f:
        raise CaseError("dca.root_fillet", rf, "the root fillet must be smaller than the concave arc radius "
                        f"dca.rho_f = {fl.rho_f} mm", source)
    try:
        land = tb.root_land(rf)
    except ValueError:
        land = None
    if land is None or land <= 0:
        raise CaseError("dca.root_fillet", rf, "the root fillet does not fit between the concave arc, the root "
                        "circle and the next tooth's fillet; the largest that fits this tooth is "
                        f"{tb.max_fillet_axis():.4f} mm", source)
    if rt <= 0:
        return
    if rt >= fl.rho_a:
        raise CaseError("dca.tip_round", rt, "the tip round must be smaller than the convex arc radius "
                        f"dca.rho_a = {fl.rho_a} mm", source)
    try:
        *_, flat, above_a = tb.tip_round(rt)
    except ValueError:
        raise CaseError("dca.tip_round", rt, "no circle of this radius is tangent to both the convex arc and "
                        "the tip circle", source) from None
    if not above_a > 0:
        raise CaseError("dca.tip_round", rt, "the tip round does not fit on the convex arc: it must end above "
                        f"the tangent point A (it ends {-above_a * 1e3:.1f} µm of arc below A)", source)
    if not flat > 0:
        raise CaseError("dca.tip_round", rt, "the tip rounds of the two flanks overlap: the tip circle must keep "
                        f"a flat between them (tip thickness of the sharp tooth {tb.tip_thickness():.4f} mm)",
                        source)


def check_cs_outer(case: Case, source: str = "") -> None:
    """The CS outer circle lies at least 4·t beyond the tooth-space bottom circle a + y_tip + c_tip
    (the rule ``meshing.cs_geometry`` applies to the built ring)."""
    from conjugate.dca import DCAFlank  # the tooth geometry (imports no casefile module)

    r_bottom = case.neutral.major_radius + DCAFlank.from_case(case).y_tip + case.cs_profile.c_tip
    need = r_bottom + 4 * case.gear.t
    if case.mesh.cs_outer_radius < need:
        raise CaseError("mesh.cs_outer_radius", case.mesh.cs_outer_radius, "must exceed the CS tooth-space bottom "
                        f"radius {r_bottom:.4f} mm by at least 4·t (>= {need:.4f} mm)", source)
