"""Read a TOML case, check every key, resolve defaults, run the geometric checks.

Every refusal is a :class:`CaseError` that names the key, the value as the file wrote it (in the
file's unit: ``[dca] units = "module"`` gives the tooth's lengths as multiples of ``gear.m``), the
rule it breaks and what to change (``"; use <key> <op> <value>"`` where a bound can be computed).
A file that cannot be read as a case at all (missing, a directory, binary, empty, not TOML) is a
:class:`CaseFileError` naming the file.
"""
from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import re
import tomllib
from pathlib import Path
from typing import Any

from .budget import check_mesh_budget, check_stage_memory, check_torque
from .schema import (ADVANCED, ADVANCED_SECTION, AUTO, DCA_LENGTH_KEYS, DCA_UNITS, DCA_UNITS_RULE,
                     FILE_ONLY_KEYS, OPTIONAL_SECTIONS, REQUIRED_SECTIONS, SECTIONS, TOP_LEVEL, Case, CaseError, CaseFileError,
                     is_advanced)

#: a case file is a few kB of TOML; anything larger is the wrong file (read before any parsing)
MAX_CASE_BYTES = 1_000_000
_EXAMPLE = "cases/dca160.toml is one; docs/case_keys.md lists every key"


# ---------------------------------------------------------------------------- numbers in messages
def _round(x: float, up: bool) -> float:
    """``x`` to 4 significant digits, rounded away from the refused side (up: the next value above)."""
    if x == 0 or not math.isfinite(x):
        return x
    q = 10.0 ** (math.floor(math.log10(abs(x))) - 3)
    k = math.ceil(x / q) if up else math.floor(x / q)
    if up and k * q <= x:          # strictly on the accepted side, also for a strict rule
        k += 1
    if not up and k * q >= x:
        k -= 1
    return k * q


def _num(x: float) -> str:
    return f"{x:.6g}"


def _bound(x: float, up: bool) -> str:
    """A bound to suggest: 4 significant digits on the accepted side of ``x``."""
    return _num(_round(x, up))


def _len(case: Case, mm: float, up: bool | None = None) -> str:
    """A [dca]-type length for a message: in the file's unit first (module units: also in mm).
    ``up`` rounds a suggested bound to the accepted side (True: up, False: down)."""
    units = getattr(case, "_units", "mm")
    m = case.gear.m
    if units == "module":
        v = mm / m if up is None else _round(mm / m, up)
        return f"{_num(v)} (module units; {_num(v * m)} mm)"
    return f"{_num(mm if up is None else _round(mm, up))} mm"


# ---------------------------------------------------------------------------- the file
def read_case_file(path: str | Path) -> dict:
    """The parsed TOML of a case file; :class:`CaseFileError` if it is not a readable TOML text file."""
    path = Path(path)
    if not path.exists():
        raise CaseFileError(path, "does not exist", "give the path of a case file (TOML text; "
                            f"{_EXAMPLE}); `make case=NAME` reads cases/NAME.toml, `make case=PATH.toml` any file")
    if path.is_dir():
        inside = sorted(p.name for p in path.glob("*.toml"))
        raise CaseFileError(path, "is a directory, not a case file", "give the path of a .toml case file"
                            + (f" (this directory holds {', '.join(inside[:6])}{' …' if len(inside) > 6 else ''})"
                               if inside else ""))
    if not path.is_file():
        raise CaseFileError(path, "is not a regular file (a device, pipe or socket)",
                            f"give the path of a case file (TOML text; {_EXAMPLE})")
    try:
        size = path.stat().st_size
        if size > MAX_CASE_BYTES:
            raise CaseFileError(path, f"is {size / 1e6:.1f} MB, not a case file (a case is a few kB of TOML "
                                f"text, at most {MAX_CASE_BYTES // 1000} kB)", "check that this is the file meant")
        data = path.read_bytes()
    except OSError as exc:
        raise CaseFileError(path, f"cannot be read ({exc.strerror or exc})",
                            "check the path and the file's permissions") from None
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise CaseFileError(path, "is UTF-16 text", "save it as UTF-8 text (TOML files are UTF-8)")
    nul = data.find(b"\0")
    if nul >= 0:
        raise CaseFileError(path, f"is a binary file (a NUL byte at offset {nul}), not TOML text",
                            f"give the case file itself, a TOML text ({_EXAMPLE})")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise CaseFileError(path, f"is not UTF-8 text (byte 0x{data[exc.start]:02x} on line {line})",
                            "save it as UTF-8 text (TOML files are UTF-8)") from None
    if not text.strip():
        raise CaseFileError(path, "is empty", f"a case file needs at least name, [gear] and [dca] ({_EXAMPLE})")
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseFileError(path, f"is not valid TOML ({exc})", "fix the TOML syntax at that line "
                            "(strings in quotes, sections in [brackets], one key = value a line)") from None
    if not raw:
        raise CaseFileError(path, "holds no keys (only comments)",
                            f"a case file needs at least name, [gear] and [dca] ({_EXAMPLE})")
    return raw


def load_case(path: str | Path) -> Case:
    """Load and validate a TOML case file."""
    return load_case_dict(read_case_file(path), source=str(path))


def case_name(path: str | Path) -> str:
    """The ``name`` of a case file (its results go to ``results/<name>/``), checked as the loader
    checks it, without the rest of the case (``python -m casefile name``, the Makefile's)."""
    raw = read_case_file(path)
    _check_name(raw.get("name"), str(path))
    return raw["name"]


# ---------------------------------------------------------------------------- keys and values
def _typename(kind: type) -> str:
    return {float: "a number", int: "an integer", str: "a string", list: "a list"}[kind]


def _type_remedy(key: str, value: Any, kind: type) -> str:
    """What to write instead of a value of the wrong type."""
    name = key.rpartition(".")[2]
    if kind in (float, int) and isinstance(value, str):
        try:
            float(value)
            return f"write it without quotes ({name} = {value.strip()})"
        except ValueError:
            return f"write a number ({name} = 1.5, not a string)"
    if kind is int and isinstance(value, float) and not isinstance(value, bool) and value.is_integer():
        return f"write it without a decimal point ({name} = {int(value)})"
    if isinstance(value, bool):
        return f"write {_typename(kind)}, not true/false"
    example = {float: "1.5", int: "3", str: '"text"', list: "[1.0, 2.0]"}[kind]
    return f"write {_typename(kind)} ({name} = {example})"


def _coerce(key: str, value: Any, kind: type, source: str) -> Any:
    """Check a raw TOML value against the field's kind (ints are accepted as floats)."""
    ok = (
        (kind is float and isinstance(value, (int, float)) and not isinstance(value, bool))
        or (kind is int and isinstance(value, int) and not isinstance(value, bool))
        or (kind is str and isinstance(value, str))
        or (kind is list and isinstance(value, list))
    )
    if not ok:
        raise CaseError(key, value, f"must be {_typename(kind)}, not {type(value).__name__}; "
                        + _type_remedy(key, value, kind), source)
    if kind is float:
        value = float(value)
        if not math.isfinite(value):
            raise CaseError(key, value, "must be finite; write a number (not nan or inf)", source)
    if kind is list:
        value = tuple(value)
    return value


def _resolve_expr(key: str, expr: str, m: float, source: str) -> float:
    """Defaults like '0.3*m' are multiples of the module."""
    coef, _, var = expr.partition("*")
    if var != "m":   # a schema default, never a user's value
        raise CaseError(key, expr, "a string default must read '<number>*m' (a defect of casefile/schema.py)",
                        source)
    return float(coef) * m


def _did_you_mean(name: str, allowed) -> str:
    close = difflib.get_close_matches(name, list(allowed), n=1, cutoff=0.6)
    return f"did you mean '{close[0]}'? " if close else ""


def _merge_advanced(name: str, cls: type, raw: Any, adv: Any, source: str) -> Any:
    """The section's keys from ``[name]`` and ``[advanced.name]`` in one table."""
    if not isinstance(raw, dict):
        raise CaseError(name, raw, f"must be a table: write [{name}] and its keys below it", source)
    if adv is None:
        return raw
    if not isinstance(adv, dict):
        raise CaseError(f"{ADVANCED_SECTION}.{name}", adv, f"must be a table: write [{ADVANCED_SECTION}.{name}] "
                        "and its keys below it", source)
    allowed = ADVANCED.get(name, ())
    for k in adv:
        if k not in allowed:
            user = k in {f.name for f in dataclasses.fields(cls)}
            raise CaseError(f"{ADVANCED_SECTION}.{name}.{k}", adv[k],
                            (f"is a designer's key: set it in [{name}]" if user
                             else "unknown key; " + _did_you_mean(k, allowed))
                            + f"; allowed in [{ADVANCED_SECTION}.{name}]: {', '.join(allowed)}", source)
        if k in raw:
            raise CaseError(f"{name}.{k}", raw[k], f"is given twice, in [{name}] and in [{ADVANCED_SECTION}.{name}]; "
                            "keep one", source)
    return {**raw, **adv}


def _section(name: str, cls: type, raw: Any, m: float | None, source: str):
    if not isinstance(raw, dict):
        raise CaseError(name, raw, f"must be a table: write [{name}] and its keys below it", source)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for k in raw:
        if k not in fields:
            user = [f for f in fields if not is_advanced(name, f)] + list(FILE_ONLY_KEYS.get(name, ()))
            adv = ADVANCED.get(name, ())
            raise CaseError(f"{name}.{k}", raw[k], f"unknown key; {_did_you_mean(k, [*fields, *user])}"
                            f"allowed in [{name}]: {', '.join(user)}"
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
            if v == AUTO:                      # computed from the whole case (load_case_dict)
                values[fname] = v
                continue
            if isinstance(v, str) and md["kind"] is float:
                v = _resolve_expr(key, v, m, source)
            elif isinstance(v, tuple) and md["kind"] is list:   # e.g. ("0.6*m", "1.1*m")
                v = tuple(_resolve_expr(key, x, m, source) if isinstance(x, str) and x.endswith("*m") else x
                          for x in v)
        else:
            raise CaseError(key, None, f"is required ({md['rule']}); add it to [{name}]", source)
        if not md["check"](v):
            raise CaseError(key, list(v) if isinstance(v, tuple) else v, md["rule"], source)
        values[fname] = v
    return cls(**values)


def _check_name(name: Any, source: str) -> None:
    if not isinstance(name, str) or not name or not name.replace("_", "").replace("-", "").isalnum():
        raise CaseError("name", name, "is required: a non-empty string of letters, digits, '-' or '_' (the results "
                        'go to results/<name>/); write e.g. name = "mygear" at the top of the file', source)


def _dca_in_mm(raw_dca: Any, m: float, source: str) -> tuple[str, Any]:
    """The file's ``[dca] units`` and its [dca] table in mm (lengths × m for ``"module"``)."""
    if not isinstance(raw_dca, dict):
        return "mm", raw_dca                   # refused by _section with its message
    units = raw_dca.get("units", "mm")
    if not isinstance(units, str) or units not in DCA_UNITS:
        raise CaseError("dca.units", units, DCA_UNITS_RULE, source)
    d = {k: v for k, v in raw_dca.items() if k != "units"}
    if units == "module":
        for k in DCA_LENGTH_KEYS:
            v = d.get(k)
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                d[k] = v * m
    return units, d


def _in_module_units(exc: CaseError, raw_dca: dict, m: float) -> CaseError:
    """A refusal of a [dca] length of a module-units tooth, quoting the value as the file wrote it."""
    name = exc.key.partition(".")[2]
    mm = exc.value
    if not isinstance(mm, (int, float)) or isinstance(mm, bool):
        return exc                             # a value of the wrong type: quoted as written already
    written = raw_dca.get(name, mm / m)
    where = "" if name in raw_dca else " (the default)"
    return CaseError(exc.key, written, f'{exc.rule} [[dca] units = "module": {_num(written)}{where} is '
                     f"{_num(mm)} mm at gear.m = {_num(m)} mm]", exc.source)


def load_case_dict(raw: dict, source: str = "") -> Case:
    """Validate a parsed case dictionary and return the resolved :class:`Case`."""
    allowed = (*TOP_LEVEL, *SECTIONS, ADVANCED_SECTION)
    for k in raw:
        if k not in SECTIONS and k not in TOP_LEVEL and k != ADVANCED_SECTION:
            raise CaseError(k, raw[k], f"unknown top-level key; {_did_you_mean(k, allowed)}allowed: "
                            + ", ".join(allowed), source)
    advanced = raw.get(ADVANCED_SECTION, {})
    if not isinstance(advanced, dict):
        raise CaseError(ADVANCED_SECTION, advanced, f"must be a table: write [{ADVANCED_SECTION}.<section>] "
                        "and its keys below it", source)
    for k in advanced:
        if k not in ADVANCED:
            raise CaseError(f"{ADVANCED_SECTION}.{k}", advanced[k], f"unknown section of [{ADVANCED_SECTION}]; "
                            f"{_did_you_mean(k, ADVANCED)}allowed: {', '.join(ADVANCED)}", source)
    _check_name(raw.get("name"), source)
    desc = raw.get("description", "")
    if not isinstance(desc, str):
        raise CaseError("description", desc, 'must be a string; write it in quotes (description = "...")', source)
    for s in REQUIRED_SECTIONS:
        if s not in raw:
            raise CaseError(s, None, f"section [{s}] is required; add it with its keys ({_EXAMPLE})", source)
    gear = _section("gear", SECTIONS["gear"], raw["gear"], None, source)
    units, dca_mm = _dca_in_mm(raw["dca"], gear.m, source)
    try:
        return _resolve(raw, {**raw, "dca": dca_mm}, gear, units, source)
    except CaseError as exc:
        if units == "module" and exc.key.partition(".")[::2] in {("dca", k) for k in DCA_LENGTH_KEYS}:
            raise _in_module_units(exc, raw["dca"], gear.m) from None
        raise


def _resolve(raw: dict, raw_mm: dict, gear, units: str, source: str) -> Case:
    """The case of ``raw_mm`` (``raw`` with its [dca] in mm): sections, defaults, every check."""
    advanced = raw.get(ADVANCED_SECTION, {})
    parts = {s: _section(s, cls, _merge_advanced(s, cls, raw_mm.get(s, {}), advanced.get(s), source), gear.m, source)
             for s, cls in SECTIONS.items() if s != "gear" and (s in raw_mm or s not in OPTIONAL_SECTIONS)}
    case = Case(name=raw["name"], description=raw.get("description", ""), gear=gear, **parts)
    object.__setattr__(case, "_units", units)   # the file's [dca] unit, for the messages
    _check_cam_keys(raw.get("cam", {}), case.cam.shape, source)
    check_geometry(case, source)
    check_blank(case, source)
    case = _resolve_auto(case, source)
    check_cs_outer(case, source)
    check_mesh_budget(case, source)
    check_stage_memory(case, source)
    check_torque(case, source)
    object.__setattr__(case, "_raw", copy.deepcopy(raw))   # the file's own keys, for write.with_overrides
    return case


# ---------------------------------------------------------------------------- defaults from the gear
def cs_bottom_radius(case: Case) -> float:
    """Radius (mm) of the CS tooth-space bottom circle: major radius of the neutral curve + y_tip + c_tip
    (y_tip = hf + t/2 + ha, the FS tip above the neutral curve)."""
    d = case.dca
    return case.neutral.major_radius + d.hf + case.gear.t / 2.0 + d.ha + case.cs_profile.c_tip


def cs_outer_default(case: Case) -> float:
    """The default CS outer radius (mm): the tooth-space bottom circle plus a wall of max(r_p/4, 5·t).

    The wall follows the gear's size (a quarter of the FS pitch radius: the CS ring keeps its
    stiffness relative to the gear's as zf and m change, and the whole case scales with its
    lengths) and never falls to the 4·t that :func:`check_cs_outer` requires."""
    return cs_bottom_radius(case) + max(case.r_p / 4.0, 5.0 * case.gear.t)


def _resolve_auto(case: Case, source: str) -> Case:
    """The case with its defaults that follow the gear computed (``schema.AUTO``)."""
    if case.mesh.cs_outer_radius != AUTO:
        return case
    new = dataclasses.replace(case, mesh=dataclasses.replace(case.mesh, cs_outer_radius=cs_outer_default(case)))
    for k in ("neutral", "_units"):            # the cam curve does not depend on [mesh]: keep it
        if k in case.__dict__:
            object.__setattr__(new, k, case.__dict__[k])
    return new


# ---------------------------------------------------------------------------- the checks
# keys of [cam] that only one shape reads: giving them with another shape is a mistake
CAM_SHAPE_KEYS = {"join_deg": "four_arc", "fourier": "fourier"}


def _check_cam_keys(raw_cam: dict, shape: str, source: str) -> None:
    for k, owner in CAM_SHAPE_KEYS.items():
        if k in raw_cam and shape != owner:
            raise CaseError(f"cam.{k}", raw_cam[k], f"is read only with cam.shape = '{owner}' "
                            f"(cam.shape is '{shape}'); remove it or set cam.shape = '{owner}'", source)


def check_geometry(case: Case, source: str = "") -> None:
    """The physical and geometric rules of the tooth (``docs/tooth.md``), the gear pair and the cam."""
    from conjugate.geometry.dca import DCAFlank  # the tooth geometry (imports no casefile module)

    g = case.gear
    if g.zc <= g.zf:
        raise CaseError("gear.zc", g.zc, f"must be greater than gear.zf = {g.zf}; use gear.zc = {g.zf + 2} "
                        "(zc − zf = 2 for the two-lobe cam)", source)
    if (g.zc - g.zf) % 2:
        alt = [z for z in (g.zc - 1, g.zc + 1) if z > g.zf]
        raise CaseError("gear.zc", g.zc, f"zc − zf = {g.zc - g.zf} must be even (two-lobe elliptical cam); use "
                        f"gear.zc = {' or '.join(map(str, alt))}", source)
    if case.mesh.symmetry == "half" and g.zf % 2:
        raise CaseError("mesh.symmetry", "half", f"needs zf and zc even (a half ring of whole teeth turned "
                        f"by 180°); here zf = {g.zf}, zc = {g.zc}: use 'full' (or 'auto')", source)
    if case.r_m <= g.t:
        # r_m = r_p − hf − t/2 > t  <=>  t < (r_p − hf)/1.5
        raise CaseError("gear.t", g.t, f"neutral radius r_m = {case.r_m:.4g} mm must exceed t; use gear.t < "
                        f"{_bound((case.r_p - case.dca.hf) / 1.5, up=False)}", source)
    if g.w0_star * g.m >= 0.2 * case.r_m:
        w_max = _round(0.2 * case.r_m / g.m, up=False)
        raise CaseError("gear.w0_star", g.w0_star, "w0*·m must be below 0.2·r_m (the ellipse model is for small "
                        f"deformation); use gear.w0_star <= {_bound(_w0_bending_limit(case, w_max), up=False)}"
                        + ("" if _w0_bending_limit(case, w_max) == w_max else
                           f" (0.2·r_m/m is {_num(w_max)}; the rim's bending stress bounds it lower)"), source)
    fl = DCAFlank.from_case(case)
    bad = fl.violation()
    if bad:
        key, value, rule = bad
        if key in ("dca.rho_a", "dca.rho_f"):
            # conjugate.geometry.dca states the reach with the refused radius's own centre, which moves with the
            # radius: the bound that holds is the remedy's
            rule = re.sub(r" \(needs rho_[af] >= [-\d.e]+ mm\)", "", rule)
        raise CaseError(key, value, rule + _dca_remedy(case, key, rule), source)
    check_cam(case, source)


def _max_tip_round(case: Case) -> float:
    """The largest tip round (mm) that fits the tooth (tangent to the convex arc above A and to the tip
    circle, a tip flat left), by bisection on the rules of ``conjugate.geometry.dca``
    (``DCAFlank.tip_round_violation``)."""
    from conjugate.geometry.dca import DCAFlank

    sharp = DCAFlank.from_case(dataclasses.replace(case, dca=dataclasses.replace(case.dca, tip_round=0.0)))

    def fits(rt: float) -> bool:
        return sharp.tip_round_violation(rt) is None

    lo, hi = 0.0, sharp.rho_a
    if not fits(hi * 1e-9):
        return 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo


def _dca_remedy(case: Case, key: str, rule: str) -> str:
    """What to change for a DCA rule (``conjugate.geometry.dca`` ``violation``): a bound computed on this tooth."""
    from conjugate.geometry.dca import DCAFlank
    from conjugate.geometry.manufacture import ToothBlank

    d = case.dca
    sharp = DCAFlank.from_case(dataclasses.replace(case, dca=dataclasses.replace(case.dca, tip_round=0.0)))
    c, s = math.cos(sharp.delta), math.sin(sharp.delta)
    if key == "dca.hla":       # A_y = y_p + hla·cos δ < y_tip = y_p + ha
        return f"; use dca.hla < {_len(case, d.ha / c, up=False)}, or a larger dca.ha"
    if key == "dca.hlf":       # F_y = y_p − hlf·cos δ > y_root = y_p − hf
        return f"; use dca.hlf < {_len(case, d.hf / c, up=False)}, or a larger dca.hf"
    if key == "dca.rho_a":     # the centre moves with ρa: ρa − (y_tip − A_y + ρa·sin δ) >= 0
        return f"; use dca.rho_a >= {_len(case, (sharp.y_tip - sharp.A[1]) / (1 - s), up=True)}"
    if key == "dca.rho_f":     # ρf − (F_y + ρf·sin δ − y_root) >= 0
        return f"; use dca.rho_f >= {_len(case, (sharp.F[1] - sharp.y_root) / (1 - s), up=True)}"
    if key == "dca.sp":        # the whole flank moves by Δsp/2 in x: a thickness at the tip > 0, a root width < pitch
        x_tip = sharp.Ca[0] + sharp.rho_a * math.cos(sharp.theta_tip)
        x_root = sharp.Cf[0] - sharp.rho_f * math.cos(sharp.theta_root)
        gap = 2 * sharp.pitch_half_angle * (sharp.y_neutral_radius + sharp.y_root)
        lo, hi = d.sp - 2 * x_tip, d.sp - (2 * x_root - gap)
        if not lo < hi:
            return (f"; no dca.sp fits this flank (the tip needs sp > {_len(case, lo)}, the root sp < "
                    f"{_len(case, hi)}): use a smaller dca.delta or other arc radii")
        if "overlap" in rule:
            return f"; use dca.sp < {_len(case, hi, up=False)} (and > {_len(case, lo, up=True)} for the tip)"
        return f"; use dca.sp > {_len(case, lo, up=True)} (and < {_len(case, hi, up=False)} for the root)"
    if key == "dca.delta":
        return "; use a smaller dca.delta (or larger dca.rho_a, dca.rho_f)"
    if key == "dca.tip_round":
        return f"; use dca.tip_round <= {_len(case, _max_tip_round(case), up=False)} (the largest that fits this tooth)"
    if key == "dca.root_fillet":
        tb = ToothBlank(sharp, case.r_m, case.gear.zf)
        return f"; use dca.root_fillet <= {_len(case, tb.max_fillet_axis(), up=False)} (the largest that fits this tooth)"
    return ""


def _w0_bending_limit(case: Case, hi: float) -> float:
    """The largest w0* <= ``hi`` whose cam the rim can follow (peak bending stress within
    cam.max_bending_ratio·fea.yield_fs), by bisection on the case's own cam shape; ``hi`` if it can."""
    limit = case.cam.max_bending_ratio * case.fea.yield_fs

    def ok(w: float) -> bool:
        c = dataclasses.replace(case, gear=dataclasses.replace(case.gear, w0_star=w))
        try:
            return c.neutral.bending(c.gear.t, c.fea.E_fs)["stress_mpa"] <= limit
        except (ValueError, RuntimeError):
            return False

    if ok(hi):
        return hi
    lo = 0.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def check_cam(case: Case, source: str = "") -> None:
    """The cam's rules (``docs/cams.md``): it exists (inextensibility solvable), is convex, has two
    lobes with its maxima on the major axis (ρ' < 0 on (0°, 90°)), and a flexspline rim of wall t can
    follow it: peak bending stress E_fs·t/2·max|κ − 1/r_m| ≤ cam.max_bending_ratio·fea.yield_fs."""
    cam = case.cam
    key = {"four_arc": "cam.join_deg", "fourier": "cam.fourier"}.get(cam.shape, "gear.w0_star")
    val = {"four_arc": cam.join_deg, "fourier": list(cam.fourier)}.get(cam.shape, case.gear.w0_star)
    other = "" if key == "gear.w0_star" else f"another {key} or "
    try:
        curve = case.neutral
    except (ValueError, RuntimeError) as exc:
        raise CaseError(key, val, f"no inextensible {cam.shape} cam with these parameters ({exc}); use {other}a "
                        "smaller gear.w0_star", source) from None
    kmin, _ = curve.curvature_range()
    if not kmin > 0:
        raise CaseError(key, val, f"the {cam.shape} neutral curve must be convex (its smallest curvature is "
                        f"{kmin:.4g} 1/mm); use {other}a smaller gear.w0_star", source)
    slope = curve.max_radius_slope()
    if not slope < 0:
        raise CaseError(key, val, f"the {cam.shape} neutral curve must have two lobes with its maxima on the major "
                        f"axis: ρ(φ) decreasing on (0°, 90°) (max dρ/dφ there is {slope:.4g} mm/rad); use "
                        + (f"another {key}" if other else "cam.shape = 'ellipse'"), source)
    bend = curve.bending(case.gear.t, case.fea.E_fs)
    limit = cam.max_bending_ratio * case.fea.yield_fs
    if bend["stress_mpa"] > limit:
        w_max = _bound(_w0_bending_limit(case, case.gear.w0_star), up=False)
        raise CaseError(key, val, f"the rim cannot follow this cam: peak bending stress E_fs·t/2·|Δκ| = "
                        f"{bend['stress_mpa']:.1f} MPa (at φ = {bend['at_phi_deg']:.2f}°) exceeds "
                        f"cam.max_bending_ratio·fea.yield_fs = {limit:.1f} MPa; "
                        + (f"use gear.w0_star <= {w_max}" if key == "gear.w0_star" else
                           f"use another {key} or gear.w0_star <= {w_max}")
                        + ", a thinner rim gear.t, or a larger cam.max_bending_ratio (at most 1)", source)


def check_blank(case: Case, source: str = "") -> None:
    """The FS root fillet and tip round fit the tooth: the rules of the manufactured tooth's edges,
    ``conjugate.geometry.dca.DCAFlank.edge_violation`` (the ones ``meshing.fs_geometry`` builds by),
    on the case's tooth (the tip corner on the tip circle, the round, the fillet and the root land)."""
    from conjugate.geometry.dca import DCAFlank  # the tooth geometry (imports no casefile module)

    bad = DCAFlank.from_case(case).edge_violation(case.dca.tip_round, case.dca.root_fillet)
    if bad:
        key, value, rule = bad
        raise CaseError(key, value, rule + _dca_remedy(case, key, rule), source)


def check_cs_outer(case: Case, source: str = "") -> None:
    """The CS outer circle lies at least 4·t beyond the tooth-space bottom circle a + y_tip + c_tip
    (the rule ``meshing.cs_geometry`` applies to the built ring)."""
    r_bottom = cs_bottom_radius(case)
    need = r_bottom + 4 * case.gear.t
    if case.mesh.cs_outer_radius < need:
        raise CaseError("mesh.cs_outer_radius", case.mesh.cs_outer_radius, "must exceed the CS tooth-space bottom "
                        f"radius {r_bottom:.4f} mm by at least 4·t; use mesh.cs_outer_radius >= {_bound(need, up=True)}"
                        f" (or leave it out: the default is r_bottom + max(r_p/4, 5·t) = "
                        f"{_num(cs_outer_default(case))} mm)", source)
