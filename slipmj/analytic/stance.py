"""A stance of the hybrid loop, one integrator step at a time, for whoever takes the steps.

The engine runs a run to its next touchdown (:func:`slipmj.analytic.engine.advance_run`) and
returns with the stance's start in the run's mailbox ``io`` (the ``IO_*`` slots) and its
workspace; the caller then takes the stance's DOP853 steps: ``run_hybrid_into`` one at a time,
the sweep batch those of LANES runs side by side (:mod:`slipmj.analytic.lanes`,
``slipmj.analytic.batch.run_range``). Between the steps both call the same three functions,
so a run makes the same steps to the bit either way: :func:`next_step` (the step's length,
or the end of the stance's work), :func:`step_taken` (the error control, and the takeoff or
fall located inside an accepted step) and :func:`step_accepted` (on to the step's end: the
energy check and the stance's end).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from slipmj.analytic.dynamics import (
    GUARD_FALL,
    GUARD_TAKEOFF,
    P_GROUND,
    guard,
    guard_rate,
    leg_length,
    takeoff_guard,
)
from slipmj.analytic.ground import height
from slipmj.analytic.integrator import EVENT_TIME_TOL, copy_into, next_iterate, step_factor
from slipmj.mechanics import energy
from slipmj.outcomes import FALL, INTEGRATION_FAILED, STANCE_TIMEOUT, STEP_LIMIT

# A run's mailbox: the stance's state between its steps (time, step length, the limits, the
# stance leg's length, the energy check), the error norm of the step taken and what it found,
# the rest of the hybrid loop's state while it waits (slipmj.analytic.engine.advance_run: 1 in
# IO_RESUME), and how the run ended.
(IO_T, IO_H, IO_T_LIMIT, IO_WORK, IO_LEG, IO_E0, IO_DRIFT, IO_END, IO_ERR, IO_H_NEXT, IO_DT,
 IO_EVENT, IO_LEG1, IO_STANCE, IO_FRONT, IO_LP, IO_ROW, IO_NXT, IO_N_SMP, IO_I_NEXT,
 IO_RESUME, IO_OUTCOME, IO_ROWS) = range(23)
# An event being located inside an accepted step of length IO_STEP: the guard (IO_KIND), its
# bracket and iterate (Newton's method on the step length), the evaluations
# made, and the takeoff guard at the step's ends when a takeoff is to be located after a fall.
(IO_LOCATING, IO_STEP, IO_KIND, IO_A, IO_B, IO_C, IO_EVALS, IO_TAKEOFF_TOO, IO_G0, IO_G1) = \
    range(23, 33)
N_IO = 33
STANCE_GOES_ON = -1.0  # io[IO_END] while the stance lasts; then -2 (takeoff) or an outcome
TAKEOFF = -2.0
REJECTED, ACCEPTED, FAILED, LOCATING = range(4)  # what step_taken found
LOCATE_EVALS = 100  # most evaluations of one event's root search

# Rows of a workspace's 4-vectors (see engine.new_workspace).
(W_S, W_F, W_S1, W_F1, W_SE, W_FE, W_SE2, W_FE2, W_COM0, W_COM, W_LEGS) = range(11)
N_W = 11
MIN_STEP = 1e-14  # s, below this the integration has failed


@njit(cache=True, _nrt=False)
def next_step(io: np.ndarray, work_limit: int) -> bool:
    """The next step's length into io[IO_H], or False (the stance ends with step_limit) once
    the stance has made ``work_limit`` tries."""
    io[IO_WORK] += 1.0
    if io[IO_WORK] > work_limit:
        io[IO_END] = STEP_LIMIT
        return False
    io[IO_H] = min(io[IO_H], io[IO_T_LIMIT] - io[IO_T])
    return True


@njit(cache=True, _nrt=False)
def step_taken(err: float, vecs: np.ndarray, p: np.ndarray, edges: np.ndarray,
               ground: np.ndarray, io: np.ndarray) -> int:
    """What the step of io[IO_H] from vecs[W_S] into vecs[W_S1], with error norm ``err``,
    comes to: REJECTED (io[IO_H] shrunk for another try), FAILED (too short a step: the stance
    ends with integration_failed), ACCEPTED (io's IO_DT, IO_EVENT, IO_H_NEXT and IO_LEG1 set),
    or LOCATING: the step passed a takeoff or a fall, whose time Newton's method finds with
    further steps from vecs[W_S], each of io[IO_H] (rtol = atol = 1: their error norm is not
    used) and followed by :func:`location_step`, until that returns ACCEPTED with the event's
    state in vecs[W_S1]."""
    h = io[IO_H]
    if not err <= 1.0:  # also NaN: an overflowing state is a failed step
        h *= step_factor(err) if err == err else 0.2
        io[IO_H] = h
        if h < MIN_STEP:
            io[IO_END] = INTEGRATION_FAILED
            return FAILED
        return REJECTED
    s, s1 = vecs[W_S], vecs[W_S1]
    io[IO_H_NEXT] = h * step_factor(err)
    io[IO_DT], io[IO_EVENT] = h, -1.0
    leg1 = leg_length(s1, p)
    io[IO_LEG1] = leg1
    g0, g1 = takeoff_guard(io[IO_LEG], p), takeoff_guard(leg1, p)
    # The fall guard compares y with the ground under the CoM at the step's end.
    p[P_GROUND] = height(edges, ground, s1[0])
    fall = s1[1] - p[P_GROUND] <= 0.0
    takeoff = g0 < 0.0 and g1 >= 0.0
    if not (fall or takeoff):
        return ACCEPTED
    io[IO_STEP], io[IO_TAKEOFF_TOO], io[IO_G0], io[IO_G1] = h, takeoff and fall, g0, g1
    if fall:  # (the fall first, then the takeoff: the earlier of the two is the event)
        _locate(GUARD_FALL, s[1] - p[P_GROUND], s1[1] - p[P_GROUND], io)
    else:
        _locate(GUARD_TAKEOFF, g0, g1, io)
    return LOCATING if _needs_step(vecs, io) else location_step(vecs, p, io)


@njit(cache=True, _nrt=False)
def _locate(kind: int, g0: float, g1: float, io: np.ndarray) -> None:
    """Start the root search of guard ``kind``, g0 and g1 at the step's ends: the secant's
    guess in the bracket (0, step)."""
    step = io[IO_STEP]
    io[IO_KIND], io[IO_A], io[IO_B], io[IO_EVALS] = kind, 0.0, step, 0.0
    io[IO_C] = g0 * step / (g0 - g1)


@njit(cache=True, _nrt=False)
def _needs_step(vecs: np.ndarray, io: np.ndarray) -> bool:
    """Whether the root search's iterate io[IO_C] needs a step (io[IO_H] is then its length);
    an iterate at the step's start needs none: its state, vecs[W_S], is copied to W_S1."""
    if io[IO_C] != 0.0:
        io[IO_H] = io[IO_C]
        io[IO_LOCATING] = 1.0
        return True
    copy_into(vecs[W_S1], vecs[W_S])
    copy_into(vecs[W_F1], vecs[W_F])
    return False


@njit(cache=True, _nrt=False)
def location_step(vecs: np.ndarray, p: np.ndarray, io: np.ndarray) -> int:
    """One iteration of the root search step_taken started, the state at its iterate io[IO_C]
    in vecs[W_S1] (and W_F1), and the iterations after it that need no step. Newton's method
    on the step length, with the guard's exact time derivative from the flow, starts from the
    secant guess and is kept inside a shrinking bracket (bisection where Newton would leave
    it, integrator.next_iterate), so it converges quadratically and cannot diverge; the
    fall's candidate is kept in W_SE (W_FE), the takeoff's in W_SE2 (W_FE2). Returns LOCATING
    for another evaluation, or ACCEPTED once the event is found: the earlier of the two, its
    state in vecs[W_S1] and its time in io[IO_DT], within EVENT_TIME_TOL of the root."""
    while True:
        kind = int(io[IO_KIND])
        fall = kind == GUARD_FALL
        out, f_out = (vecs[W_SE], vecs[W_FE]) if fall else (vecs[W_SE2], vecs[W_FE2])
        copy_into(out, vecs[W_S1])
        copy_into(f_out, vecs[W_F1])
        c, a, b = io[IO_C], io[IO_A], io[IO_B]
        gc = guard(kind, out, p)
        if (gc <= 0.0) if fall else (gc >= 0.0):  # (a fall crosses to <= 0, a takeoff >= 0)
            b = c  # c is past the crossing
        else:
            a = c
        io[IO_A], io[IO_B] = a, b
        io[IO_EVALS] += 1.0
        if not (gc == 0.0 or b - a <= EVENT_TIME_TOL):
            c_new = next_iterate(c, gc, guard_rate(kind, out, f_out, p), a, b)
            if not math.isnan(c_new):
                io[IO_C] = c_new
                if io[IO_EVALS] < LOCATE_EVALS:
                    if _needs_step(vecs, io):
                        return LOCATING
                    continue
                c = c_new  # (the last iterate, not evaluated: as it always was)
        io[IO_LOCATING] = 0.0
        if fall:
            io[IO_DT], io[IO_EVENT] = c, GUARD_FALL
            if io[IO_TAKEOFF_TOO] != 0.0:
                io[IO_TAKEOFF_TOO] = 0.0
                _locate(GUARD_TAKEOFF, io[IO_G0], io[IO_G1], io)
                if _needs_step(vecs, io):
                    return LOCATING
                continue
        elif io[IO_EVENT] < 0.0 or c < io[IO_DT]:
            io[IO_DT], io[IO_EVENT] = c, GUARD_TAKEOFF
            copy_into(vecs[W_SE], vecs[W_SE2])
            copy_into(vecs[W_FE], vecs[W_FE2])
        copy_into(vecs[W_S1], vecs[W_SE])
        copy_into(vecs[W_F1], vecs[W_FE])
        io[IO_LEG1] = leg_length(vecs[W_S1], p)
        return ACCEPTED


@njit(cache=True, _nrt=False)
def step_accepted(vecs: np.ndarray, mass: float, gravity: float, stiffness: float, rest: float,
                  io: np.ndarray) -> bool:
    """On to the end of the step step_taken accepted (or its event): the time, the state, the
    energy check, the next step's length. False when the stance ends there (io[IO_END] is
    then TAKEOFF or the run's outcome)."""
    s, f = vecs[W_S], vecs[W_F]
    t = io[IO_T] + io[IO_DT]
    io[IO_T] = t
    copy_into(s, vecs[W_S1])
    copy_into(f, vecs[W_F1])
    leg = io[IO_LEG1]
    io[IO_LEG] = leg
    e0 = io[IO_E0]
    e = energy(mass, gravity, stiffness, rest, s[1], s[2], s[3], leg)
    io[IO_DRIFT] = max(io[IO_DRIFT], abs(e - e0) / e0)
    io[IO_H] = io[IO_H_NEXT]
    event = io[IO_EVENT]
    if event == GUARD_TAKEOFF:
        io[IO_END] = TAKEOFF
    elif event == GUARD_FALL:
        io[IO_END] = FALL
    elif t >= io[IO_T_LIMIT]:
        io[IO_END] = STANCE_TIMEOUT
    else:
        return True
    return False
