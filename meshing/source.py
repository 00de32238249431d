"""Where the CS tooth space of a design comes from: the profile stage's ``cs_profile.json``."""
from __future__ import annotations

from pathlib import Path

from casefile import Case, case_to_dict

# the case sections the CS profile depends on (the mesh keys do not change it; dca.tip_round and, with a tip
# round, dca.root_fillet do: the conjugate stage works on the rounded tooth, docs/stresses.md)
PROFILE_SECTIONS = ("gear", "dca", "conjugate", "cs_profile")
IGNORED: dict = {}


def load_tooth_space(path: str | Path, case: Case, method: str):
    """Read the fitted CS tooth space (``conjugate.profile.toothspace.CSToothSpace``) of one design.

    Checks that the file belongs to this case and method: its name, and the resolved case sections
    the profile depends on (``PROFILE_SECTIONS``), so a stale profile of an edited case is not meshed.
    """
    import json

    from conjugate.profile.toothspace import CSToothSpace

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no CS profile for method {method!r} (run the profile stage: "
                                f"make profile case={case.name})")
    d = json.loads(path.read_text())
    ts = d.get("tooth_space", d)
    if ts.get("case_name") not in (None, "", case.name):
        raise ValueError(f"{path}: CS profile of case {ts.get('case_name')!r}, not {case.name!r}")
    if ts.get("method") not in (None, "", method):
        raise ValueError(f"{path}: CS profile of method {ts.get('method')!r}, not {method!r}")
    rec = d.get("case")
    if isinstance(rec, dict):
        now = case_to_dict(case)
        for sec in PROFILE_SECTIONS:
            a, b = dict(rec.get(sec, {})), dict(now.get(sec, {}))
            for k in IGNORED.get(sec, ()):
                a.pop(k, None), b.pop(k, None)
            if a != b:
                raise ValueError(f"{path}: written for another version of case {case.name!r} ([{sec}] differs: "
                                 f"{a} vs now {b}); rerun the profile stage")
    return CSToothSpace.from_dict(ts)
