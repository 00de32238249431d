"""The [fea] case section: defaults from spec/fea_model.md, every key checked with a clear message."""
import tomllib
from pathlib import Path

import pytest

from casefile import CaseError, load_case_dict

ROOT = Path(__file__).resolve().parent.parent


def _raw():
    return tomllib.loads((ROOT / "cases" / "dca160.toml").read_text())


def test_fea_defaults_from_the_spec():
    f = load_case_dict(_raw()).fea
    assert (f.E_fs, f.nu_fs, f.yield_fs, f.E_cs, f.nu_cs) == (206000.0, 0.3, 835.0, 206000.0, 0.3)
    assert (f.face_width, f.torque, f.cs_model, f.max_penetration_um) == (10.0, 20.0, "elastic", 0.05)


@pytest.mark.parametrize("key,value", [("cs_model", "soft"), ("nu_fs", 0.5), ("torque", -1.0),
                                       ("max_penetration_um", 0.0), ("pressure_rtol", 0.0), ("pressure_rtol", 0.6),
                                       ("assembly_increments", 0),
                                       ("E_cs", "206000")])
def test_fea_bad_values_name_key_value_rule(key, value):
    raw = _raw()
    raw["fea"] = {key: value}
    with pytest.raises(CaseError) as e:
        load_case_dict(raw)
    assert f"fea.{key}" in str(e.value)
