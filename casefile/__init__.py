"""Case files: TOML in ``cases/``, validated into frozen dataclasses.

>>> from casefile import load_case
>>> case = load_case("cases/dca160.toml")
>>> case.gear.zf
160

Every key is checked (unknown, missing, wrong type, range, the geometric rules
of ``docs/tooth.md``, the cam, the fillets, the CS ring, the mesh and memory budgets, the torque bound)
before any computation; the first violation raises :class:`CaseError` naming the
key, its value and the rule it breaks. The geometric rules use the tooth and cam
geometry of ``conjugate`` (``dca``, ``manufacture``, ``neutral``), which imports
nothing of ``casefile``: the stages depend on the case, the case checks depend on
the geometry, never the other way.

>>> from casefile import with_overrides, to_toml
>>> with_overrides(case, {"gear.w0_star": 1.01}).gear.w0_star
1.01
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
