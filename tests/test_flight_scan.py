"""The flight scan's shortcut: on flat (and footfall) ground the engine skips evaluating the
swing motion at scan points where the front foot is surely on one side of the ground
(engine._foot_side). Skipping must change nothing: not a touchdown, not a bit."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from slipmj.analytic import engine
from slipmj.analytic.batch import gait_start
from slipmj.analytic.integrator import EVENT_TIME_TOL
from slipmj.params import ModelParams, RunSettings
from slipmj.strategies import FixedAttack, Retraction, SpeedFeedback, check
from slipmj.strategies.base import N_H, N_MP
from slipmj.strategies.compiled import _Binding
from slipmj.sweep.grid import parse_grid
from slipmj.swing import SEG_N, evaluate_segment, pendulum_segment

G, REST = 9.81, 1.0


def _random_flight(rng) -> tuple[np.ndarray, np.ndarray]:
    """A flight's start (x, y, vx, vy) and a front leg's pendulum swing, drawn at random."""
    com0 = np.array([0.0, rng.uniform(0.85, 1.05), rng.uniform(0.5, 5.0),
                     rng.uniform(0.05, 1.5)])
    seg = pendulum_segment(rng.uniform(-0.6, 0.6), rng.uniform(-8.0, 8.0),
                           rng.uniform(0.1, 0.25), G, 0.0)
    return com0, seg


def test_a_sure_side_is_the_side_the_foot_is_on():
    """Random flights and swings: whenever _foot_side is sure, _foot's own height (the value
    the scan would compare) is on that side of the ground, to the bit."""
    rng = np.random.default_rng(11)
    sure = 0
    for _ in range(300):
        com0, seg = _random_flight(rng)
        level = rng.uniform(-0.05, 0.05)
        t_known = rng.uniform(0.0, 0.2)
        phi_k, rate_k, _ = evaluate_segment(seg, t_known)
        for t in t_known + rng.uniform(0.0, 0.08, 20):
            side = engine._foot_side(t, 0.0, com0, seg, G, REST, level, t_known, phi_k, rate_k)
            y = engine._foot(t, 0.0, com0, seg, G, REST)[1]
            if side > 0:
                assert y - level > 0.0
            elif side < 0:
                assert y - level <= 0.0
            sure += side != 0
    assert sure > 2000  # (it is sure most of the time, or it would save nothing)


def test_cosine_bounds_hold_and_are_tight():
    """_cos_range's bounds on cos over [lo, hi] contain cos at every point of the interval,
    inside [-1, 1] rad (Taylor polynomials) and outside it (cos itself), and in [-1, 1] are
    within 3e-7 of the true extremes."""
    rng = np.random.default_rng(5)
    for _ in range(3000):
        centre = rng.choice([rng.uniform(-1.0, 1.0), rng.uniform(-8.0, 8.0)])
        lo = centre - rng.uniform(0.0, 0.4)
        hi = centre + rng.uniform(0.0, 0.4)
        below, above = engine._cos_range(lo, hi)
        c = np.cos(np.linspace(lo, hi, 401))
        assert below <= c.min() and c.max() <= above
        if -1.0 <= lo and hi <= 1.0:
            true_max = 1.0 if lo <= 0.0 <= hi else max(math.cos(lo), math.cos(hi))
            assert above - true_max < 3e-7
            assert min(math.cos(lo), math.cos(hi)) - below < 3e-9
    assert engine._cos_range(math.nan, math.nan) == (-1.0, 1.0)
    assert engine._cos_range(0.0, 4.0) == (-1.0, 1.0)  # wider than pi: no bound


@njit(cache=True)
def _never_sure(t, t0, com0, seg, g, rest, level, t_known, phi_known, rate_known):
    return 0


def _engine_without_shortcut():
    """run_hybrid compiled with _foot_side answering "not sure" everywhere: the scan of
    before the shortcut, evaluating the motion at every scan point."""
    binding = _Binding("test-no-scan-shortcut", (__file__,))
    binding.replace = {engine._foot_side: _never_sure}
    return binding.rebind(engine.run_hybrid)


def test_skipping_scan_points_changes_no_bit():
    """Grid points of the paper's box under every built-in rule, on flat ground and on
    footfalls: the records, end state and outcome of the engine with the shortcut are those
    of the engine without it, to the last bit."""
    slow = _engine_without_shortcut()
    grid = parse_grid({"speed": {"low": 0.5, "high": 2.5}, "vy0": {"low": 0.1, "high": 1.5},
                       "attack_deg": {"low": 60.0, "high": 89.9},
                       "phi0": {"low": -0.6, "high": 0.6}, "lp0": {"low": 0.1, "high": 0.25},
                       "sample": {"method": "sobol", "count": 256, "seed": 3}})
    p, s = ModelParams(), RunSettings()
    rules = [check(None), FixedAttack(78.0), Retraction(70.0, 50.0), SpeedFeedback(78.0, 3.0, 1.5)]
    flat, footfalls = np.array([0.0]), np.array([0.0, 0.01, -0.01, 0.02, -0.015, 0.0])
    state, segs = np.empty(engine.N_ST), np.empty((2, SEG_N))
    mp, hs = np.empty(N_MP), np.empty(N_H)
    compared = 0
    for rule in rules:
        sp, lps = _kernel_rows(rule, grid.points())
        for i, (speed, vy0, attack, phi0, _lp0) in enumerate(grid.points()):
            for levels in (flat, footfalls):
                gait_start(rule.code, sp[i], lps[i], G, REST, speed, vy0, attack, phi0, 0.0,
                           state, segs, mp, hs)
                args = (p.mass, G, p.stiffness, REST, rule.code, sp[i], np.zeros(0), levels,
                        state, segs, 30, 0, s.stance_timeout, s.rtol, s.atol, 0.004, 100_000)
                fast, ref = engine.run_hybrid(*args), slow(*args)
                assert fast[0] == ref[0]
                for a, b in zip(fast[1:], ref[1:], strict=True):
                    assert np.asarray(a).tobytes() == np.asarray(b).tobytes()
                compared += 1
    assert compared == 2 * len(rules) * 256


def _kernel_rows(rule, points):
    from slipmj.analytic import _gait_kernel_rows

    return _gait_kernel_rows(rule, points)


def test_the_shortcut_is_sure_only_with_a_margin():
    """At the ground itself (foot height exactly the level) it is never sure."""
    seg = pendulum_segment(0.0, 0.0, 0.15, G, 0.0)  # hangs straight down, at rest
    com0 = np.array([0.0, REST, 1.0, 0.0])  # the foot exactly on the ground at t = 0
    assert engine._foot_side(0.0, 0.0, com0, seg, G, REST, 0.0, 0.0, 0.0, 0.0) == 0
    assert engine._foot_side(0.0, 0.0, com0, seg, G, REST, -1e-6, 0.0, 0.0, 0.0) == 1
    assert engine._foot_side(0.0, 0.0, com0, seg, G, REST, 1e-6, 0.0, 0.0, 0.0) == -1
    assert math.isfinite(engine.SIDE_MARGIN) and engine.SIDE_MARGIN > 0


def test_a_touchdown_is_found_in_a_few_foot_evaluations(monkeypatch):
    """Random flights and swings: the landing time is the root to the tolerance, found in
    Newton's handful of evaluations of the foot (the search once bisected on after
    converging: up to 38 evaluations a landing on these flights, 14 on average on the grid)."""
    calls = []
    foot = engine._foot

    def counted(*args):
        calls.append(args[0])
        return foot(*args)

    rng = np.random.default_rng(5)
    worst = landings = 0
    for _ in range(200):
        com0, seg = _random_flight(rng)
        ts = np.arange(0.0, 1.0, 0.01)
        ys = np.array([foot(t, 0.0, com0, seg, G, REST)[1] for t in ts])
        below = np.flatnonzero((ys[:-1] > 0.0) & (ys[1:] <= 0.0))
        if below.size == 0:
            continue
        ta, tb = ts[below[0]], ts[below[0] + 1]
        calls.clear()
        monkeypatch.setattr(engine, "_foot", counted)
        t = engine._foot_root.py_func(ta, tb, 0.0, True, 0.0, com0, seg, G, REST)
        monkeypatch.undo()
        worst = max(worst, len(calls))
        landings += 1
        _, y, _, vy, _, _ = foot(t, 0.0, com0, seg, G, REST)
        assert ta <= t <= tb
        assert abs(y) <= abs(vy) * EVENT_TIME_TOL + 1e-15  # within the tolerance in time
    assert landings > 100 and worst <= 9
