"""The swing motions (slipmj.swing) and each strategy's kernels, against hand-computed cases."""

import math

import numpy as np
import pytest

from slipmj.params import ParameterError
from slipmj.strategies import (
    RETURN_TIME,
    FixedAttack,
    Pendulum,
    Retraction,
    from_mapping,
)
from slipmj.strategies.base import H_FRONT, H_LP, H_PHI0, H_T, H_VY, N_H
from slipmj.strategies.dispatch import start_segment
from slipmj.strategies.dispatch import takeoff_segments as _takeoff_segments
from slipmj.swing import (
    SEG_N,
    blend_segment,
    evaluate_segment,
    hold_segment,
    pendulum_segment,
    ramp_segment,
    segment_angle_bounds,
    segment_max_rate,
)


def _state(t, vy, gravity, phi_hind, w_hind, phi_front, w_front, lp):
    """The kernels' (mp, hs) for a takeoff at t with vertical speed vy: leg 0 in front."""
    hs = np.full(N_H, math.nan)
    hs[H_T], hs[H_VY], hs[H_FRONT], hs[H_LP] = t, vy, 0.0, lp
    hs[H_PHI0:H_PHI0 + 4] = phi_front, w_front, phi_hind, w_hind
    return np.array([80.0, gravity, 20000.0, 1.0]), hs


def takeoff_segments(code, sp, t, vy, gravity, phi_to, w_to, phi_f, w_f, lp, front, hind):
    """The takeoff kernel for the leg leaving at (phi_to, w_to), the front one at (phi_f, w_f)."""
    mp, hs = _state(t, vy, gravity, phi_to, w_to, phi_f, w_f, lp)
    return _takeoff_segments(code, sp, mp, hs, front, hind)


def test_blend_meets_both_ends_with_zero_acceleration():
    seg = blend_segment(2.0, 0.15, 0.4, 3.0, -0.3)
    phi, rate, accel = evaluate_segment(seg, 2.0)
    assert (phi, rate, accel) == pytest.approx((0.4, 3.0, 0.0), abs=1e-12)
    phi, rate, accel = evaluate_segment(seg, 2.15 - 1e-12)
    assert (phi, rate, accel) == pytest.approx((-0.3, 0.0, 0.0), abs=1e-6)
    assert evaluate_segment(seg, 5.0) == (-0.3, 0.0, 0.0)  # held afterwards


def test_blend_rate_and_acceleration_are_the_derivatives():
    seg = blend_segment(0.0, 0.2, 0.3, -2.0, -0.4)
    h = 1e-6
    for t in (0.03, 0.1, 0.17):
        _, r0, a0 = evaluate_segment(seg, t)
        assert r0 == pytest.approx((evaluate_segment(seg, t + h)[0]
                                    - evaluate_segment(seg, t - h)[0]) / (2 * h), rel=1e-6)
        assert a0 == pytest.approx((evaluate_segment(seg, t + h)[1]
                                    - evaluate_segment(seg, t - h)[1]) / (2 * h), rel=1e-5)
        assert abs(r0) <= segment_max_rate(seg)


def test_ramp_holds_then_rotates_then_stops_at_vertical():
    phi_r = math.radians(66) - math.pi / 2
    omega = math.radians(50)
    seg = ramp_segment(phi_r, 1.0, omega, 0.0)
    assert evaluate_segment(seg, 0.5) == (phi_r, 0.0, 0.0)
    assert evaluate_segment(seg, 1.2) == pytest.approx((phi_r + 0.2 * omega, omega, 0.0))
    # 24 deg to vertical at 50 deg/s: vertical after 0.48 s, then held there.
    assert evaluate_segment(seg, 1.0 + 0.48 + 1e-9)[:2] == (0.0, 0.0)
    assert evaluate_segment(hold_segment(0.1), 7.0) == (0.1, 0.0, 0.0)


def test_fixed_attack_kernels():
    sp = FixedAttack(68).kernel_params(None)
    phi_a = math.radians(68) - math.pi / 2
    front, hind = np.zeros(SEG_N), np.zeros(SEG_N)
    lp = takeoff_segments(FixedAttack.code, sp, 1.0, 1.2, 9.81, 0.35, 2.0, -0.1, 0.5, 0.2,
                          front, hind)
    assert math.isnan(lp)
    assert evaluate_segment(front, 1.3) == (pytest.approx(phi_a), 0.0, 0.0)
    assert evaluate_segment(hind, 1.0)[:2] == pytest.approx((0.35, 2.0))  # continues the leg
    assert evaluate_segment(hind, 1.0 + RETURN_TIME)[0] == pytest.approx(phi_a)


def test_retraction_starts_rotating_at_the_exact_apex():
    sp = Retraction(70, 40).kernel_params(None)
    front, hind = np.zeros(SEG_N), np.zeros(SEG_N)
    takeoff_segments(Retraction.code, sp, 2.0, 0.981, 9.81, 0.3, 1.0, 0.0, 0.0, math.nan,
                     front, hind)
    t_apex = 2.0 + 0.981 / 9.81
    phi_r = math.radians(70) - math.pi / 2
    assert evaluate_segment(front, t_apex - 1e-9)[0] == pytest.approx(phi_r)
    assert evaluate_segment(front, t_apex + 0.05)[0] == pytest.approx(
        phi_r + 0.05 * math.radians(40))


def test_pendulum_kernel_is_eq5():
    sp = Pendulum(lp0=0.15, vy_ref=0.8).kernel_params(None)
    front, hind = np.zeros(SEG_N), np.zeros(SEG_N)
    lp = takeoff_segments(Pendulum.code, sp, 0.0, 1.0, 9.81, 0.3, 1.0, -0.2, 0.4, 0.15,
                          front, hind)
    assert lp == pytest.approx(0.15 * math.sqrt(1.0 / 0.8))
    assert evaluate_segment(front, 0.0)[:2] == pytest.approx((-0.2, 0.4))  # no jump
    fixed = Pendulum(adapt=False, lp0=0.15).kernel_params(None)
    assert takeoff_segments(Pendulum.code, fixed, 0.0, 1.0, 9.81, 0.3, 1.0, -0.2, 0.4, 0.15,
                            front, hind) == 0.15


def test_start_segments():
    sp = FixedAttack(60).kernel_params(None)
    mp, hs = _state(0.0, 0.0, 9.81, 0.0, 0.0, 0.0, 0.0, math.nan)
    seg = start_segment(FixedAttack.code, sp, mp, hs, 0, True)
    assert evaluate_segment(seg, 0.3)[0] == pytest.approx(math.radians(-30))


@pytest.mark.parametrize(("make", "match"), [
    (lambda: FixedAttack(0), "attack_deg must be in \\(0, 90\\) deg, got 0"),
    (lambda: FixedAttack(90), "attack_deg"),
    (lambda: FixedAttack(float("nan")), "attack_deg must be finite"),
    (lambda: Retraction(70, -1), "omega_deg_s must be >= 0 deg/s, got -1"),
    (lambda: Retraction(70, float("inf")), "omega_deg_s must be finite"),
    (lambda: Pendulum(adapt="yes"), "adapt must be true or false"),
    (lambda: Pendulum(lp0=-0.1), "lp0 must be > 0 m"),
    (lambda: from_mapping({"name": "hop"}), "name in \\[strategy\\] must be one of"),
    (lambda: from_mapping({"name": "fixed-attack", "omega_deg_s": 3}), "unknown key"),
])
def test_bad_strategy_parameters_are_refused(make, match):
    with pytest.raises(ParameterError, match=match):
        make()


def test_strategy_from_a_toml_table():
    assert from_mapping({"name": "retraction", "alpha_r_deg": 66, "omega_deg_s": 20}) == \
        Retraction(66, 20)
    assert from_mapping({"name": "pendulum", "adapt": False}) == Pendulum(adapt=False)


def _kinds_of_segment(rng):
    """Random segments of every built-in kind, pendulums librating and circulating."""
    for _ in range(40):
        yield pendulum_segment(rng.uniform(-1.5, 1.5), rng.uniform(-14.0, 14.0),
                               rng.uniform(0.08, 0.3), 9.81, rng.uniform(-0.2, 0.2))
    yield hold_segment(0.3)
    yield blend_segment(0.0, 0.15, 0.4, 3.0, -0.3)
    yield ramp_segment(-0.4, 0.05, math.radians(50), 0.0)


def test_angle_bounds_hold_the_motion_everywhere():
    """segment_angle_bounds, which lets the flight scan skip evaluating the swing, is a proof:
    from (phi, phi') at any t0, the angle at any t lies inside it (sampled densely), and it
    is narrow for a pendulum over a scan interval (second order in t - t0)."""
    rng = np.random.default_rng(5)
    for seg in _kinds_of_segment(rng):
        for t0 in rng.uniform(-0.1, 0.5, 6):
            phi0, rate0, _ = evaluate_segment(seg, t0)
            for t in t0 + np.linspace(-0.3, 0.3, 61):
                lo, hi = segment_angle_bounds(seg, t0, phi0, rate0, t)
                phi = evaluate_segment(seg, t)[0]
                assert lo - 1e-12 <= phi <= hi + 1e-12, (seg[0], t0, t, lo, phi, hi)
    seg = pendulum_segment(0.3, -4.0, 0.15, 9.81, 0.0)
    lo, hi = segment_angle_bounds(seg, 0.0, 0.3, -4.0, 0.01)
    assert hi - lo == pytest.approx(9.81 / 0.15 * 0.01**2)  # (g / l_p) dt^2, not 2 |phi'|max dt


def test_a_rules_own_motion_gets_no_angle_bound():
    seg = np.zeros(SEG_N)
    seg[0] = 4.0  # SEG_CUSTOM: its rate bound is the rule's word, not checked
    assert segment_angle_bounds(seg, 0.0, 0.1, 0.0, 0.01) == (-math.inf, math.inf)
