"""A stance of the hybrid loop, one integrator step at a time, for whoever takes the steps.

A run (:func:`slipmj.analytic.engine.hybrid_run`) yields ``STANCE_WANTED`` at each touchdown
with the stance's start in its mailbox ``io`` (the ``IO_*`` slots) and its workspace; the one
running it then takes the stance's DOP853 steps: :func:`run_stance` one at a time, the sweep
batch several runs' steps side by side (:mod:`slipmj.analytic.lanes`). Between the steps both
call the same three functions, so every run makes the same steps to the bit either way:
:func:`next_step` (the step's length, or the end of the stance's work), :func:`step_taken`
(the error control, and the takeoff or fall located inside an accepted step) and
:func:`step_accepted` (on to the step's end: the energy check and the stance's end).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from slipmj.analytic.dynamics import GUARD_FALL, GUARD_TAKEOFF, P_GROUND, leg_length, takeoff_guard
from slipmj.analytic.ground import height
from slipmj.analytic.integrator import copy_into, locate_event, step_factor
from slipmj.mechanics import energy
from slipmj.outcomes import FALL, INTEGRATION_FAILED, STANCE_TIMEOUT, STEP_LIMIT

# A run's mailbox: the stance's state between its steps (time, step length, the limits, the
# stance leg's length, the energy check), the error norm of the step taken and what it found,
# the rest of the hybrid loop's state while it waits (slipmj.analytic.engine.advance: 1 in
# IO_RESUME), and how the run ended.
(IO_T, IO_H, IO_T_LIMIT, IO_WORK, IO_LEG, IO_E0, IO_DRIFT, IO_END, IO_ERR, IO_H_NEXT, IO_DT,
 IO_EVENT, IO_LEG1, IO_STANCE, IO_FRONT, IO_LP, IO_ROW, IO_NXT, IO_N_SMP, IO_I_FIRST,
 IO_I_NEXT, IO_RESUME, IO_OUTCOME, IO_ROWS) = range(24)
N_IO = 24
STANCE_GOES_ON = -1.0  # io[IO_END] while the stance lasts; then -2 (takeoff) or an outcome
TAKEOFF = -2.0
REJECTED, ACCEPTED, FAILED = range(3)  # what step_taken found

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
def step_taken(err: float, vecs: np.ndarray, p: np.ndarray, k: np.ndarray, edges: np.ndarray,
               ground: np.ndarray, io: np.ndarray) -> int:
    """What the step of io[IO_H] from vecs[W_S] into vecs[W_S1], with error norm ``err``,
    comes to: REJECTED (io[IO_H] shrunk for another try), FAILED (too short a step: the stance
    ends with integration_failed) or ACCEPTED, with the takeoff or fall it passed located
    (vecs[W_S1] then holds the state at the event) and io's IO_DT, IO_EVENT, IO_H_NEXT and
    IO_LEG1 set."""
    h = io[IO_H]
    if not err <= 1.0:  # also NaN: an overflowing state is a failed step
        h *= step_factor(err) if err == err else 0.2
        io[IO_H] = h
        if h < MIN_STEP:
            io[IO_END] = INTEGRATION_FAILED
            return FAILED
        return REJECTED
    s, f, s1, f1 = vecs[W_S], vecs[W_F], vecs[W_S1], vecs[W_F1]
    se, fe, se2, fe2 = vecs[W_SE], vecs[W_FE], vecs[W_SE2], vecs[W_FE2]
    io[IO_H_NEXT] = h * step_factor(err)
    dt = h
    event = -1
    leg1 = leg_length(s1, p)
    g0, g1 = takeoff_guard(io[IO_LEG], p), takeoff_guard(leg1, p)
    # The fall guard compares y with the ground under the CoM at the step's end.
    p[P_GROUND] = height(edges, ground, s1[0])
    if s1[1] - p[P_GROUND] <= 0.0:
        dt = locate_event(GUARD_FALL, False, s, f, h, s[1] - p[P_GROUND],
                          s1[1] - p[P_GROUND], p, k, se, fe)
        event = GUARD_FALL
    if g0 < 0.0 and g1 >= 0.0:
        dt_to = locate_event(GUARD_TAKEOFF, True, s, f, h, g0, g1, p, k, se2, fe2)
        if event < 0 or dt_to < dt:
            dt, event = dt_to, GUARD_TAKEOFF
            copy_into(se, se2)
            copy_into(fe, fe2)
    if event >= 0:
        copy_into(s1, se)
        copy_into(f1, fe)
        leg1 = leg_length(s1, p)
    io[IO_DT], io[IO_EVENT], io[IO_LEG1] = dt, event, leg1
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
