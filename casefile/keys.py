"""The case-key reference (``docs/case_keys.md``), generated from :mod:`casefile.schema`.

``python -m casefile keys > docs/case_keys.md`` rewrites it; ``tests/test_casefile.py`` checks that
the file equals what this module generates, so the reference cannot drift from the loader.
"""
from __future__ import annotations

import dataclasses

from .schema import (ADVANCED, ADVANCED_SECTION, DCA_LENGTH_KEYS, DCA_UNITS_RULE, FILE_ONLY_KEYS, OPTIONAL_SECTIONS,
                     REQUIRED_SECTIONS, SECTIONS, is_advanced)

_INTRO = """\
# Case keys

Generated from `casefile/schema.py` by `python -m casefile keys > docs/case_keys.md`; a test checks
that this file is current. Units: mm and degrees (N·m for torque, MPa for moduli and stresses, µm
where a key ends in `_um`). A default written `0.3*m` is that multiple of the module `gear.m`; a
default written as a formula follows the gear (`r_bottom`: the CS tooth-space bottom circle, `r_p`:
the FS pitch radius, `t`: the rim). `[dca] units = "module"` gives the tooth's lengths as multiples
of `gear.m` (`docs/tooth.md`). `make show case=NAME` prints a case with every default resolved.

Top level: `name` (required: letters, digits, `-`, `_`; the results go to `results/<name>/`) and
`description` (free text).

The loader checks every rule below, and the geometric ones (the tooth, the cam, the fillets, the
CS ring, the mesh budget, the memory of the conjugate and backlash stages, the torque bound) before
any stage runs; a violation stops with one message that names the key, its value as the file wrote
it, the rule and what to change (`; use KEY >= VALUE` where a bound can be computed). A file that
is no case (missing, a directory, binary, empty, not UTF-8 or not TOML) is refused naming the file.
"""

_ADV = f"""\
## [{ADVANCED_SECTION}]: solver and mesh-core knobs

Their defaults are the validated ones (`docs/validation.md`); change them for a convergence or
tolerance study, not for a design. Write them under `[{ADVANCED_SECTION}.<section>]`, e.g.

```toml
[{ADVANCED_SECTION}.fea]
newton_rtol = 1e-9
```

(the loader also accepts them in their own section). A study or `casefile.with_overrides` names them
by section: `"fea.newton_rtol"`.
"""


def _default(f: dataclasses.Field) -> str:
    if "default" not in f.metadata:
        return "required"
    if "default_doc" in f.metadata:
        return f.metadata["default_doc"]
    d = f.metadata["default"]
    if isinstance(d, tuple):
        return "[" + ", ".join(str(x) for x in d) + "]" if d else "[]"
    return f'"{d}"' if isinstance(d, str) and not d.endswith("*m") else str(d)


def _rule(f: dataclasses.Field) -> str:
    r = f.metadata["rule"]
    for lead in ("must be ", "must "):
        if r.startswith(lead):
            return r[len(lead):]
    return r


def _table(sec: str, names) -> list[str]:
    fields = {f.name: f for f in dataclasses.fields(SECTIONS[sec])}
    out = ["| key | default | rule |", "|---|---|---|"]
    for n in names:
        f = fields[n]
        out.append(f"| `{n}` | {_default(f)} | {_rule(f).replace('|', chr(92) + '|')} |")
    if sec == "dca":   # a key of the file, consumed by the loader (the resolved case holds mm)
        out.insert(2, f'| `units` | "mm" | {DCA_UNITS_RULE[len("must be "):]}: {", ".join(DCA_LENGTH_KEYS)} |')
    return out


def reference() -> str:
    """The Markdown text of ``docs/case_keys.md``."""
    lines = [_INTRO]
    for sec, cls in SECTIONS.items():
        names = [f.name for f in dataclasses.fields(cls) if not is_advanced(sec, f.name)]
        what = ("required" if sec in REQUIRED_SECTIONS else
                "optional; only `make optimise` reads it" if sec in OPTIONAL_SECTIONS else "optional")
        doc = (cls.__doc__ or "").strip().splitlines()[0]
        lines += [f"## [{sec}] ({what})", "", doc, ""] + _table(sec, names) + [""]
    lines.append(_ADV)
    for sec, names in ADVANCED.items():
        lines += [f"### [{ADVANCED_SECTION}.{sec}]", ""] + _table(sec, names) + [""]
    return "\n".join(lines).rstrip() + "\n"


def counts() -> dict[str, int]:
    """Keys of a design case (top level and sections, without [optimise], with [dca] units) a designer sets, advanced
    keys, and the keys of the optional [optimise] section."""
    user = 2 + sum(1 for s, c in SECTIONS.items() if s not in OPTIONAL_SECTIONS
                   for f in dataclasses.fields(c) if not is_advanced(s, f.name)) \
        + sum(len(v) for v in FILE_ONLY_KEYS.values())
    return {"designer": user, "advanced": sum(len(v) for v in ADVANCED.values()),
            "optimise": sum(len(dataclasses.fields(SECTIONS[s])) for s in OPTIONAL_SECTIONS)}
