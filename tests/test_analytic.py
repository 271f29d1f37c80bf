"""The analytic engine against exact answers, invariants and an independent slow reference."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from test_control import exact_pendulum

from slipmj import GaitInit, ModelParams, RunSettings, simulate
from slipmj.analytic.scipy_reference import run_reference

G = 9.81
L0 = 1.0


def takeoff_position(step):
    """CoM at takeoff, from the record: the leg is at rest length along to_phi."""
    return (step.td_foot_x + L0 * math.sin(step.to_phi), L0 * math.cos(step.to_phi))


def flight_mask(traj, step):
    return (traj.t > step.to_t) & (traj.t < step.next_td_t)


def test_reference_gait_is_one_step_periodic_at_the_independent_value(reference_run):
    r = reference_run
    assert r.outcome == "completed" and r.n_steps == 100
    p = r.periodicity
    assert p.n == 1 and p.k_step_stable
    # Values an independent implementation of MODEL.md gives (issue 2).
    assert p.vx_mean == pytest.approx(1.317, abs=5e-4)
    assert p.ya_mean == pytest.approx(1.0079, abs=5e-5)
    assert p.energy == pytest.approx(0.5 * 80 * p.vx_mean**2 + 80 * G * p.ya_mean)
    assert p.corr_vx_lp is None  # eq. 7 applies to n > 1 only


def test_energy_is_conserved_over_100_steps(reference_run):
    r = reference_run
    assert r.energy_drift <= 1e-9
    e = r.trajectory.energy
    assert np.ptp(e) / e[0] <= 1e-9
    # At every apex, E = 1/2 M Vx^2 + M g y_a (Fig. 2) equals the start energy.
    vx, ya = r.column("apex_vx"), r.column("apex_y")
    np.testing.assert_allclose(0.5 * 80 * vx**2 + 80 * G * ya, e[0], rtol=1e-9)


def test_flight_is_the_exact_parabola(reference_run):
    traj = reference_run.trajectory
    for step in reference_run.steps[:10]:
        x0, y0 = takeoff_position(step)
        m = flight_mask(traj, step)
        dt = traj.t[m] - step.to_t
        np.testing.assert_allclose(traj.com[m, 0], x0 + step.to_vx * dt, atol=1e-12)
        np.testing.assert_allclose(traj.com[m, 1], y0 + step.to_vy * dt - 0.5 * G * dt**2,
                                   atol=1e-12)
        assert step.apex_t == pytest.approx(step.to_t + step.to_vy / G, abs=1e-12)
        assert step.apex_y == pytest.approx(y0 + step.to_vy**2 / (2 * G), abs=1e-12)


def test_flight_pendulums_follow_the_exact_solution(reference_run):
    """After takeoff the hind leg is the eq. 1 pendulum started from the eq. 4 state."""
    traj = reference_run.trajectory
    for step in reference_run.steps[:6]:
        m = flight_mask(traj, step)
        expected = exact_pendulum(step.to_phi, step.to_phidot, math.sqrt(G / step.lp),
                                  traj.t[m] - step.to_t)
        np.testing.assert_allclose(traj.phi[m, step.leg], expected, atol=1e-9)


def test_touchdown_is_from_above_and_exactly_on_the_ground(reference_run):
    traj = reference_run.trajectory
    for prev, step in zip(reference_run.steps[:10], reference_run.steps[1:11], strict=True):
        x0, y0 = takeoff_position(prev)
        dt = step.td_t - prev.to_t
        y_td = y0 + prev.to_vy * dt - 0.5 * G * dt**2
        assert y_td - L0 * math.cos(step.td_phi) == pytest.approx(0.0, abs=1e-11)
        assert step.td_foot_x == pytest.approx(x0 + prev.to_vx * dt - L0 * math.sin(step.td_phi),
                                               abs=1e-11)
        before = (traj.t < step.td_t) & (traj.t > step.td_t - 0.01)
        height = traj.com[before, 1] - L0 * np.cos(traj.phi[before, step.leg])
        assert np.all(height > 0) and np.all(np.diff(height) < 0)


def test_swinging_foot_below_ground_at_takeoff_must_rise_first(reference_run):
    """At takeoff the front foot is below the ground (it swings through it, Fig. 1). It must
    not land there: touchdown comes only after it has been above the ground."""
    traj = reference_run.trajectory
    checked = 0
    for step in reference_run.steps[:-1]:
        m = flight_mask(traj, step)
        front = 1 - step.leg
        height = traj.com[m, 1] - L0 * np.cos(traj.phi[m, front])
        if height[0] < 0:
            checked += 1
            assert np.any(height > 0)
            first_up = np.argmax(height > 0)
            assert np.all(height[first_up:] > 0)  # once above, it lands at the first crossing
    assert checked >= 3, "the premise (foot below ground at takeoff) should hold in this gait"


def test_event_times_match_a_tighter_tolerance_run(reference_init):
    loose = simulate(reference_init)
    tight = simulate(reference_init, settings=RunSettings(rtol=1e-14, atol=1e-14))
    for name in ("td_t", "to_t", "apex_t"):
        np.testing.assert_allclose(loose.column(name), tight.column(name), atol=1e-10, rtol=0)
    np.testing.assert_allclose(loose.column("apex_y"), tight.column("apex_y"), atol=1e-11)


def test_matches_independent_scipy_reference(reference_init):
    settings = RunSettings(steps=15)
    ours = simulate(reference_init, settings=settings)
    outcome, steps = run_reference(reference_init, settings=settings)
    assert outcome == ours.outcome == "completed"
    for name in ("td_t", "td_phi", "to_t", "to_vx", "to_vy", "to_phidot", "lp", "apex_t",
                 "apex_vx", "apex_y", "next_td_t"):
        np.testing.assert_allclose(ours.column(name), [s[name] for s in steps], atol=1e-9,
                                   err_msg=name)


# Start states that end early, found by a random search; each test checks the physical
# condition that defines the outcome, and that the independent reference agrees.
EARLY = {
    "fall": (GaitInit(speed=2.16, vy0=1.13, attack_deg=86.7, phi0=-0.71, lp0=0.8), {}),
    "no_apex": (GaitInit(speed=2.23, vy0=1.13, attack_deg=60.8, phi0=-0.54, lp0=0.97), {}),
    "backward": (GaitInit(speed=2.59, vy0=1.78, attack_deg=71.6, phi0=0.38, lp0=0.7), {}),
    "no_touchdown": (GaitInit(speed=1.91, vy0=0.16, attack_deg=57.3, phi0=0.28, lp0=0.59), {}),
    "no_compression": (GaitInit(speed=1.63, vy0=1.07, attack_deg=79.4, phi0=-0.56, lp0=0.83),
                       {}),
    "stance_timeout": (GaitInit(speed=1.2, vy0=0.8, attack_deg=82, phi0=0.2, lp0=0.15),
                       {"stance_timeout": 0.1}),
}


@pytest.mark.parametrize("outcome", list(EARLY))
def test_early_outcomes(outcome):
    init, extra = EARLY[outcome]
    settings = RunSettings(steps=20, **extra)
    r = simulate(init, settings=settings, sample_dt=1e-3)
    assert r.outcome == outcome
    ref_outcome, ref_steps = run_reference(init, settings=settings)
    assert ref_outcome == outcome and len(ref_steps) == len(r.steps)
    last = r.steps[-1]
    traj = r.trajectory
    assert traj.t[-1] == r.end_t
    y_end, (vx_end, vy_end) = traj.com[-1, 1], traj.com_vel[-1]
    if outcome == "fall":
        assert last.to_t is None and y_end == pytest.approx(0.0, abs=1e-12)
    elif outcome == "no_apex":
        assert last.to_vy <= 0 and last.lp is None and last.apex_t is None
        assert r.end_t == last.to_t
    elif outcome == "backward":
        assert last.apex_vx <= 0 and r.end_t == last.apex_t and last.next_td_t is None
    elif outcome == "no_touchdown":
        assert last.apex_t is not None and last.next_td_t is None
        assert y_end == pytest.approx(0.0, abs=1e-12)
    elif outcome == "no_compression":
        xr = traj.com[-1, 0] - last.td_foot_x
        assert xr * vx_end + y_end * vy_end >= 0 and last.to_t is None
    elif outcome == "stance_timeout":
        assert r.end_t == pytest.approx(0.1, abs=1e-15) and last.to_t is None
    assert r.periodicity.n == 0 and not r.periodicity.k_step_stable
    assert r.energy_drift <= 1e-9


def test_deterministic(reference_init):
    a = simulate(reference_init, steps=30, sample_dt=2e-3)
    b = simulate(reference_init, steps=30, sample_dt=2e-3)
    assert a.to_dict() == b.to_dict()
    np.testing.assert_array_equal(a.trajectory.com, b.trajectory.com)


def test_model_parameters_reach_the_engine(reference_init):
    """A stiffer leg shortens stance (the spring-mass half period scales as 1/sqrt(k))."""
    soft = simulate(reference_init, steps=1)
    stiff = simulate(reference_init, steps=1, params=ModelParams(stiffness=40_000.0))
    assert stiff.steps[0].stance_duration < soft.steps[0].stance_duration
    heavy = simulate(reference_init, steps=1,
                     params=ModelParams(mass=160.0, stiffness=40_000.0))
    # Same k/M: the same motion.
    assert heavy.steps[0].to_t == pytest.approx(soft.steps[0].to_t, abs=1e-12)


def test_result_json_shape(reference_init):
    r = simulate(reference_init, steps=3)
    d = r.to_dict()
    assert d["engine"] == "analytic" and d["outcome"] == "completed"
    assert set(d["params"]) == {"mass", "gravity", "stiffness", "rest_length"}
    assert set(d["init"]) == {"speed", "vy0", "attack_deg", "phi0", "lp0"}
    assert {"n", "vx_mean", "ya_mean", "energy", "corr_vx_lp", "eps_v", "eps_y",
            "window"} <= set(d["periodicity"])
    assert len(d["steps"]) == 3
    assert {"td_t", "td_phi", "to_t", "to_vy", "lp", "apex_t", "apex_vx",
            "apex_y"} <= set(d["steps"][0])
    assert dataclasses.asdict(r.init) == d["init"]


def test_periodic_stance_is_time_reversal_symmetric(reference_run):
    """SLIP stance is reversible: on the 1-step limit cycle the leg leaves the ground at the
    mirror angle of touchdown, with the mirror vertical speed (a closed-form consequence of
    reversibility, energy and equal apex heights)."""
    prev, last = reference_run.steps[-2], reference_run.steps[-1]
    vy_td = prev.to_vy - G * (last.td_t - prev.to_t)
    assert last.to_phi == pytest.approx(-last.td_phi, abs=1e-6)
    assert last.to_vy == pytest.approx(-vy_td, abs=1e-6)
    assert last.to_vx == pytest.approx(prev.to_vx, abs=1e-6)
