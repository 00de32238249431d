"""The equation of meshing against a brute-force relative velocity, its partials against FD."""
import numpy as np
import pytest

from conjugate.geometry.dca import DCAFlank
from conjugate.envelope.meshing import Meshing, to_s2
from conjugate.motion.kinematics import Kinematics, rotate


@pytest.mark.parametrize("method", ["precise", "approximate"])
@pytest.mark.parametrize("side", [1, -1])
def test_meshing_function_is_normal_velocity(case160, method, side):
    fl = DCAFlank.from_case(case160)
    kin = Kinematics.from_case(case160, method)
    mesh = Meshing(fl, kin, side)
    rng = np.random.default_rng(7)
    u = rng.uniform(0, fl.length, 300)
    x = rng.uniform(-1.4, 1.4, 300)
    r1, n1, _, _ = mesh.geometry(u)
    h = 1e-3
    r2 = lambda dx: to_s2(kin(x + dx), r1)  # noqa: E731
    v2 = (8 * (r2(h) - r2(-h)) - (r2(2 * h) - r2(-2 * h))) / (12 * h)  # dr2/dx, 5-point stencil
    n2 = rotate(kin(x).beta, n1)
    f_bf = np.sum(n2 * v2, axis=1)
    f = mesh.f(u, x, normalised=False)
    # stencil truncation h⁴/30·|r2⁽⁵⁾| ≈ 1e-12·25 mm; round-off 1e-16·25/h ≈ 3e-12 mm
    assert np.max(np.abs(f - f_bf)) < 1e-9


@pytest.mark.parametrize("method", ["precise", "approximate"])
def test_partials_against_finite_differences(case160, method):
    fl = DCAFlank.from_case(case160)
    mesh = Meshing(fl, Kinematics.from_case(case160, method), 1)
    u = np.linspace(0.01, fl.length - 0.01, 200)
    u = u[np.min(np.abs(u[:, None] - fl.breaks[None, :]), axis=1) > 1e-3]
    x = np.linspace(-1.3, 1.3, len(u))
    f, fu, fx = mesh.f(u, x, derivs=True, normalised=False)
    h = 1e-6
    fu_fd = (mesh.f(u + h, x, normalised=False) - mesh.f(u - h, x, normalised=False)) / (2 * h)
    fx_fd = (mesh.f(u, x + h, normalised=False) - mesh.f(u, x - h, normalised=False)) / (2 * h)
    assert np.max(np.abs(fu - fu_fd)) < 1e-7
    assert np.max(np.abs(fx - fx_fd)) < 1e-7
