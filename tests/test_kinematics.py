"""Ellipse and kinematics against quadrature, finite differences and exact identities."""
import math

import numpy as np
import pytest
from scipy import integrate

from conjugate.motion.kinematics import Ellipse, Kinematics


@pytest.fixture(scope="module")
def ell(case160):
    return Ellipse.inextensible(case160.r_m, case160.a)


def test_perimeter_condition(ell, case160):
    # b solves 4·a·E(e²) = 2π·r_m to machine precision (1e-12 relative) ...
    assert abs(ell.perimeter() / (2 * math.pi * case160.r_m) - 1.0) < 1e-12
    # ... and the perimeter checked independently by quadrature of the polar form
    f = lambda t: math.hypot(*ell.radius(np.array(t), 1))  # noqa: E731
    per, _ = integrate.quad(f, 0, 2 * math.pi, limit=200, epsabs=1e-13, epsrel=1e-13)
    assert abs(per / (2 * math.pi * case160.r_m) - 1.0) < 1e-11
    assert ell.a == pytest.approx(25.0625, abs=1e-12) and ell.b < case160.r_m


def test_arc_length_and_radius_integral_closed_forms(ell):
    # closed forms (elliptic integrals) against adaptive quadrature, 1e-12 relative
    for phi in (0.1, 0.7, 1.2, math.pi / 2, -0.9):
        s_q, _ = integrate.quad(lambda t: math.hypot(*ell.radius(np.array(t), 1)), 0, phi, epsabs=1e-13, epsrel=1e-13)
        assert float(ell.arc_length(phi)) == pytest.approx(s_q, rel=1e-12)
        r_q, _ = integrate.quad(lambda t: float(ell.radius(np.array(t))[0]), 0, phi, epsabs=1e-13, epsrel=1e-13)
        assert float(ell.radius_integral(phi)) == pytest.approx(r_q, rel=1e-12)
    assert float(ell.arc_length(math.pi / 2)) == pytest.approx(math.pi * ell.r_m / 2, rel=1e-13)


def test_radius_derivatives(ell):
    phi = np.linspace(-1.5, 1.5, 31)
    h = 1e-5
    r = ell.radius(phi, 3)
    for k in range(3):
        fd = (ell.radius(phi + h, 3)[k] - ell.radius(phi - h, 3)[k]) / (2 * h)
        # central difference error ~ h²·r^(k+3) ≈ 1e-10·O(1) mm
        assert np.max(np.abs(fd - r[k + 1])) < 1e-8


def test_gamma_at_minor_axis_is_half_a_cs_pitch(case160):
    kin = Kinematics.from_case(case160, "precise")
    g = float(kin(np.array(math.pi / 2)).gamma)
    expect = math.pi / 2 * (1 - case160.gear.zf / case160.gear.zc)
    assert abs(g - expect) < 1e-12 * math.pi / 2


@pytest.mark.parametrize("method,deform", [("precise", "ellipse"), ("approximate", "ellipse"),
                                           ("approximate", "cos2")])
def test_motion_derivatives_against_finite_differences(case160, method, deform):
    ell = Ellipse.inextensible(case160.r_m, case160.a)
    kin = Kinematics(ell, case160.gear.zf / case160.gear.zc, method, deform)
    x = np.linspace(-1.4, 1.4, 57)
    h = 1e-5
    m0, mp, mm = kin(x), kin(x + h), kin(x - h)
    d = lambda a, b: (a - b) / (2 * h)  # noqa: E731
    # O(h²) truncation ≈ 1e-10 of the third derivative scale; round-off ≈ 1e-16·25/1e-5 ≈ 3e-10 mm
    assert np.max(np.abs(d(mp.beta, mm.beta) - m0.beta1)) < 1e-9
    assert np.max(np.abs(d(mp.beta1, mm.beta1) - m0.beta2)) < 1e-9
    assert np.max(np.abs(d(mp.p, mm.p) - m0.p1)) < 1e-6
    assert np.max(np.abs(d(mp.p1, mm.p1) - m0.p2)) < 1e-6
    assert np.max(np.abs(d(mp.gamma, mm.gamma) - (m0.beta1 - d(mp.mu, mm.mu)))) < 1e-9
    # γ' = φ1' − φ2': φ2 of the precise method is the pure-rolling integral
    if method == "precise":
        r, rd = ell.radius(x, 1)
        assert np.allclose(d(mp.phi2, mm.phi2), kin.ratio * np.hypot(r, rd) / ell.r_m, atol=1e-9)


def test_approximate_matches_precise_to_first_order(case160):
    """Both kinematics agree at equal undeformed angle up to O(w0²) (the first-order theory)."""
    errs = []
    for w0s in (0.4, 0.2, 0.1):
        a = case160.r_m + w0s * case160.gear.m
        ell = Ellipse.inextensible(case160.r_m, a)
        pre = Kinematics(ell, case160.gear.zf / case160.gear.zc, "precise")
        app = Kinematics(ell, case160.gear.zf / case160.gear.zc, "approximate")
        phi1 = np.linspace(0.05, 1.4, 40)
        mp = pre(phi1)
        phi = mp.phi2 / pre.ratio                      # undeformed angle of the same tooth
        ma = app(phi)
        errs.append(np.max(np.abs(ma.p - mp.p)))
    rates = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    # position error of the linearised theory is second order in w0: halving w0 → ÷4 (rate 2 ± 0.15)
    assert all(abs(r - 2.0) < 0.15 for r in rates), (errs, rates)
