"""docs/tooth.md: dca160's tooth both ways, and the figure of the DCA parameters (pipeline/report/tooth_figure.py)."""
import math
import tomllib
from pathlib import Path

import pytest

from casefile import load_case_dict
from casefile.schema import DCA_LENGTH_KEYS

ROOT = Path(__file__).resolve().parent.parent
BASE = tomllib.loads((ROOT / "cases" / "dca160.toml").read_text())


def _toml_blocks(path: Path) -> list[dict]:
    text = path.read_text()
    return [tomllib.loads(b.split("```", 1)[0]) for b in text.split("```toml\n")[1:]]


def test_docs_show_dca160s_tooth_both_ways(case160):
    """docs/tooth.md: dca160's [dca] in mm is the case's; in module units (6 significant digits) it is
    the same tooth to 5e-6 relative (half a unit of the 6th digit); the figure it shows exists."""
    doc = ROOT / "docs" / "tooth.md"
    blocks = [b for b in _toml_blocks(doc) if "dca" in b]
    mm = next(b for b in blocks if b["dca"].get("units", "mm") == "mm")
    mod = next(b for b in blocks if b["dca"].get("units") == "module")
    for block in (mm, mod):
        c = load_case_dict({**BASE, "dca": block["dca"]}, source="docs/tooth.md")
        for k in DCA_LENGTH_KEYS + ("delta",):
            tol = 0.0 if block is mm else 5e-6
            assert getattr(c.dca, k) == pytest.approx(getattr(case160.dca, k), rel=tol, abs=0), k
    assert "](dca_parameters.png)" in doc.read_text() and (ROOT / "docs" / "dca_parameters.png").is_file()


def test_the_tooth_figure_draws_what_it_labels(tmp_path, case160):
    """The points the figure marks satisfy the definitions of docs/tooth.md (|A − P| = hla,
    |P − F| = hlf, |A − Ca| = rho_a, |F − Cf| = rho_f, the tangent at angle delta from Y1, the tip
    round tangent to the convex arc, the fillet tangent to the concave arc), to 1e-12 mm; the PNG is
    written."""
    import numpy as np

    from pipeline.report.tooth_figure import draw_tooth, tooth_geometry

    g = tooth_geometry(case160)
    d = case160.dca
    P, A, F, Ca, Cf = g["P"], g["A"], g["F"], g["Ca"], g["Cf"]
    dist = lambda a, b: float(np.linalg.norm(np.asarray(a) - np.asarray(b)))  # noqa: E731
    assert P[0] == pytest.approx(d.sp / 2, abs=1e-12) and g["y_tip"] - g["y_p"] == pytest.approx(d.ha, abs=1e-12)
    assert g["y_p"] - g["y_root"] == pytest.approx(d.hf, abs=1e-12)
    assert dist(A, P) == pytest.approx(d.hla, abs=1e-12) and dist(P, F) == pytest.approx(d.hlf, abs=1e-12)
    assert dist(A, Ca) == pytest.approx(d.rho_a, abs=1e-12) and dist(F, Cf) == pytest.approx(d.rho_f, abs=1e-12)
    assert math.degrees(math.atan2(P[0] - A[0], A[1] - P[1])) == pytest.approx(d.delta, abs=1e-10)
    c, on_arc, _ = g["tip"]
    assert dist(c, Ca) == pytest.approx(d.rho_a - d.tip_round, abs=1e-12)
    assert dist(c, on_arc) == pytest.approx(d.tip_round, abs=1e-12)
    c, on_arc, _ = g["fillet"]
    assert dist(c, Cf) == pytest.approx(d.rho_f - d.root_fillet, abs=1e-12)
    out = draw_tooth(case160, tmp_path / "t.png", dpi=30)
    assert out.read_bytes()[:4] == b"\x89PNG"
