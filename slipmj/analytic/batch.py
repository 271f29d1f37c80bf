"""Many runs in one compiled call: the loop over the points of a batch, around the engine's
per-run core :func:`slipmj.analytic.engine.run_hybrid`.

:func:`gait_start` is the touchdown start of a GaitInit as the compiled engine takes it (the
``ST_*`` state and both legs' swing motions); :func:`run_range` runs consecutive points of a
batch, either GaitInit rows (start set up here) or prepared states, and stops after about
``budget`` steps so that the Python caller regains control every few milliseconds (signals,
progress). :func:`slipmj.analytic.run_batch` is the Python side.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from slipmj.analytic.dynamics import N_PARAM, N_STATE, set_stance_params
from slipmj.analytic.engine import (
    INITIAL_STEP,
    N_REC,
    N_SMP,
    N_ST,
    PHASE_STANCE,
    REC_TD_T,
    ST_E0,
    ST_FOOT_X,
    ST_FOOT_Y,
    ST_LEG,
    ST_LP,
    ST_NEXT_SAMPLE,
    ST_PHASE,
    ST_T,
    ST_VX,
    ST_VY,
    ST_X,
    ST_Y,
    STANCE_WANTED,
    advance_run,
    copy_into,
)
from slipmj.analytic.integrator import WORK_ROWS
from slipmj.analytic.lanes import LANES, step_lanes
from slipmj.analytic.stance import (
    ACCEPTED,
    FAILED,
    IO_DRIFT,
    IO_ERR,
    IO_H,
    IO_LOCATING,
    IO_OUTCOME,
    IO_RESUME,
    IO_ROWS,
    LOCATING,
    N_IO,
    N_W,
    W_S,
    location_step,
    next_step,
    step_accepted,
    step_taken,
)
from slipmj.mechanics import attack_to_leg_angle, start_state
from slipmj.strategies.base import (
    H_FOOT_X,
    H_FOOT_Y,
    H_FRONT,
    H_LP,
    H_PHI0,
    H_T,
    H_X,
    H_Y,
    N_H,
    N_MP,
)
from slipmj.strategies.dispatch import start_segment
from slipmj.swing import hold_segment

# Columns of a GaitInit row (slipmj.sweep.grid.AXES order).
G_SPEED, G_VY0, G_ATTACK, G_PHI0, G_LP0 = range(5)
N_GAIT = 5


@njit(cache=True)
def gait_start(code: int, sp: np.ndarray, lp: float, gravity: float, rest: float,
               speed: float, vy0: float, attack_deg: float, phi0: float, foot_y: float,
               state: np.ndarray, segs: np.ndarray, mp: np.ndarray, hs: np.ndarray) -> None:
    """Write the first touchdown of a GaitInit into ``state`` (ST_*) and ``segs`` (2, SEG_N):
    leg 0 lands at x = 0 on ground of height ``foot_y``, leg 1 swings from phi0 at rest with
    the motion strategy ``code`` (kernel parameters ``sp``, pendulum length ``lp``) starts.
    ``mp`` (N_MP) and ``hs`` (N_H) are scratch for the start kernel's arguments."""
    x, y, vx, vy = start_state(speed, vy0, attack_deg, rest)
    for i in range(N_ST):
        state[i] = math.nan
    state[ST_PHASE], state[ST_LEG] = PHASE_STANCE, 0.0
    state[ST_FOOT_X], state[ST_FOOT_Y] = 0.0, foot_y
    state[ST_T] = 0.0
    state[ST_X], state[ST_Y], state[ST_VX], state[ST_VY] = x, y + foot_y, vx, vy  # on foot_y
    copy_into(segs[0], hold_segment(attack_to_leg_angle(attack_deg)))
    mp[0], mp[1], mp[2], mp[3] = math.nan, gravity, math.nan, rest  # (start kernels read g)
    for i in range(N_H):  # the kernel contract's start state: leg 1 swings, lands next
        hs[i] = math.nan
    hs[H_T], hs[H_X], hs[H_Y], hs[H_X + 2], hs[H_X + 3] = 0.0, x, y, vx, vy
    hs[H_PHI0], hs[H_PHI0 + 1] = attack_to_leg_angle(attack_deg), 0.0
    hs[H_PHI0 + 2], hs[H_PHI0 + 3] = phi0, 0.0
    hs[H_FRONT], hs[H_FOOT_X], hs[H_FOOT_Y], hs[H_LP] = 1.0, 0.0, foot_y, lp
    copy_into(segs[1], start_segment(code, sp, mp, hs, 1, False))
    state[ST_LP] = lp
    state[ST_E0] = math.nan  # computed by the engine from the start state
    state[ST_NEXT_SAMPLE] = 0.0


@njit(cache=True)
def new_lanes(mass: float, gravity: float, stiffness: float, rest: float, steps: int) -> tuple:
    """The LANES lanes of a batch (run_range's ``lanes``), each with no run yet: the runs'
    workspaces stacked by lane, their records and start states, and where each lane stands
    (its point, -1 for none; the rows its last run wrote; whether it waits for stance steps;
    whether points are left for it). A run's swing motions and end state are the batch's
    output rows of its point."""
    vecs = np.zeros((LANES, N_W, N_STATE))
    vecs[:, W_S, 1] = rest  # (a lane with no run steps a spring at rest, harmlessly)
    ps = np.empty((LANES, N_PARAM))
    ios = np.zeros((LANES, N_IO))
    for r in range(LANES):
        set_stance_params(ps[r], mass, gravity, stiffness, rest, 0.0, 0.0)
        ios[r, IO_H] = INITIAL_STEP
    return (vecs, np.empty((LANES, WORK_ROWS, N_STATE)), np.empty((LANES, N_MP)),
            np.empty((LANES, N_H)), ps, np.empty((LANES, 2, 1)), ios,
            np.empty((LANES, steps + 1, N_REC)), np.empty((LANES, N_ST)), np.full(LANES, -1),
            np.full(LANES, steps + 1), np.zeros(LANES, np.bool_), np.ones(LANES, np.bool_))


@njit(cache=True)
def run_range(gaits: np.ndarray, states: np.ndarray, segs: np.ndarray, sps: np.ndarray,
              lps: np.ndarray, code: int, mass: float, gravity: float, stiffness: float,
              rest: float, edges: np.ndarray, levels: np.ndarray, foot_y: float, steps: int,
              apex_stop: int, stance_timeout: float, rtol: float, atol: float,
              work_limit: int, lanes: tuple, first: int, budget: int, keep: int,
              out_code: np.ndarray, out_steps: np.ndarray, out_drift: np.ndarray,
              out_end: np.ndarray, out_segs: np.ndarray):
    """Run the batch's points from ``first`` on, LANES at once, for about ``budget`` stances
    (at least one), or until every point has been run; ``lanes`` (:func:`new_lanes`) keeps
    the runs still going for the next call.

    A point is row i of ``gaits`` ((B, 5) GaitInit values, the start set up by
    :func:`gait_start`) when ``gaits`` has rows, else ``states[i]``/``segs[i]`` (prepared ST_*
    states and swing motions). ``sps[i]`` and ``lps[i]`` are its strategy kernel parameters
    and start pendulum length. Fills ``out_code`` (outcome), ``out_steps`` (steps survived),
    ``out_drift`` (largest relative energy error), ``out_end``/``out_segs`` (end state and
    swing motions, as :func:`run_hybrid` returns them) at the rows of the runs it ends.
    ``keep``: 0 keeps no records, 1 those of completed runs, 2 all. Returns ``(next_point,
    runs_ended, kept_rows, kept_records)`` with ``kept_records`` of shape
    ``(len(kept_rows), steps + 1, N_REC)``, in the order the runs ended.

    Each lane runs a point after another: the engine runs it to its next stance
    (:func:`advance_run`), and the stance steps of all the lanes are taken together
    (:func:`slipmj.analytic.lanes.step_lanes`), between them each lane's own error control and
    events (:mod:`slipmj.analytic.stance`): every run makes the steps it makes alone, to the
    bit.
    """
    n = gaits.shape[0] if gaits.shape[0] > 0 else states.shape[0]
    (vecs, ks, mps, hss, ps, levss, ios, recs, lane_state, lane_point, lane_dirty, in_stance,
     alive) = lanes
    no_samples = np.empty((0, N_SMP))  # (a batch never samples)
    kept_rows = np.empty(16, np.int64)
    kept = np.empty((16 if keep > 0 else 0, steps + 1, N_REC))
    n_kept = 0
    ended = 0
    stances = 0
    point = first
    while True:
        # Every lane not in a stance runs on, through its flights and its runs' ends and
        # starts, to its next stance, or stops when no point is left for it.
        for r in range(LANES):
            while alive[r] and not in_stance[r]:
                io = ios[r]
                if lane_point[r] < 0:
                    if point >= n:
                        alive[r] = False
                        break
                    _start(point, gaits, states, segs, sps, lps, code, gravity, rest, foot_y,
                           lane_state[r], out_segs[point], mps[r], hss[r])
                    io[IO_RESUME] = 0.0
                    lane_point[r] = point
                    point += 1
                i = lane_point[r]
                wanted, _ = advance_run(
                    (vecs[r], ks[r], mps[r], hss[r], ps[r], levss[r], no_samples, io), recs[r],
                    lane_dirty[r], out_end[i], out_segs[i], no_samples, mass, gravity,
                    stiffness, rest, code, sps[i], edges, levels, lane_state[r], steps,
                    apex_stop, stance_timeout, 0.0, work_limit)
                if wanted == STANCE_WANTED:
                    in_stance[r] = next_step(io, work_limit)
                    continue
                rows = int(io[IO_ROWS])
                touchdowns = 0
                for row in range(rows):
                    if not math.isnan(recs[r, row, REC_TD_T]):
                        touchdowns += 1
                outcome = int(io[IO_OUTCOME])
                out_code[i] = outcome
                out_steps[i] = touchdowns - 1
                out_drift[i] = io[IO_DRIFT]
                if keep == 2 or (keep == 1 and outcome == 0):
                    if n_kept == kept.shape[0]:
                        kept, kept_rows = _grown_kept(kept, kept_rows, n_kept)
                    for row in range(steps + 1):
                        copy_into(kept[n_kept, row], recs[r, row])
                    kept_rows[n_kept] = i
                    n_kept += 1
                ended += 1
                stances += 1  # (a run that never lands counts as one)
                lane_dirty[r] = rows
                lane_point[r] = -1
        if not alive.any() or stances >= budget:
            break
        stances += _stances(vecs, ps, ios, levss, edges, levels, in_stance, mass, gravity,
                            stiffness, rest, rtol, atol, work_limit)
    return point, ended, kept_rows[:n_kept].copy(), kept[:n_kept].copy()


@njit(cache=True, _nrt=False)
def _stances(vecs: np.ndarray, ps: np.ndarray, ios: np.ndarray, levss: np.ndarray,
             edges: np.ndarray, levels: np.ndarray, in_stance: np.ndarray, mass: float,
             gravity: float, stiffness: float, rest: float, rtol: float, atol: float,
             work_limit: int) -> int:
    """Steps in every lane (the runs' arrays stacked by lane, as new_lanes keeps them), and
    each lane in a stance on with its own, until at least one has ended its stance; returns
    how many did. (Without numba's runtime: a lane's views count no references.)"""
    footfalls = edges.shape[0] == 0
    while True:
        step_lanes(vecs, ps, ios, rtol, atol)
        ended = 0
        for r in range(LANES):
            if not in_stance[r]:
                continue
            io = ios[r]
            ground = levss[r, 0] if footfalls else levels  # (as advance_run's)
            if io[IO_LOCATING] != 0.0:  # (the step was one of an event's root search)
                taken = location_step(vecs[r], ps[r], io)
            else:
                taken = step_taken(io[IO_ERR], vecs[r], ps[r], edges, ground, io)
            if taken == LOCATING:
                continue
            if taken == FAILED or (
                    taken == ACCEPTED and not step_accepted(vecs[r], mass, gravity, stiffness,
                                                            rest, io)) or not (
                    next_step(io, work_limit)):
                in_stance[r] = False
                ended += 1
        if ended:
            return ended


@njit(cache=True)
def _start(i: int, gaits: np.ndarray, states: np.ndarray, segs: np.ndarray, sps: np.ndarray,
           lps: np.ndarray, code: int, gravity: float, rest: float, foot_y: float,
           state: np.ndarray, run_segs: np.ndarray, mp: np.ndarray, hs: np.ndarray) -> None:
    """Point i's start into ``state`` and ``run_segs``: set up from its GaitInit row, or
    copied from its prepared state and motions."""
    if gaits.shape[0] > 0:
        g = gaits[i]
        gait_start(code, sps[i], lps[i], gravity, rest, g[G_SPEED], g[G_VY0], g[G_ATTACK],
                   g[G_PHI0], foot_y, state, run_segs, mp, hs)
    else:
        copy_into(state, states[i])
        for leg in range(2):
            copy_into(run_segs[leg], segs[i, leg])


@njit(cache=True)
def _grown_kept(kept: np.ndarray, kept_rows: np.ndarray, n: int) -> tuple:
    grown = np.empty((2 * n, kept.shape[1], N_REC))
    grown[:n] = kept[:n]
    grown_rows = np.empty(2 * n, np.int64)
    grown_rows[:n] = kept_rows[:n]
    return grown, grown_rows

