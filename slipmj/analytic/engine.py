"""The hybrid loop of the analytic engine: flows, guards and resets of MODEL.md, compiled.

One call runs a whole gait and returns plain arrays (per-step records, the end state, an optional
uniformly sampled trajectory); :mod:`slipmj.analytic` turns them into the typed result.

Flight keeps the CoM in closed form (the parabola from the takeoff state); only the pendulums are
integrated. Stance integrates the CoM and the swinging pendulum with adaptive DOP853. Every event
is located by root finding (:func:`slipmj.analytic.integrator.locate_event`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from slipmj.analytic.dynamics import (
    GUARD_APEX,
    GUARD_FALL,
    GUARD_TAKEOFF,
    GUARD_TOUCHDOWN,
    N_STATE,
    P_FOOT_X,
    P_LP,
    P_STANCE,
    guard,
    model_params,
    rhs,
    stance_leg_length,
)
from slipmj.analytic.integrator import (
    WORK_ROWS,
    dop853_step,
    locate_event,
    state_after,
    step_factor,
)
from slipmj.control import takeoff_map, updated_pendulum_length
from slipmj.mechanics import attack_to_leg_angle, energy, foot_height, foot_x, start_state
from slipmj.outcomes import (
    BACKWARD,
    COMPLETED,
    FALL,
    INTEGRATION_FAILED,
    NO_APEX,
    NO_COMPRESSION,
    NO_TOUCHDOWN,
    STANCE_TIMEOUT,
)

# Columns of the per-step record array; row i is step i+1 (touchdown i+1 to touchdown i+2).
(REC_TD_T, REC_TD_PHI, REC_TD_FOOT_X, REC_LEG, REC_TO_T, REC_TO_VX, REC_TO_VY, REC_TO_PHI,
 REC_TO_PHIDOT, REC_LP, REC_APEX_T, REC_APEX_VX, REC_APEX_Y) = range(13)
N_REC = 13

# Columns of the sampled trajectory.
(SMP_T, SMP_X, SMP_Y, SMP_VX, SMP_VY, SMP_PHI0, SMP_PHIDOT0, SMP_PHI1, SMP_PHIDOT1, SMP_LP,
 SMP_STANCE, SMP_FOOT_X, SMP_FRONT) = range(13)
N_SMP = 13

INITIAL_STEP = 1e-3  # s, first trial step; the error control adapts it at once
MIN_STEP = 1e-14     # s, below this the integration has failed


@njit(cache=True)
def _flight_com(s: np.ndarray, t: float, t0: float, com0: np.ndarray, g: float) -> None:
    """Overwrite the CoM entries of ``s`` with the ballistic closed form from ``com0`` at t0."""
    dt = t - t0
    s[0] = com0[0] + com0[2] * dt
    s[1] = com0[1] + com0[3] * dt - 0.5 * g * dt * dt
    s[2] = com0[2]
    s[3] = com0[3] - g * dt


@njit(cache=True)
def _energy_of(s: np.ndarray, p: np.ndarray, mass: float, gravity: float, stiffness: float,
               rest: float) -> float:
    length = stance_leg_length(s, p) if p[P_STANCE] >= 0.0 else rest
    return energy(mass, gravity, stiffness, rest, s[1], s[2], s[3], length)


@njit(cache=True)
def _append_samples(buf: np.ndarray, n: int, i_next: int, sample_dt: float, t0: float,
                    s0: np.ndarray, f0: np.ndarray, dt: float, p: np.ndarray, k: np.ndarray,
                    front: int, flight_t0: float, com0: np.ndarray):
    """Sample the state at each multiple of ``sample_dt`` in (t0, t0 + dt]; grow ``buf``."""
    tmp = np.empty(N_STATE)
    ftmp = np.empty(N_STATE)
    while i_next * sample_dt <= t0 + dt:
        ts = i_next * sample_dt
        state_after(s0, f0, ts - t0, p, k, tmp, ftmp)
        if p[P_STANCE] < 0.0:
            _flight_com(tmp, ts, flight_t0, com0, p[1])
        if n == buf.shape[0]:
            grown = np.empty((2 * buf.shape[0], N_SMP))
            grown[:n] = buf[:n]
            buf = grown
        _write_sample(buf, n, ts, tmp, p, front)
        n += 1
        i_next += 1
    return buf, n, i_next


@njit(cache=True)
def _write_sample(buf: np.ndarray, n: int, t: float, s: np.ndarray, p: np.ndarray,
                  front: int) -> None:
    buf[n, SMP_T] = t
    buf[n, SMP_X:SMP_PHIDOT1 + 1] = s
    buf[n, SMP_LP] = p[P_LP]
    buf[n, SMP_STANCE] = p[P_STANCE]
    buf[n, SMP_FOOT_X] = p[P_FOOT_X] if p[P_STANCE] >= 0.0 else math.nan
    buf[n, SMP_FRONT] = front


@njit(cache=True)
def run_hybrid(mass: float, gravity: float, stiffness: float, rest: float, speed: float,
               vy0: float, attack_deg: float, phi0: float, lp0: float, steps: int,
               stance_timeout: float, rtol: float, atol: float, sample_dt: float):
    """Run one gait of up to ``steps`` steps.

    Returns ``(outcome, records, end_state, max_energy_drift, samples)``: the outcome code of
    :mod:`slipmj.outcomes`; a ``(steps + 1, N_REC)`` array (NaN where an event did not happen;
    the last row holds only touchdown K+1); ``[t, x, y, vx, vy, phi0, phi0', phi1, phi1']`` at
    the end; the largest relative deviation of the energy from its start value over all
    accepted steps and events; and the ``(n, N_SMP)`` trajectory sampled every ``sample_dt``
    seconds (empty when ``sample_dt <= 0``).
    """
    rec = np.full((steps + 1, N_REC), np.nan)
    s = np.zeros(N_STATE)
    f = np.empty(N_STATE)
    s1 = np.empty(N_STATE)
    f1 = np.empty(N_STATE)
    k = np.empty((WORK_ROWS, N_STATE))
    com0 = np.zeros(4)
    p = model_params(mass, gravity, stiffness, rest, lp0)

    x, y, vx, vy = start_state(speed, vy0, attack_deg, rest)
    phi_td = attack_to_leg_angle(attack_deg)
    s[0], s[1], s[2], s[3] = x, y, vx, vy
    s[4], s[6] = phi_td, phi0
    stance = 0
    front = 1
    p[P_STANCE] = 0.0
    p[P_FOOT_X] = 0.0
    t = 0.0
    row = 0
    rec[0, REC_TD_T], rec[0, REC_TD_PHI], rec[0, REC_TD_FOOT_X], rec[0, REC_LEG] = (
        0.0, phi_td, 0.0, 0.0)

    e0 = _energy_of(s, p, mass, gravity, stiffness, rest)
    drift = 0.0
    sampling = sample_dt > 0.0
    buf = np.empty((1024 if sampling else 0, N_SMP))
    n_smp = 0
    i_next = 1
    if sampling:
        _write_sample(buf, 0, 0.0, s, p, front)
        n_smp = 1
    h = INITIAL_STEP
    flight_t0 = 0.0
    outcome = -1

    while outcome < 0:
        # ---- stance of leg `stance`, foot at p[P_FOOT_X] ----
        xr = s[0] - p[P_FOOT_X]
        if xr * s[2] + s[1] * s[3] >= 0.0:
            outcome = NO_COMPRESSION  # the CoM moves away from the foot: the spring cannot load
            break
        t_limit = t + stance_timeout
        rhs(s, p, f)
        while True:
            h = min(h, t_limit - t)
            err = dop853_step(s, f, h, p, k, s1, f1, rtol, atol)
            if err > 1.0:
                h *= step_factor(err)
                if h < MIN_STEP:
                    outcome = INTEGRATION_FAILED
                    break
                continue
            h_next = h * step_factor(err)
            dt = h
            event = -1
            g0 = guard(GUARD_TAKEOFF, s, p, front)
            g1 = guard(GUARD_TAKEOFF, s1, p, front)
            if g0 < 0.0 and g1 >= 0.0:
                dt = locate_event(GUARD_TAKEOFF, True, front, s, f, h, g0, g1, p, k)
                event = GUARD_TAKEOFF
            if s1[1] <= 0.0:
                dt_fall = locate_event(GUARD_FALL, False, front, s, f, h, s[1], s1[1], p, k)
                if dt_fall < dt or event < 0:
                    dt, event = dt_fall, GUARD_FALL
            if dt < h:
                state_after(s, f, dt, p, k, s1, f1)
            if sampling:
                buf, n_smp, i_next = _append_samples(buf, n_smp, i_next, sample_dt, t, s, f,
                                                     dt, p, k, front, flight_t0, com0)
            t += dt
            s[:] = s1
            f[:] = f1
            drift = max(drift, abs(_energy_of(s, p, mass, gravity, stiffness, rest) - e0) / e0)
            h = h_next
            if event == GUARD_TAKEOFF:
                break
            if event == GUARD_FALL:
                outcome = FALL
                break
            if t >= t_limit:
                outcome = STANCE_TIMEOUT
                break
        if outcome >= 0:
            break

        # ---- takeoff: eq. 4 for the leg that leaves the ground, eq. 5 for l_p ----
        xr = s[0] - p[P_FOOT_X]
        phi_to, w_to = takeoff_map(xr, s[1], s[2], s[3])
        s[4 + 2 * stance] = phi_to
        s[5 + 2 * stance] = w_to
        rec[row, REC_TO_T], rec[row, REC_TO_VX], rec[row, REC_TO_VY] = t, s[2], s[3]
        rec[row, REC_TO_PHI], rec[row, REC_TO_PHIDOT] = phi_to, w_to
        if s[3] <= 0.0:
            outcome = NO_APEX
            break
        p[P_LP] = updated_pendulum_length(lp0, s[3], vy0)
        rec[row, REC_LP] = p[P_LP]
        front = 1 - stance
        stance = -1
        p[P_STANCE] = -1.0
        p[P_FOOT_X] = 0.0
        flight_t0 = t
        com0[:] = s[:4]
        clear = foot_height(s[1], s[4 + 2 * front], rest) > 0.0
        apex_done = False

        # ---- flight: ballistic CoM, both pendulums; only the front foot may land ----
        rhs(s, p, f)
        while True:
            err = dop853_step(s, f, h, p, k, s1, f1, rtol, atol)
            if err > 1.0:
                h *= step_factor(err)
                if h < MIN_STEP:
                    outcome = INTEGRATION_FAILED
                    break
                continue
            h_next = h * step_factor(err)
            _flight_com(s1, t + h, flight_t0, com0, gravity)
            dt = h
            event = -1
            if not apex_done and s[3] > 0.0 and s1[3] <= 0.0:
                dt = locate_event(GUARD_APEX, False, front, s, f, h, s[3], s1[3], p, k)
                event = GUARD_APEX
            g0 = guard(GUARD_TOUCHDOWN, s, p, front)
            g1 = guard(GUARD_TOUCHDOWN, s1, p, front)
            if clear and g0 > 0.0 and g1 <= 0.0:
                dt_td = locate_event(GUARD_TOUCHDOWN, False, front, s, f, h, g0, g1, p, k)
                if dt_td < dt or event < 0:
                    dt, event = dt_td, GUARD_TOUCHDOWN
            if s1[1] <= 0.0:
                dt_fall = locate_event(GUARD_FALL, False, front, s, f, h, s[1], s1[1], p, k)
                if dt_fall < dt or event < 0:
                    dt, event = dt_fall, GUARD_FALL
            if dt < h:
                state_after(s, f, dt, p, k, s1, f1)
                _flight_com(s1, t + dt, flight_t0, com0, gravity)
            if sampling:
                buf, n_smp, i_next = _append_samples(buf, n_smp, i_next, sample_dt, t, s, f,
                                                     dt, p, k, front, flight_t0, com0)
            t += dt
            s[:] = s1
            rhs(s, p, f)
            drift = max(drift, abs(_energy_of(s, p, mass, gravity, stiffness, rest) - e0) / e0)
            h = h_next
            if not clear and guard(GUARD_TOUCHDOWN, s, p, front) > 0.0:
                clear = True  # a foot that swung below the ground has come back above it
            if event == GUARD_APEX:
                apex_done = True
                rec[row, REC_APEX_T], rec[row, REC_APEX_VX], rec[row, REC_APEX_Y] = t, s[2], s[1]
                if s[2] <= 0.0:
                    outcome = BACKWARD
                    break
            elif event == GUARD_FALL:
                outcome = NO_TOUCHDOWN
                break
            elif event == GUARD_TOUCHDOWN:
                break
        if outcome >= 0:
            break

        # ---- touchdown of the front leg: it becomes the stance leg ----
        row += 1
        stance = front
        front = 1 - stance
        phi_td = s[4 + 2 * stance]
        p[P_STANCE] = float(stance)
        p[P_FOOT_X] = foot_x(s[0], phi_td, rest)
        rec[row, REC_TD_T], rec[row, REC_TD_PHI] = t, phi_td
        rec[row, REC_TD_FOOT_X], rec[row, REC_LEG] = p[P_FOOT_X], float(stance)
        if row == steps:
            outcome = COMPLETED

    if sampling and (n_smp == 0 or buf[n_smp - 1, SMP_T] < t):
        if n_smp == buf.shape[0]:
            grown = np.empty((n_smp + 1, N_SMP))
            grown[:n_smp] = buf[:n_smp]
            buf = grown
        _write_sample(buf, n_smp, t, s, p, front)
        n_smp += 1
    end = np.empty(N_STATE + 1)
    end[0] = t
    end[1:] = s
    return outcome, rec, end, drift, buf[:n_smp].copy()
