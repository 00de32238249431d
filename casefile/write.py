"""A resolved case back to a case file, and a case with some keys changed.

The layout is the one users write: the designer's keys in their sections, the solver and mesh-core
knobs under ``[advanced.<section>]`` (``schema.ADVANCED``), every default filled in. Loading the
written file gives the same case (the same :func:`casefile.case_hash`).
"""
from __future__ import annotations

import copy
import dataclasses
from typing import Any

from .load import CAM_SHAPE_KEYS
from .schema import ADVANCED_SECTION, DCA_LENGTH_KEYS, SECTIONS, Case, CaseError, is_advanced


def _plain(v: Any) -> Any:
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    return v


def case_to_raw(case: Case) -> dict:
    """The case file (as a dict) of a resolved case: every key, advanced ones under ``[advanced]``."""
    raw: dict = {"name": case.name}
    if case.description:
        raw["description"] = case.description
    adv: dict = {}
    for sec in SECTIONS:
        part = getattr(case, sec)
        if part is None:          # an absent optional section ([optimise])
            continue
        for f in dataclasses.fields(part):
            if sec == "cam" and CAM_SHAPE_KEYS.get(f.name, part.shape) != part.shape:
                continue          # a key only another cam shape reads
            target = adv.setdefault(sec, {}) if is_advanced(sec, f.name) else raw.setdefault(sec, {})
            target[f.name] = _plain(getattr(part, f.name))
    if adv:
        raw[ADVANCED_SECTION] = adv
    return raw


def to_toml(case: Case) -> str:
    """The resolved case as TOML text (every default written out)."""
    import tomli_w

    return tomli_w.dumps(case_to_raw(case))


def show_text(case: Case) -> str:
    """``make show``: the resolved case as TOML (every default written out, the [dca] lengths in mm),
    each [dca] length followed by a comment with its value in module units, so that either form of
    the tooth can be copied (``[dca] units = "module"`` with the commented numbers is the same tooth)."""
    m = case.gear.m
    units = getattr(case, "_units", "mm")
    out = [f"# {case.name}, resolved: every default written out. [dca] lengths in mm; the comment after each",
           f"# gives it in module units (gear.m = {m:g} mm): [dca] units = \"module\" with those numbers is the",
           "# same tooth" + (" (this case's file gives them in module units)." if units == "module" else ".")]
    section = None
    for line in to_toml(case).splitlines():
        if line.startswith("["):
            section = line.strip()
        key, eq, value = line.partition(" = ")
        if section == "[dca]" and eq and key in DCA_LENGTH_KEYS:
            line = f"{line:<28s}# = {float(value) / m:.10g}·m"
        out.append(line)
    return "\n".join(out) + "\n"


def set_key(raw: dict, dotted: str, value: Any) -> None:
    """Set ``section.key`` in a raw case dict, in ``[advanced.section]`` for an advanced key, and drop
    any other place the dict had it (so a file's ``[fea] newton_rtol`` and an override never clash)."""
    parts = dotted.split(".")
    if len(parts) == 1:
        if parts[0] not in ("name", "description"):
            raise CaseError(dotted, value, "an override names a key as 'section.key' (or 'name', 'description')")
        raw[parts[0]] = value
        return
    if len(parts) != 2 or parts[0] not in SECTIONS:
        raise CaseError(dotted, value, "an override names a key as 'section.key' with section one of "
                        + ", ".join(SECTIONS))
    sec, key = parts
    for table in (raw.get(sec), raw.get(ADVANCED_SECTION, {}).get(sec)):   # drop it wherever the file had it
        if isinstance(table, dict):
            table.pop(key, None)
    if is_advanced(sec, key):
        raw.setdefault(ADVANCED_SECTION, {}).setdefault(sec, {})[key] = value
    else:
        raw.setdefault(sec, {})[key] = value


def with_overrides(case: Case, overrides: dict[str, Any]) -> Case:
    """A new validated case: ``case`` with the dotted keys of ``overrides`` changed.

    >>> from casefile import load_case, with_overrides
    >>> c = with_overrides(load_case("cases/dca160.toml"), {"gear.w0_star": 1.01, "mesh.level": "coarse"})
    >>> c.gear.w0_star, c.mesh.level
    (1.01, 'coarse')

    Keys are named by section whatever their place in the file (``"fea.newton_rtol"`` for an
    ``[advanced]`` knob). For a case read from a file the overrides are applied to that file's
    keys, so a default the file left out is resolved again (``cs_profile.c_tip = 0.05·m`` follows
    a new ``gear.m``, ``mesh.cs_outer_radius`` the new gear), exactly as a study variant, and a
    [dca] length is in the file's unit (module units with ``[dca] units = "module"``); for a case built in code they apply to its
    resolved values. Every rule of the loader is checked again (:class:`CaseError` on a bad value).
    """
    from .load import load_case_dict

    raw = copy.deepcopy(getattr(case, "_raw", None) or case_to_raw(case))
    for k, v in overrides.items():
        set_key(raw, k, _plain(v))
    return load_case_dict(raw, source=f"{case.name} with {overrides}")
