"""The comparison of the two designs: the root safety factor against yield, a one-design case."""
import json
from pathlib import Path

import pytest

from casefile import load_case, with_overrides

ROOT = Path(__file__).resolve().parent.parent


def _summary(root_max: float) -> dict:
    return {"steps": {"load": {"metrics": {"root_stress": {"max": root_max}, "loaded_pairs": 30}}}}


def test_root_safety_factor_is_yield_over_root_stress(tmp_path):
    """fea.yield_fs / max root σ1 per design, from each design's fea/summary.json; a case that runs one
    design (conjugate.methods = ["precise"]) compares without the other."""
    from pipeline.report.compare import compare, markdown

    case = with_overrides(load_case(ROOT / "cases" / "dca160.toml"), {"conjugate.methods": ["precise"]})
    fea = tmp_path / "dca160" / "precise" / "fea"
    fea.mkdir(parents=True)
    (fea / "summary.json").write_text(json.dumps(_summary(417.5)))
    cmp = compare(tmp_path, case)
    row = {r["metric"]: r for r in cmp["rows"]}["root_safety_factor"]
    assert row["precise"] == pytest.approx(835.0 / 417.5) and row["approximate"] is None
    assert "root safety factor" in markdown(cmp)
