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

from slipmj.analytic.engine import (
    N_REC,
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
    copy_into,
    new_workspace,
    run_hybrid_into,
)
from slipmj.mechanics import attack_to_leg_angle, start_state
from slipmj.strategies.base import H_FOOT_X, H_FOOT_Y, H_FRONT, H_LP, H_PHI0, H_T, H_X, H_Y, N_H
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
def run_range(gaits: np.ndarray, states: np.ndarray, segs: np.ndarray, sps: np.ndarray,
              lps: np.ndarray, code: int, mass: float, gravity: float, stiffness: float,
              rest: float, edges: np.ndarray, levels: np.ndarray, foot_y: float, steps: int,
              apex_stop: int, stance_timeout: float, rtol: float, atol: float,
              work_limit: int, first: int, budget: int, keep: int, out_code: np.ndarray,
              out_steps: np.ndarray, out_drift: np.ndarray, out_end: np.ndarray,
              out_segs: np.ndarray):
    """Run points ``first, first + 1, ...`` until about ``budget`` steps (touchdowns, one at
    least per point) have been run, or to the end of the batch.

    A point is row i of ``gaits`` ((B, 5) GaitInit values, the start set up by
    :func:`gait_start`) when ``gaits`` has rows, else ``states[i]``/``segs[i]`` (prepared ST_*
    states and swing motions). ``sps[i]`` and ``lps[i]`` are its strategy kernel parameters
    and start pendulum length. Fills ``out_code`` (outcome), ``out_steps`` (steps survived),
    ``out_drift`` (largest relative energy error), ``out_end``/``out_segs`` (end state and
    swing motions, as :func:`run_hybrid` returns them) at the rows run. ``keep``: 0 keeps no
    records, 1 those of completed runs, 2 all. Returns ``(next_point, kept_rows,
    kept_records)`` with ``kept_records`` of shape ``(len(kept_rows), steps + 1, N_REC)``.
    """
    n = gaits.shape[0] if gaits.shape[0] > 0 else states.shape[0]
    state = np.empty(N_ST)
    work = new_workspace()  # (one for all the runs: allocations would cost more than a run)
    _vecs, _k, mp, hs, _p, _levs, _io, _buf, _none = work
    rec = np.empty((steps + 1, N_REC))
    dirty = steps + 1  # rows of rec the last run may have written
    kept_rows = np.empty(16, np.int64)
    kept = np.empty((16 if keep > 0 else 0, steps + 1, N_REC))
    n_kept = 0
    done = 0
    i = first
    while i < n and (i == first or done < budget):
        run_segs = out_segs[i]  # the start's swing motions, run into the end's
        if gaits.shape[0] > 0:
            g = gaits[i]
            gait_start(code, sps[i], lps[i], gravity, rest, g[G_SPEED], g[G_VY0], g[G_ATTACK],
                       g[G_PHI0], foot_y, state, run_segs, mp, hs)
        else:
            copy_into(state, states[i])
            for leg in range(2):
                copy_into(run_segs[leg], segs[i, leg])
        outcome, drift, _smp, dirty = run_hybrid_into(
            work, rec, dirty, out_end[i], run_segs, mass, gravity, stiffness, rest, code,
            sps[i], edges, levels, state, steps, apex_stop, stance_timeout, rtol, atol, 0.0,
            work_limit)
        touchdowns = 0
        for r in range(dirty):
            if not math.isnan(rec[r, REC_TD_T]):
                touchdowns += 1
        out_code[i] = outcome
        out_steps[i] = touchdowns - 1
        out_drift[i] = drift
        if keep == 2 or (keep == 1 and outcome == 0):
            if n_kept == kept.shape[0]:
                grown = np.empty((2 * n_kept, steps + 1, N_REC))
                grown[:n_kept] = kept[:n_kept]
                kept = grown
                grown_rows = np.empty(2 * n_kept, np.int64)
                grown_rows[:n_kept] = kept_rows[:n_kept]
                kept_rows = grown_rows
            kept[n_kept] = rec
            kept_rows[n_kept] = i
            n_kept += 1
        done += max(touchdowns, 1)
        i += 1
    return i, kept_rows[:n_kept].copy(), kept[:n_kept].copy()
