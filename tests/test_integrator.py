"""The stance integrator: Hairer's tableau, 8th order, and event location to 1e-13 s."""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate._ivp import dop853_coefficients as scipy_tableau

from slipmj.analytic import dop853_tableau as tableau
from slipmj.analytic.dynamics import (
    GUARD_FALL,
    GUARD_TAKEOFF,
    P_FOOT_X,
    P_FOOT_Y,
    P_GRAVITY,
    P_K_OVER_M,
    P_REST,
    guard,
    rhs,
    stance_params,
)
from slipmj.analytic.integrator import (
    WORK_ROWS,
    dop853_step,
    next_iterate,
)
from slipmj.analytic.stance import (
    ACCEPTED,
    IO_DT,
    IO_EVENT,
    IO_H,
    IO_LEG,
    LOCATING,
    N_IO,
    N_W,
    W_F,
    W_F1,
    W_S,
    W_S1,
    location_step,
    step_taken,
)

P = stance_params(80.0, 9.81, 20_000.0, 1.0, 0.0, 0.0)
A82 = math.radians(82.0)
S0 = np.array([-math.cos(A82), math.sin(A82), 1.2, -0.8])  # the reference gait's touchdown


def test_tableau_is_scipys_dop853():
    n = tableau.N_STAGES
    np.testing.assert_array_equal(tableau.A, scipy_tableau.A[:n, :n])
    np.testing.assert_array_equal(tableau.B, scipy_tableau.B)
    np.testing.assert_array_equal(tableau.E3, scipy_tableau.E3)
    np.testing.assert_array_equal(tableau.E5, scipy_tableau.E5)


def _step(s, h):
    f, out, f_out = np.empty(4), np.empty(4), np.empty(4)
    rhs(s, P, f)
    dop853_step(s, f, h, P, np.empty((WORK_ROWS, 4)), out, f_out, 1e-12, 1e-12)
    return out


def _fine(s, h, n=2000):
    for _ in range(n):
        s = _step(s, h / n)
    return s


def test_step_is_scipys_dop853_step():
    """The compiled step gives SciPy's DOP853 step (same tableau, same arithmetic order)."""
    from scipy.integrate._ivp.rk import rk_step

    def fun(_t, s):
        out = np.empty(4)
        rhs(np.asarray(s, dtype=float), P, out)
        return out

    n = tableau.N_STAGES
    for h in (0.04, 0.01, 1e-4):
        expected, _ = rk_step(fun, 0.0, S0, fun(0.0, S0), h, scipy_tableau.A[:n, :n],
                              scipy_tableau.B, scipy_tableau.C[:n], np.empty((n + 1, 4)))
        np.testing.assert_allclose(_step(S0, h), expected, rtol=0, atol=1e-15)


def test_step_error_falls_steeply_with_the_step():
    """High order: halving the step cuts the local error by well over 2^7 (here ~270-420)."""
    errors = [np.max(np.abs(_step(S0, h) - _fine(S0, h))) for h in (0.08, 0.04, 0.02)]
    assert errors[0] / errors[1] > 2**7.5 and errors[1] / errors[2] > 2**7.5
    assert errors[2] < 1e-11


def _accepted_step(s, h):
    """A stance's step of h from s, events located, as a stance takes it (slipmj.analytic.stance:
    the step accepted, then the root search's steps): (what it came to, the root search's
    steps, the workspace's 4-vectors, the mailbox). The ground is flat at y = 0."""
    p = P.copy()
    vecs, io, k = np.zeros((N_W, 4)), np.zeros(N_IO), np.empty((WORK_ROWS, 4))
    vecs[W_S] = s
    rhs(s, p, vecs[W_F])
    io[IO_H], io[IO_LEG] = h, math.hypot(s[0], s[1])
    err = dop853_step(vecs[W_S], vecs[W_F], h, p, k, vecs[W_S1], vecs[W_F1], 1e-12, 1e-12)
    taken, evaluations = step_taken(err, vecs, p, np.zeros(0), np.zeros(1), io), 0
    while taken == LOCATING:
        dop853_step(vecs[W_S], vecs[W_F], io[IO_H], p, k, vecs[W_S1], vecs[W_F1], 1.0, 1.0)
        taken, evaluations = location_step(vecs, p, io), evaluations + 1
    return taken, evaluations, vecs, io


def test_takeoff_located_to_the_tolerance():
    # Integrate close to takeoff with small steps, then locate it inside one 5 ms step, as a
    # stance does (slipmj.analytic.stance: the step accepted, then the root search's steps).
    s, h = S0.copy(), 1e-3
    while True:
        nxt = _step(s, h)
        if guard(GUARD_TAKEOFF, nxt, P) >= 0.0 and guard(GUARD_TAKEOFF, s, P) < 0.0:
            break
        s = nxt
    taken, evaluations, vecs, io = _accepted_step(s, h)
    assert taken == ACCEPTED and io[IO_EVENT] == GUARD_TAKEOFF and 2 <= evaluations <= 9
    dt, out = io[IO_DT], vecs[W_S1]
    assert 0.0 < dt < h
    assert out.tobytes() == _step(s, dt).tobytes()  # the event's state: one step of dt from s
    rate = ((out[0]) * out[2] + out[1] * out[3]) / math.hypot(out[0], out[1])
    # |l - l0| / l' is the distance in time to the root: within 1e-13 s
    assert abs(guard(GUARD_TAKEOFF, out, P)) / rate < 1e-13


def test_a_fall_at_the_steps_start_is_located_there_without_a_step():
    """The CoM on the ground at a step's start, moving down: the root search's first iterate
    is the start itself (the secant's guess is 0), whose state needs no step: the fall is at
    dt = 0, in the start's state."""
    s = np.array([-0.9, 0.0, 0.5, -1.0])  # (the spring compressed: no takeoff in the step)
    taken, evaluations, vecs, io = _accepted_step(s, 1e-3)
    assert taken == ACCEPTED and io[IO_EVENT] == GUARD_FALL and evaluations == 0
    assert io[IO_DT] == 0.0 and vecs[W_S1].tobytes() == s.tobytes()


def test_unrolled_step_is_the_loops_to_the_last_bit():
    """The generated 4-state step (scripts/gen_dop853_unrolled.py) against the loop form, on
    random stance states and step lengths: the same solution, derivative and error norm."""
    from slipmj.analytic.dop853_unrolled import dop853_step4
    from slipmj.analytic.integrator import dop853_step_loops

    rng = np.random.default_rng(21)
    k1, k2 = np.empty((WORK_ROWS, 4)), np.empty((WORK_ROWS, 4))
    for _ in range(2000):
        s = rng.uniform([-0.6, 0.5, -4.0, -4.0], [0.6, 1.0, 4.0, 4.0])
        h = 10.0 ** rng.uniform(-7.0, -1.0)
        f = np.empty(4)
        rhs(s, P, f)
        a, fa, b, fb = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
        err_loops = dop853_step_loops(s, f, h, P, k1, a, fa, 1e-12, 1e-12)
        err, *out = dop853_step4(*s, *f, h, P[P_FOOT_X], P[P_FOOT_Y], P[P_K_OVER_M],
                                 P[P_REST], P[P_GRAVITY], 1e-12, 1e-12)
        assert err == err_loops
        assert a.tobytes() == np.array(out[:4]).tobytes()
        assert fa.tobytes() == np.array(out[4:]).tobytes()
        err_step = dop853_step(s, f, h, P, k2, b, fb, 1e-12, 1e-12)  # (the dispatching step)
        assert err_step == err and a.tobytes() == b.tobytes() and fa.tobytes() == fb.tobytes()


def test_a_converged_newton_step_ends_the_root_search():
    """At the root Newton's step falls below rounding and lands on the iterate itself, the
    bracket's end: the search is over (NaN), not a reason to bisect on to the tolerance."""
    c = 2.68965177395029
    assert math.isnan(next_iterate(c, -1e-17, -1.3, c - 4e-3, c))
    assert math.isnan(next_iterate(c, 1e-14, 0.5, c - 1.0, c + 1.0))  # step 2e-14 s
    assert next_iterate(c, 1e-3, 0.5, c - 1.0, c + 1.0) == c - 2e-3  # Newton, inside
    a = c - 1e-3
    assert next_iterate(c, 1e-3, 0.5, a, c) == 0.5 * (a + c)  # would leave: bisect
    assert next_iterate(c, 1e-3, 0.0, a, c) == 0.5 * (a + c)  # no slope: bisect

