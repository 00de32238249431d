"""The fine level meets the quality thresholds and the area tolerance, and is finer than the default
by what its sizes imply (slow: meshes both levels, ~1.5 min)."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from casefile import load_case
from meshing.build import mesh_design
from meshing.sizes import LEVELS

from cs_fixture import fixture_tooth_space

CASE = Path(__file__).resolve().parent.parent / "cases" / "dca160.toml"


def size_ratio() -> float:
    """The largest ratio of a fine size to the default's over every size of the levels (lengths as they
    are, the sagitta through the arc size √(8ρ·sag), element counts inverted): 0.8 (h_cam)."""
    f, d = LEVELS["fine"], LEVELS["default"]
    r = [f[k] / d[k] for k in ("h_flank", "h_tooth", "h_cs_max", "h_cam", "h_patch", "h_tip", "h_flank_core")]
    return max(r + [math.sqrt(f["sag_um"] / d["sag_um"]), d["fillet_div"] / f["fillet_div"],
                    d["rim_div"] / f["rim_div"]])


@pytest.mark.slow
def test_fine_level_quality(tmp_path):
    """Quality and areas at fine; and its FS and CS have at least 0.96/r times the default's elements.
    Every fine size is at most r times the default's (:func:`size_ratio`, 0.8). Where a size field h
    is uniform the count, ≈ ∫ dA / (c·h²), grows by 1/r²; in a layer graded from a surface size to a
    far size at the growth rate the levels share, the count along the surface grows by 1/r and the
    number of layers hardly at all, so 1/r (1.25) is the bound that holds for any mix of the two;
    4 % is left for the mesher's rounding. Measured on this fixture: FS 1.73×, CS 1.46× (the CS is
    mostly graded: a 1/r² bound, 1.50, fails on it). The cam, meshed at h_cam alone (the ratio r
    itself), has no margin to test."""
    case = load_case(CASE)
    ts = fixture_tooth_space(case)
    s = mesh_design(case, ts, tmp_path / "fine", "fixture", "fine", pictures=False)
    d = mesh_design(case, ts, tmp_path / "default", "fixture", "default", pictures=False)
    from meshing import load

    from test_meshing_mesh import independent_quality, rim_counts

    mesh, _ = load(tmp_path / "fine" / "model.msh")
    for body, b in s["bodies"].items():   # recomputed from the mesh: the stage refuses a mesh failing its own check
        amin, asp = independent_quality(mesh, body)
        assert amin == pytest.approx(b["min_angle_deg"], abs=1e-7) and asp == pytest.approx(b["max_aspect"], rel=1e-9)
        assert amin >= case.mesh.min_angle_deg and asp <= case.mesh.max_aspect, body
        assert abs(b["area_rel_error"]) <= 1e-4, body
    assert rim_counts(mesh, case).min() >= 4
    grow = 0.96 / size_ratio()
    for body in ("fs", "cs"):
        assert s["bodies"][body]["elements"] >= grow * d["bodies"][body]["elements"], body
