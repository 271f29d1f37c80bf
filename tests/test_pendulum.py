"""The closed-form pendulum (eq. 1) against SciPy's elliptic functions and a tight integration."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.special as sp
from scipy.integrate import solve_ivp

from slipmj.pendulum import CIRCULATION, LIBRATION, M_KIND, REST, ellipf, ellipj, ellipk, evaluate
from slipmj.pendulum import motion as pendulum_motion

G = 9.81


@pytest.mark.parametrize("m", [0.0, 1e-8, 0.1, 0.5, 0.9, 0.999, 1 - 1e-7])
def test_jacobi_functions_match_scipy(m):
    for u in np.linspace(-40.0, 40.0, 401):
        ours = ellipj(u, m)
        np.testing.assert_allclose(ours, sp.ellipj(u, m), atol=5e-14)
    assert ellipk(m) == pytest.approx(sp.ellipk(m), rel=1e-14)
    for phi in np.linspace(-8.0, 8.0, 81):
        assert ellipf(phi, m, ellipk(m)) == pytest.approx(sp.ellipkinc(phi, m), abs=1e-13)


CASES = [  # (phi, phi', l_p, kind)
    (0.2, 0.0, 0.15, LIBRATION), (-0.3, 2.0, 0.1, LIBRATION), (0.1, -4.0, 0.25, LIBRATION),
    (2.5, 0.0, 0.2, LIBRATION), (0.3, 20.0, 0.15, CIRCULATION),
    (-1.0, -25.0, 0.1, CIRCULATION), (0.0, 0.0, 0.2, REST),
]


@pytest.mark.parametrize(("phi0", "w0", "lp", "kind"), CASES)
def test_motion_matches_tight_integration(phi0, w0, lp, kind):
    mo = pendulum_motion(phi0, w0, lp, G, 0.5)
    assert mo[M_KIND] == kind
    t = np.linspace(0.5, 3.0, 51)
    sol = solve_ivp(lambda _t, s: [s[1], -(G / lp) * math.sin(s[0])], (0.5, 3.0), [phi0, w0],
                    t_eval=t, rtol=1e-13, atol=1e-13, method="DOP853")
    got = np.array([evaluate(mo, ti) for ti in t])
    np.testing.assert_allclose(got[:, 0], sol.y[0], atol=1e-10)
    np.testing.assert_allclose(got[:, 1], sol.y[1], atol=1e-10)


@pytest.mark.parametrize(("phi0", "w0", "lp", "kind"), CASES)
def test_motion_starts_at_its_state_and_conserves_energy(phi0, w0, lp, kind):
    mo = pendulum_motion(phi0, w0, lp, G, 1.0)
    assert evaluate(mo, 1.0) == pytest.approx((phi0, w0), abs=1e-14)
    omega2 = G / lp
    energy0 = 0.5 * w0**2 - omega2 * math.cos(phi0)
    for t in np.linspace(-5.0, 50.0, 111):  # also backwards, and over many periods
        phi, w = evaluate(mo, t)
        assert 0.5 * w**2 - omega2 * math.cos(phi) == pytest.approx(energy0, rel=1e-13, abs=1e-12)


def test_libration_is_symmetric_and_periodic():
    lp = 0.15
    mo = pendulum_motion(0.4, 0.0, lp, G, 0.0)  # released from rest at the amplitude
    period = 4 * ellipk(math.sin(0.2) ** 2) / math.sqrt(G / lp)
    for t in np.linspace(0.0, period, 13):
        a, b = evaluate(mo, t), evaluate(mo, -t)
        assert a[0] == pytest.approx(b[0], abs=1e-14)   # time reversal: phi even
        assert a[1] == pytest.approx(-b[1], abs=1e-13)  # phi' odd
    assert evaluate(mo, period) == pytest.approx((0.4, 0.0), abs=1e-13)
    assert evaluate(mo, period / 2)[0] == pytest.approx(-0.4, abs=1e-13)
    # Small amplitudes: the linear period 2 pi sqrt(lp / g).
    small = 4 * ellipk(math.sin(0.5e-3) ** 2) / math.sqrt(G / lp)
    assert small == pytest.approx(2 * math.pi * math.sqrt(lp / G), rel=1e-7)


def test_circulation_advances_one_turn_per_period():
    lp = 0.1
    mo = pendulum_motion(0.0, 25.0, lp, G, 0.0)
    omega = math.sqrt(G / lp)
    kappa = 25.0 / (2 * omega)
    turn = 2 * ellipk(1 / kappa**2) / (kappa * omega)  # phi/2 advances pi per 2K of u
    phi, w = evaluate(mo, turn)
    assert phi == pytest.approx(2 * math.pi, abs=1e-12) and w == pytest.approx(25.0, abs=1e-11)
