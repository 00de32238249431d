"""The fine level meets the quality thresholds and the area tolerance (slow: ~40 s)."""
from __future__ import annotations

from pathlib import Path

import pytest

from casefile import load_case
from meshing.build import mesh_design

from cs_fixture import fixture_tooth_space

CASE = Path(__file__).resolve().parent.parent / "cases" / "dca160.toml"


@pytest.mark.slow
def test_fine_level_quality(tmp_path):
    case = load_case(CASE)
    s = mesh_design(case, fixture_tooth_space(case), tmp_path, "fixture", "fine", pictures=False)
    for body, b in s["bodies"].items():
        assert b["min_angle_deg"] >= case.mesh.min_angle_deg, body
        assert b["max_aspect"] <= case.mesh.max_aspect, body
        assert abs(b["area_rel_error"]) <= 1e-4, body
    assert s["rim_min_elements"] >= 4
    assert s["bodies"]["fs"]["elements"] > 1.5 * 88000      # finer than the default level
