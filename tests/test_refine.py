"""pipeline.studies.refine.contact_patches on synthetic pressure fields whose patches are known."""
import math

import numpy as np

from pipeline.studies.refine import contact_patches


def _polar(r, ang_deg):
    a = np.radians(ang_deg)
    return np.stack([r * np.sin(a), r * np.cos(a)])  # angle from +Y towards +X


def test_patches_by_tooth_and_side_with_bore_excluded():
    z = 160
    pitch = 360.0 / z
    # tooth 0: three loaded nodes on its +X side; tooth 20: two on its −X side; bore nodes loaded too
    X = np.hstack([_polar(25.5, [0.3, 0.32, 0.34]), _polar(25.5, [20 * pitch - 0.3, 20 * pitch - 0.32]),
                   _polar(24.5, [0.0, 10.0]), _polar(25.5, [5.0])])
    p = np.array([1, 2, 1, 3, 3, 5, 5, 0.0])
    U = np.zeros_like(X)
    U[1] = 0.3  # a rigid shift: the CS patches are the FS ones moved by it
    pt = contact_patches(X, U, p, z, r_min=25.0, margin=0.01)
    assert len(pt["fs"]) == 2 and len(pt["cs"]) == 2          # bore and unloaded nodes excluded
    c0 = X[:, :3].mean(axis=1)
    x, y, r = pt["fs"][0]
    assert np.allclose([x, y], c0)
    assert math.isclose(r, np.max(np.hypot(*(X[:, :3] - c0[:, None]))) + 0.01)
    xc, yc, rc = pt["cs"][0]
    assert np.allclose([xc, yc], c0 + [0.0, 0.3]) and math.isclose(rc, r)


def test_passes_table_side_by_side():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from test_convergence import _summary

    from pipeline.studies.refine import passes_table

    t = passes_table(_summary(1.0, 1), _summary(2.0, 1))
    assert t["fs_vm_max_mpa"] == (500.0, 1000.0) and t["loaded_pairs"] == (4, 4)
    assert math.isclose(t["peak_pressure_mpa"][1], 2 * t["peak_pressure_mpa"][0])
