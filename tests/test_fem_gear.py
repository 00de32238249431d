"""The gear model's conventions.

The FEA of the gear itself is tested by tests/test_regression.py (the coarse mesh of both designs
in every ``make test``, against the golden file) and by the independent checks in
docs/validation.md (CalculiX on the same mesh); equilibrium sums that follow from a converged
residual are not tested here.
"""
import numpy as np

from fem.gear_model import tooth_index


def test_tooth_index_convention():
    """Tooth k's axis at 2πk/z from +Y towards +X (meshing/teeth.json)."""
    z = 160
    k = np.arange(z)
    a = 2 * np.pi * k / z
    xy = 25.0 * np.stack([np.sin(a), np.cos(a)])
    assert np.array_equal(tooth_index(xy, z), k)
    assert tooth_index(np.array([[25.0], [0.0]]), z)[0] == 40   # +X is a quarter turn
