"""The gear model of dca160.

This test runs the default-mesh precise design (~839 k DOFs, a few minutes) and only with
``FEM_GEAR_TEST=1`` (it needs the mesh stage's ``results/dca160/precise/mesh/model.msh``); the
coarse-mesh FEA of both designs runs in every ``make test`` through tests/test_regression.py, which
checks the torque balance and penetration bounds too. Checks, against invariants that do not
depend on the solver:
equilibrium (the moment of the tooth contact forces equals the applied torque within 0.1 %; the
FS's moments — teeth, cam, held bore rotation — sum to zero), penetration ≤ max_penetration_um,
the held mean translation of the bore carries no force, the weak θ spring carries nothing.
"""
from pathlib import Path

import os

import numpy as np
import pytest

from casefile import load_case
from fem.gear_model import GearFEA, tooth_index

ROOT = Path(__file__).resolve().parent.parent
MESH = ROOT / "results" / "dca160" / "precise" / "mesh" / "model.msh"


def test_tooth_index_convention():
    """Tooth k's axis at 2πk/z from +Y towards +X (meshing/teeth.json)."""
    z = 160
    k = np.arange(z)
    a = 2 * np.pi * k / z
    xy = 25.0 * np.stack([np.sin(a), np.cos(a)])
    assert np.array_equal(tooth_index(xy, z), k)
    assert tooth_index(np.array([[25.0], [0.0]]), z)[0] == 40   # +X is a quarter turn


@pytest.mark.slow
@pytest.mark.skipif(os.environ.get("FEM_GEAR_TEST") != "1",
                    reason="default-mesh gear FEA (see module docstring); set FEM_GEAR_TEST=1")
@pytest.mark.skipif(not MESH.is_file(), reason=f"no mesh at {MESH} (run make mesh case=dca160)")
def test_gear_equilibrium_and_penetration():
    case = load_case(ROOT / "cases" / "dca160.toml")
    g = GearFEA.build(case, MESH)
    g.run_assembly()
    g.run_load()
    T = case.fea.torque * 1e3
    m, _ = g.metrics(T)
    c = m["contact"]
    assert c["torque_balance_rel"] < 1e-3
    assert c["max_penetration_um"] <= case.fea.max_penetration_um
    assert c["flank_pressure_error"] <= case.fea.pressure_rtol
    assert c["loaded_pairs"] >= 2
    r = m["reactions"]
    F = c["cam_total_force_N"]
    assert np.hypot(r["fs_bore_force_x_N"], r["fs_bore_force_y_N"]) < 1e-3 * F
    # FS equilibrium: tooth moment + cam moment + the bore's held-rotation reaction = 0
    M = c["torque_carried_by_teeth_Nmm"] + c["cam_torque_on_fs_Nmm"] + r["fs_bore_moment_Nmm"]
    assert abs(M) < 1e-3 * T
    assert abs(r["theta_spring_Nmm"]) < 1e-4 * T
    assert m["theta_cs_rad"] > 0
