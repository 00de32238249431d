"""Case files: TOML in ``cases/``, validated into frozen dataclasses.

>>> from casefile import load_case
>>> case = load_case("cases/dca160.toml")
>>> case.gear.zf
160

Every key is checked (unknown, missing, wrong type, range, the geometric rules
of ``spec/dca_profile.md``) before any computation; the first violation raises
:class:`CaseError` naming the key, its value and the rule it breaks.
"""
from .schema import (
    Backlash,
    Case,
    CaseError,
    Conjugate,
    CSProfile,
    DCA,
    Gear,
    case_hash,
    case_to_dict,
)
from .load import load_case, load_case_dict
from .write import case_to_raw, to_toml, with_overrides

__all__ = [
    "Backlash",
    "Case",
    "CaseError",
    "Conjugate",
    "CSProfile",
    "DCA",
    "Gear",
    "case_hash",
    "case_to_dict",
    "load_case",
    "load_case_dict",
    "case_to_raw",
    "to_toml",
    "with_overrides",
]
