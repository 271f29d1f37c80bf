"""The hybrid loop of the analytic engine: flows, guards and resets of MODEL.md, compiled.

One call runs a whole gait and returns plain arrays (per-step records, the end state, an optional
uniformly sampled trajectory); :mod:`slipmj.analytic` turns them into the typed result.

What is integrated and what is exact:
- stance: the CoM on the spring, adaptive DOP853 (:mod:`slipmj.analytic.integrator`);
- flight: the ballistic CoM in closed form from the takeoff state;
- both swinging legs, in flight and stance: the exact pendulum of :mod:`slipmj.pendulum`.
Events: takeoff and falls in stance by Newton on the DOP853 step length; apex and the CoM's
landing in flight in closed form; touchdown by scanning the exact foot height at intervals no
longer than ``TD_SCAN_MAX`` (or a tenth of a radian of swing) and Newton on the exact guard.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from slipmj.analytic.dynamics import (
    GUARD_FALL,
    GUARD_TAKEOFF,
    N_STATE,
    P_FOOT_X,
    guard,
    leg_length,
    rhs,
    stance_params,
)
from slipmj.analytic.integrator import (
    EVENT_TIME_TOL,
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
from slipmj.pendulum import N_MOTION, evaluate, max_rate, motion

# Columns of the per-step record array; row i is step i+1 (touchdown i+1 to touchdown i+2).
(REC_TD_T, REC_TD_PHI, REC_TD_FOOT_X, REC_LEG, REC_TO_T, REC_TO_VX, REC_TO_VY, REC_TO_PHI,
 REC_TO_PHIDOT, REC_LP, REC_APEX_T, REC_APEX_VX, REC_APEX_Y) = range(13)
N_REC = 13

# Columns of the sampled trajectory. A stance leg's angle and rate are the geometric ones.
(SMP_T, SMP_X, SMP_Y, SMP_VX, SMP_VY, SMP_PHI0, SMP_PHIDOT0, SMP_PHI1, SMP_PHIDOT1, SMP_LP,
 SMP_STANCE, SMP_FOOT_X, SMP_FRONT) = range(13)
N_SMP = 13

INITIAL_STEP = 1e-3  # s, first trial step; the error control adapts it at once
MIN_STEP = 1e-14     # s, below this the integration has failed
TD_SCAN_MAX = 1e-2   # s, longest interval between two looks at the front foot's height
TD_SCAN_ANGLE = 0.1  # rad, most the front leg may swing between two looks


@njit(cache=True)
def _legs(t: float, com: np.ndarray, motions: np.ndarray, stance: int, foot: float,
          out: np.ndarray) -> None:
    """Both legs' (phi, phi') at time t into out[0:4]: pendulums, or geometry for the stance leg."""
    for leg in range(2):
        if leg == stance:
            phi, rate = takeoff_map(com[0] - foot, com[1], com[2], com[3])
        else:
            phi, rate = evaluate(motions[leg], t)
        out[2 * leg] = phi
        out[2 * leg + 1] = rate


@njit(cache=True)
def _flight_com(t: float, t0: float, com0: np.ndarray, g: float, out: np.ndarray) -> None:
    """Ballistic CoM at time t from the takeoff state com0 at t0."""
    dt = t - t0
    out[0] = com0[0] + com0[2] * dt
    out[1] = com0[1] + com0[3] * dt - 0.5 * g * dt * dt
    out[2] = com0[2]
    out[3] = com0[3] - g * dt


@njit(cache=True)
def _touchdown_guard(t: float, t0: float, com0: np.ndarray, front_motion: np.ndarray,
                     g: float, rest: float) -> tuple[float, float]:
    """Front foot height y - l0 cos(phi) at time t in flight, and its time derivative."""
    dt = t - t0
    y = com0[1] + com0[3] * dt - 0.5 * g * dt * dt
    phi, rate = evaluate(front_motion, t)
    return foot_height(y, phi, rest), com0[3] - g * dt + rest * math.sin(phi) * rate


@njit(cache=True)
def _touchdown_time(ta: float, tb: float, t0: float, com0: np.ndarray,
                    front_motion: np.ndarray, g: float, rest: float) -> float:
    """Root of the touchdown guard in [ta, tb] (above ground at ta, not at tb): Newton kept
    inside the shrinking bracket, within EVENT_TIME_TOL."""
    c = 0.5 * (ta + tb)
    for _ in range(100):
        value, rate = _touchdown_guard(c, t0, com0, front_motion, g, rest)
        if value <= 0.0:
            tb = c
        else:
            ta = c
        if value == 0.0 or tb - ta <= EVENT_TIME_TOL:
            break
        c_new = c - value / rate if rate != 0.0 else 0.5 * (ta + tb)
        if not (ta < c_new < tb):
            c_new = 0.5 * (ta + tb)
        if abs(c_new - c) <= EVENT_TIME_TOL:
            break
        c = c_new
    return c


@njit(cache=True)
def _write_sample(buf: np.ndarray, n: int, t: float, com: np.ndarray, legs: np.ndarray,
                  lp: float, stance: int, foot: float, front: int) -> np.ndarray:
    """Append one sample row (growing ``buf`` when full); returns the buffer."""
    if n == buf.shape[0]:
        grown = np.empty((2 * buf.shape[0] + 16, N_SMP))
        grown[:n] = buf[:n]
        buf = grown
    buf[n, SMP_T] = t
    buf[n, SMP_X:SMP_VY + 1] = com
    buf[n, SMP_PHI0:SMP_PHIDOT1 + 1] = legs
    buf[n, SMP_LP] = lp
    buf[n, SMP_STANCE] = stance
    buf[n, SMP_FOOT_X] = foot if stance >= 0 else math.nan
    buf[n, SMP_FRONT] = front
    return buf


@njit(cache=True)
def run_hybrid(mass: float, gravity: float, stiffness: float, rest: float, speed: float,
               vy0: float, attack_deg: float, phi0: float, lp0: float, steps: int,
               stance_timeout: float, rtol: float, atol: float, sample_dt: float):
    """Run one gait of up to ``steps`` steps.

    Returns ``(outcome, records, end_state, max_energy_drift, samples)``: the outcome code of
    :mod:`slipmj.outcomes`; a ``(steps + 1, N_REC)`` array (NaN where an event did not happen;
    the last row holds only touchdown K+1); ``[t, x, y, vx, vy, phi0, phi0', phi1, phi1']`` at
    the end; the largest relative deviation of the energy from its start value over all
    accepted stance steps and events; and the ``(n, N_SMP)`` trajectory sampled every
    ``sample_dt`` seconds (empty when ``sample_dt <= 0``).
    """
    rec = np.full((steps + 1, N_REC), np.nan)
    s = np.zeros(N_STATE)
    f = np.empty(N_STATE)
    s1 = np.empty(N_STATE)
    f1 = np.empty(N_STATE)
    se = np.empty(N_STATE)  # state at a located event, and a second candidate's
    fe = np.empty(N_STATE)
    se2 = np.empty(N_STATE)
    fe2 = np.empty(N_STATE)
    k = np.empty((WORK_ROWS, N_STATE))
    com0 = np.empty(N_STATE)
    com = np.empty(N_STATE)
    legs = np.empty(4)
    motions = np.zeros((2, N_MOTION))

    x, y, vx, vy = start_state(speed, vy0, attack_deg, rest)
    s[0], s[1], s[2], s[3] = x, y, vx, vy
    phi_td = attack_to_leg_angle(attack_deg)
    lp = lp0
    motions[1] = motion(phi0, 0.0, lp, gravity, 0.0)
    stance = 0
    front = 1
    p = stance_params(mass, gravity, stiffness, rest, 0.0)
    t = 0.0
    row = 0
    rec[0, REC_TD_T], rec[0, REC_TD_PHI], rec[0, REC_TD_FOOT_X], rec[0, REC_LEG] = (
        0.0, phi_td, 0.0, 0.0)

    e0 = energy(mass, gravity, stiffness, rest, s[1], s[2], s[3], rest)
    drift = 0.0
    sampling = sample_dt > 0.0
    buf = np.empty((256 if sampling else 0, N_SMP))
    n_smp = 0
    i_next = 0  # index of the next sample time, i_next * sample_dt
    h = INITIAL_STEP
    flight_t0 = 0.0
    outcome = -1

    while outcome < 0:
        # ---- stance of leg `stance`, foot at p[P_FOOT_X]; the other leg swings ----
        foot = p[P_FOOT_X]
        if (s[0] - foot) * s[2] + s[1] * s[3] >= 0.0:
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
            g0 = guard(GUARD_TAKEOFF, s, p)
            g1 = guard(GUARD_TAKEOFF, s1, p)
            if s1[1] <= 0.0:
                dt = locate_event(GUARD_FALL, False, s, f, h, s[1], s1[1], p, k, se, fe)
                event = GUARD_FALL
            if g0 < 0.0 and g1 >= 0.0:
                dt_to = locate_event(GUARD_TAKEOFF, True, s, f, h, g0, g1, p, k, se2, fe2)
                if event < 0 or dt_to < dt:
                    dt, event = dt_to, GUARD_TAKEOFF
                    se[:] = se2
                    fe[:] = fe2
            if event >= 0:
                s1[:] = se
                f1[:] = fe
            while sampling and i_next * sample_dt <= t + dt:
                ts = i_next * sample_dt
                state_after(s, f, ts - t, p, k, com, se2)
                _legs(ts, com, motions, stance, foot, legs)
                buf = _write_sample(buf, n_smp, ts, com, legs, lp, stance, foot, front)
                n_smp += 1
                i_next += 1
            t += dt
            s[:] = s1
            f[:] = f1
            e = energy(mass, gravity, stiffness, rest, s[1], s[2], s[3], leg_length(s, p))
            drift = max(drift, abs(e - e0) / e0)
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
        phi_to, w_to = takeoff_map(s[0] - foot, s[1], s[2], s[3])
        rec[row, REC_TO_T], rec[row, REC_TO_VX], rec[row, REC_TO_VY] = t, s[2], s[3]
        rec[row, REC_TO_PHI], rec[row, REC_TO_PHIDOT] = phi_to, w_to
        if s[3] <= 0.0:
            outcome = NO_APEX
            break
        lp = updated_pendulum_length(lp0, s[3], vy0)
        rec[row, REC_LP] = lp
        # Both pendulums take the new length from here; phi and phi' do not jump.
        hind = stance
        front = 1 - stance
        phi_f, w_f = evaluate(motions[front], t)
        motions[front] = motion(phi_f, w_f, lp, gravity, t)
        motions[hind] = motion(phi_to, w_to, lp, gravity, t)
        stance = -1
        flight_t0 = t
        com0[:] = s

        # ---- flight: closed form; only the front foot may land, and only from above ----
        t_apex = t + com0[3] / gravity
        t_ground = t + (com0[3] + math.sqrt(com0[3] ** 2 + 2.0 * gravity * com0[1])) / gravity
        rate = max_rate(motions[front])
        scan = TD_SCAN_MAX if rate * TD_SCAN_MAX <= TD_SCAN_ANGLE else TD_SCAN_ANGLE / rate
        ta = t
        ga, _ = _touchdown_guard(ta, flight_t0, com0, motions[front], gravity, rest)
        clear = ga > 0.0
        t_event = t_ground
        landed = False
        while ta < t_ground:
            tb = min(ta + scan, t_ground)
            gb, _ = _touchdown_guard(tb, flight_t0, com0, motions[front], gravity, rest)
            if clear and gb <= 0.0:
                t_event = _touchdown_time(ta, tb, flight_t0, com0, motions[front], gravity,
                                          rest)
                landed = True
                break
            clear = clear or gb > 0.0  # a foot that swung below ground has come back above
            ta = tb
        t_end = t_event
        if t_apex <= t_event:
            rec[row, REC_APEX_T] = t_apex
            rec[row, REC_APEX_VX] = com0[2]
            rec[row, REC_APEX_Y] = com0[1] + com0[3] ** 2 / (2.0 * gravity)
            if com0[2] <= 0.0:
                outcome = BACKWARD
                t_end = t_apex
        if not landed and outcome < 0:
            outcome = NO_TOUCHDOWN
        while sampling and i_next * sample_dt <= t_end:
            ts = i_next * sample_dt
            _flight_com(ts, flight_t0, com0, gravity, com)
            _legs(ts, com, motions, -1, 0.0, legs)
            buf = _write_sample(buf, n_smp, ts, com, legs, lp, -1, 0.0, front)
            n_smp += 1
            i_next += 1
        t = t_end
        _flight_com(t, flight_t0, com0, gravity, s)
        if outcome == BACKWARD:
            s[3] = 0.0  # exactly at the apex
        elif outcome == NO_TOUCHDOWN:
            s[1] = 0.0  # exactly on the ground
        if outcome >= 0:
            break

        # ---- touchdown of the front leg: it becomes the stance leg ----
        row += 1
        stance = front
        front = 1 - stance
        phi_td, _ = evaluate(motions[stance], t)
        p[P_FOOT_X] = foot_x(s[0], phi_td, rest)
        rec[row, REC_TD_T], rec[row, REC_TD_PHI] = t, phi_td
        rec[row, REC_TD_FOOT_X], rec[row, REC_LEG] = p[P_FOOT_X], float(stance)
        e = energy(mass, gravity, stiffness, rest, s[1], s[2], s[3], rest)
        drift = max(drift, abs(e - e0) / e0)
        if row == steps:
            outcome = COMPLETED

    # Runs that end on the ground (no_apex: at the takeoff instant) report the stance leg's
    # geometric angle, which at takeoff is eq. 4's.
    in_stance = outcome in (COMPLETED, FALL, STANCE_TIMEOUT, NO_COMPRESSION, NO_APEX,
                            INTEGRATION_FAILED)
    end_stance = stance if in_stance else -1
    _legs(t, s, motions, end_stance, p[P_FOOT_X], legs)
    if sampling and (n_smp == 0 or buf[n_smp - 1, SMP_T] < t):
        buf = _write_sample(buf, n_smp, t, s, legs, lp, end_stance, p[P_FOOT_X], front)
        n_smp += 1
    end = np.empty(9)
    end[0] = t
    end[1:5] = s
    end[5:9] = legs
    return outcome, rec, end, drift, buf[:n_smp].copy()
