"""Gait analysis on synthetic sequences with known answers, and Appendix A."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slipmj import ModelParams, RunSettings
from slipmj.analysis import (
    find_period,
    fixed_point,
    pearson,
    periodicity,
    polynomial,
    recurrence,
    root_bracket,
)

K = 100
OPTS = dict(max_period=10, window=20, eps_v=1e-3, eps_y=1e-3)


def sequence(pattern_v, pattern_y, k=K):
    reps = k // len(pattern_v) + 1
    return np.tile(pattern_v, reps)[:k], np.tile(pattern_y, reps)[:k]


@pytest.mark.parametrize(("pattern", "n"), [
    ([1.3], 1), ([1.2, 1.4], 2), ([1.2, 1.5, 1.35], 3), ([1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7], 7),
    ([1.0 + 0.01 * i for i in range(10)], 10), ([1.0 + 0.01 * i for i in range(11)], 0),
])
def test_period_of_exact_patterns(pattern, n):
    vx, ya = sequence(pattern, [1.0 + 0.1 * p for p in pattern])
    assert find_period(vx, ya, **OPTS) == n


def test_no_period_in_a_drifting_sequence():
    vx = np.linspace(1.0, 2.0, K)
    assert find_period(vx, np.ones(K), **OPTS) == 0


def test_noise_inside_eps_is_periodic_outside_is_not():
    rng = np.random.default_rng(0)
    vx, ya = sequence([1.2, 1.5, 1.35], [1.0, 1.05, 1.02])
    small = rng.uniform(-4e-4, 4e-4, size=(2, K))  # pairwise differences < 8e-4 < eps
    assert find_period(vx + small[0], ya + small[1], **OPTS) == 3
    big = rng.uniform(-2e-3, 2e-3, size=K)
    assert find_period(vx + big, ya, **OPTS) == 0
    # Only the last window counts: an early transient does not matter.
    vx_t = vx.copy()
    vx_t[:50] += rng.uniform(-0.1, 0.1, 50)
    assert find_period(vx_t, ya, **OPTS) == 3


def test_speed_and_height_must_both_repeat():
    vx, _ = sequence([1.3], [1.0])
    _, ya = sequence([1.0, 1.1], [1.0, 1.1])
    assert find_period(vx, ya, **OPTS) == 2  # period 1 in Vx alone is not enough


def test_missing_apex_and_too_short_sequences_are_not_periodic():
    vx, ya = sequence([1.3], [1.0])
    vx[-5] = np.nan
    assert find_period(vx, ya, **OPTS) == 0
    vx, ya = sequence([1.3], [1.0], k=20)  # window 20 needs 21 apexes for n = 1
    assert find_period(vx, ya, **OPTS) == 0
    assert find_period(*sequence([1.3], [1.0], k=21), **OPTS) == 1


def test_periodicity_means_energy_and_correlation():
    vx, ya = sequence([1.2, 1.5, 1.35], [1.1, 1.0, 1.05])
    lp = np.tile([0.2, 0.12, 0.16], 34)[:K]  # longer pendulum with slower speed: corr = -1
    settings = RunSettings(max_period=10)
    p = periodicity(vx, ya, lp, completed=True, params=ModelParams(), settings=settings)
    assert p.n == 3
    assert p.vx_mean == pytest.approx(np.mean([1.2, 1.5, 1.35]))
    assert p.ya_mean == pytest.approx(np.mean([1.1, 1.0, 1.05]))
    assert p.energy == pytest.approx(0.5 * 80 * p.vx_mean**2 + 80 * 9.81 * p.ya_mean)
    assert p.corr_vx_lp == pytest.approx(-1.0)
    assert (p.eps_v, p.eps_y, p.window) == (1e-3, 1e-3, 20)
    not_done = periodicity(vx, ya, lp, completed=False, params=ModelParams(), settings=settings)
    assert not_done.n == 0 and not_done.vx_mean is None and not not_done.k_step_stable


def test_pearson_is_eq7():
    a = np.array([1.0, 2.0, 4.0, 3.0])
    b = np.array([2.0, 1.0, 0.5, 1.5])
    assert pearson(a, b) == pytest.approx(np.corrcoef(a, b)[0, 1])
    assert pearson(a, np.ones(4)) is None  # undefined for a constant sequence


@pytest.mark.parametrize("v1", [0.3, 0.6, 0.9, 1.2, 1.35])
def test_polynomial_at_v0_is_eq14(v1):
    v0 = 0.8
    assert polynomial(v0, v0, v1) == pytest.approx((v1**2 - v0**2) * (v1**2 - 3 * v0**2))
    beta = v1**2 - v0**2
    if beta > 0:  # eq. 15
        a2 = v0 + math.sqrt(beta)
        assert polynomial(a2, v0, v1) == pytest.approx(3 * math.sqrt(beta) * v0**3
                                                       + 4 * beta * v0**2)


@pytest.mark.parametrize("v1", [0.7, 0.8, 1.0, 1.2, 1.35])
def test_recurrence_converges_below_sqrt3_bound(v1):
    v0 = 0.8
    assert v1 < math.sqrt(3) * v0
    v = recurrence(v0, v1, 400)
    a = fixed_point(v0, v1)
    assert a is not None
    assert v[-1] == pytest.approx(a, abs=1e-9)
    lo, hi = root_bracket(v0, v1)
    assert lo - 1e-12 <= a <= hi + 1e-12
    assert polynomial(a, v0, v1) == pytest.approx(0.0, abs=1e-9)
    # A is a fixed point of eq. 12 itself, not only of the squared polynomial.
    assert a**2 == pytest.approx((v1**2 - v0**2) + math.sqrt(v0**3 * a))


def test_recurrence_collapses_for_a_first_takeoff_far_below_v0():
    """The sqrt(3) bound of Appendix A is one-sided: with v1 well below v0 the right-hand side
    of eq. 12 turns negative within a few steps (no real takeoff speed) and P has no positive
    real root."""
    v = recurrence(0.8, 0.5, 50)
    assert np.isnan(v[-1]) and np.all(np.diff(v[~np.isnan(v)]) < 0)
    assert fixed_point(0.8, 0.5) is None
