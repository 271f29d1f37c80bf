"""The hybrid loop of the analytic engine: flows, guards and resets of docs/MODEL.md, compiled.

One call runs a stretch of a gait from a hybrid state (:data:`ST_*` vector plus both legs'
swing motions, :mod:`slipmj.swing`) and returns plain arrays (per-step records, the state it
ended in, the energy drift, an optional uniformly sampled trajectory); :mod:`slipmj.analytic`
chains such stretches and turns them into the typed result.

What is integrated and what is exact:
- stance: the CoM on the spring, adaptive DOP853 (:mod:`slipmj.analytic.integrator`);
- flight: the ballistic CoM in closed form from the takeoff state;
- the swinging legs, in flight and stance: the exact motions the strategy chose
  (:mod:`slipmj.strategies`; the paper's pendulum is :mod:`slipmj.pendulum`).
Events: takeoff and falls in stance by Newton on the DOP853 step length; apex and the CoM's
landing in flight in closed form; touchdown by scanning the exact foot height over the ground
under the foot at intervals no longer than ``TD_SCAN_MAX`` (or a tenth of a radian of swing)
and Newton on the exact guard; on uneven ground the foot's crossings of step edges are
root-found too, and a foot that meets a riser from the side ends the run with ``trip``.
Footfall ground (no edges, :class:`slipmj.terrain.Terrain`): one level at a time, that of the
last touchdown, switched to the next touchdown's at each flight's apex (:func:`run_hybrid`).

Work is bounded: more than ``work_limit`` integrator steps in one stance or scan intervals in
one flight end the run with ``step_limit``, so no input can make a call spin.

The loop (:func:`advance_run`) stops at each touchdown and leaves the stance's steps to its
caller (:mod:`slipmj.analytic.stance`): :func:`run_hybrid_into` takes them one at a time, the
sweep batch takes those of several runs at once (:mod:`slipmj.analytic.lanes`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from slipmj.analytic.dynamics import (
    N_PARAM,
    N_STATE,
    P_FOOT_X,
    P_FOOT_Y,
    leg_length,
    rhs,
    set_stance_params,
)
from slipmj.analytic.ground import cell, com_landing_time, height
from slipmj.analytic.integrator import (
    EVENT_TIME_TOL,
    WORK_ROWS,
    copy_into,
    dop853_step,
    next_iterate,
    state_after,
)
from slipmj.analytic.stance import (
    FAILED,
    IO_DRIFT,
    IO_DT,
    IO_E0,
    IO_END,
    IO_FRONT,
    IO_H,
    IO_I_NEXT,
    IO_LEG,
    IO_LP,
    IO_N_SMP,
    IO_NXT,
    IO_OUTCOME,
    IO_RESUME,
    IO_ROW,
    IO_ROWS,
    IO_STANCE,
    IO_T,
    IO_T_LIMIT,
    IO_WORK,
    LOCATING,
    N_IO,
    N_W,
    REJECTED,
    STANCE_GOES_ON,
    W_COM,
    W_COM0,
    W_F,
    W_F1,
    W_LEGS,
    W_S,
    W_S1,
    W_SE2,
    location_step,
    next_step,
    step_accepted,
    step_taken,
)
from slipmj.control import takeoff_map
from slipmj.mechanics import energy, foot_x
from slipmj.outcomes import (
    BACKWARD,
    COMPLETED,
    NO_APEX,
    NO_COMPRESSION,
    NO_TOUCHDOWN,
    STEP_LIMIT,
    TRIP,
)
from slipmj.strategies.base import (
    H_FOOT_X,
    H_FOOT_Y,
    H_FRONT,
    H_LP,
    H_PHI0,
    H_T,
    H_X,
    N_H,
    N_MP,
)
from slipmj.strategies.dispatch import apex_segments, decides_at_apex, takeoff_segments
from slipmj.swing import segment_angle, segment_angle_bounds, segment_max_rate

# Columns of the per-step record array; row i is step i+1 (touchdown i+1 to touchdown i+2).
(REC_TD_T, REC_TD_PHI, REC_TD_FOOT_X, REC_LEG, REC_TO_T, REC_TO_VX, REC_TO_VY, REC_TO_PHI,
 REC_TO_PHIDOT, REC_LP, REC_APEX_T, REC_APEX_VX, REC_APEX_Y, REC_TD_FOOT_Y,
 REC_APEX_Y_ABS) = range(15)
N_REC = 15

# Columns of the sampled trajectory. A stance leg's angle and rate are the geometric ones.
(SMP_T, SMP_X, SMP_Y, SMP_VX, SMP_VY, SMP_PHI0, SMP_PHIDOT0, SMP_PHI1, SMP_PHIDOT1, SMP_LP,
 SMP_STANCE, SMP_FOOT_X, SMP_FRONT, SMP_FOOT_Y) = range(14)
N_SMP = 14

# The hybrid state vector a call starts from and ends in.
(ST_PHASE, ST_T, ST_X, ST_Y, ST_VX, ST_VY, ST_LEG, ST_FOOT_X, ST_FOOT_Y, ST_LP, ST_E0,
 ST_NEXT_SAMPLE) = range(12)
N_ST = 12
PHASE_STANCE, PHASE_FLIGHT = 0.0, 1.0
# ST_LEG: the stance leg in stance, the front leg (the one that lands next) in flight.

INITIAL_STEP = 1e-3  # s, first trial step; the error control adapts it at once
TD_SCAN_MAX = 1e-2   # s, longest interval between two looks at the front foot's height
TD_SCAN_ANGLE = 0.1  # rad, most the front leg may swing between two looks
AT_REST = 1e-9       # relative: a stance leg this close to l0 has just landed
SIDE_MARGIN = 1e-9   # m and rad: _foot_side's margin over rounding


@njit(cache=True, _nrt=False)
def _legs(t: float, com: np.ndarray, segs: np.ndarray, stance: int, foot_x: float,
          foot_y: float, out: np.ndarray) -> None:
    """Both legs' (phi, phi') at time t into out[0:4]: swing motions, or geometry in stance."""
    for leg in range(2):
        if leg == stance:
            phi, rate = takeoff_map(com[0] - foot_x, com[1] - foot_y, com[2], com[3])
        else:
            phi, rate = segment_angle(segs[leg], t)
        out[2 * leg] = phi
        out[2 * leg + 1] = rate


@njit(cache=True, _nrt=False)
def _flight_height(t: float, t0: float, com0: np.ndarray, g: float) -> float:
    """Ballistic CoM height at time t from the state com0 at t0: the one expression that the
    CoM, the foot and the scan's shortcut (_foot_side, which must get _foot's bits) share."""
    dt = t - t0
    return com0[1] + com0[3] * dt - 0.5 * g * dt * dt


@njit(cache=True, _nrt=False)
def _flight_com(t: float, t0: float, com0: np.ndarray, g: float, out: np.ndarray) -> None:
    """Ballistic CoM at time t from the state com0 at t0."""
    dt = t - t0
    out[0] = com0[0] + com0[2] * dt
    out[1] = _flight_height(t, t0, com0, g)
    out[2] = com0[2]
    out[3] = com0[3] - g * dt


@njit(cache=True, _nrt=False)
def _foot(t: float, t0: float, com0: np.ndarray, seg: np.ndarray, g: float,
          rest: float) -> tuple[float, float, float, float, float, float]:
    """Front foot (x, y) at time t in flight, its velocity (m, m/s), and the leg's
    (phi, phi')."""
    dt = t - t0
    y = _flight_height(t, t0, com0, g)
    phi, rate = segment_angle(seg, t)
    s, c = math.sin(phi), math.cos(phi)
    return (com0[0] + com0[2] * dt - rest * s, y - rest * c,
            com0[2] - rest * c * rate, com0[3] - g * dt + rest * s * rate, phi, rate)


@njit(cache=True, _nrt=False)
def _cos_range(lo: float, hi: float) -> tuple[float, float]:
    """Bounds (below, above) on cos over [lo, hi] (NaN ends: no bound), for _foot_side.

    Within [-1, 1] rad (a swinging leg's usual range) they come from Taylor polynomials, not
    from cos: the partial sums of cos's series bound it on the whole line, from above when
    they end in an x^(4j) term and from below when they end in an x^(4j+2) term, and on
    [-1, 1] these two are within 3e-7 and 2e-9 of it (a scan point's cosines were a third of
    the scan's time). Elsewhere cos at the ends, 1 where a multiple of 2 pi lies inside and -1
    where an odd multiple of pi does.
    """
    if not hi - lo < math.pi:
        return -1.0, 1.0
    if -1.0 <= lo and hi <= 1.0:  # (+-1e-15: the polynomials' own rounding)
        above = 1.0 if lo <= 0.0 <= hi else max(_cos_above(lo), _cos_above(hi)) + 1e-15
        return min(_cos_below(lo), _cos_below(hi)) - 1e-15, above
    c_lo, c_hi = math.cos(lo), math.cos(hi)
    above = 1.0 if math.floor(hi / (2.0 * math.pi)) * 2.0 * math.pi >= lo else max(c_lo, c_hi)
    below = -1.0 if (math.floor((hi - math.pi) / (2.0 * math.pi)) * 2.0 * math.pi
                     + math.pi >= lo) else min(c_lo, c_hi)
    return below, above


@njit(cache=True, _nrt=False)
def _cos_above(x: float) -> float:
    """1 - x^2/2! + x^4/4! - x^6/6! + x^8/8! >= cos x, for every x."""
    z = x * x
    return 1.0 + z * (-1.0 / 2.0 + z * (1.0 / 24.0 + z * (-1.0 / 720.0 + z * (1.0 / 40320.0))))


@njit(cache=True, _nrt=False)
def _cos_below(x: float) -> float:
    """1 - x^2/2! + ... + x^8/8! - x^10/10! <= cos x, for every x."""
    z = x * x
    return 1.0 + z * (-1.0 / 2.0 + z * (1.0 / 24.0 + z * (-1.0 / 720.0 + z * (
        1.0 / 40320.0 - z * (1.0 / 3628800.0)))))


@njit(cache=True, _nrt=False)
def _foot_side(t: float, t0: float, com0: np.ndarray, seg: np.ndarray, g: float, rest: float,
               level: float, t_known: float, phi_known: float, rate_known: float) -> int:
    """Where the front foot surely is at time t relative to the ground ``level``, without
    evaluating its motion: 1 above, -1 on or below, 0 not sure. The CoM's height is
    :func:`_foot`'s (:func:`_flight_height`); the leg's angle is bounded from its last evaluated
    (phi, phi') at ``t_known`` (:func:`slipmj.swing.segment_angle_bounds`), with a margin far
    above rounding so that a sure answer is the sign :func:`_foot` would give."""
    y = _flight_height(t, t0, com0, g)
    lo, hi = segment_angle_bounds(seg, t_known, phi_known, rate_known, t)
    c_min, c_max = _cos_range(lo - SIDE_MARGIN, hi + SIDE_MARGIN)
    if y - rest * c_max - level > SIDE_MARGIN:
        return 1
    if y - rest * c_min - level < -SIDE_MARGIN:
        return -1
    return 0


@njit(cache=True, _nrt=False)
def _scan_start(ta: float, t0: float, com0: np.ndarray, seg: np.ndarray, g: float, rest: float,
                edges: np.ndarray, ground: np.ndarray) -> tuple[float, float, float, int, bool]:
    """Where the touchdown scan starts at ta with the front leg on the motion ``seg``: its
    interval (TD_SCAN_MAX, or less so that the leg swings at most TD_SCAN_ANGLE in one), the
    leg's (phi, phi') there, the foot's ground cell and whether the foot is above it (a foot
    below ground lands only once it has come back above)."""
    rate = segment_max_rate(seg)
    scan = TD_SCAN_MAX if rate * TD_SCAN_MAX <= TD_SCAN_ANGLE else TD_SCAN_ANGLE / rate
    xa, ya, _, _, phi, phidot = _foot(ta, t0, com0, seg, g, rest)
    ca = cell(edges, xa)
    return scan, phi, phidot, ca, ya - ground[ca] > 0.0


@njit(cache=True, _nrt=False)
def _foot_root(ta: float, tb: float, target: float, vertical: bool, t0: float,
               com0: np.ndarray, seg: np.ndarray, g: float, rest: float) -> float:
    """Time in [ta, tb] at which the foot's y (``vertical``) or x reaches ``target``, with the
    sign at ta on one side and at tb on the other: Newton kept inside the shrinking bracket,
    within EVENT_TIME_TOL."""
    xa, ya, _, _, _, _ = _foot(ta, t0, com0, seg, g, rest)
    side_a = (ya if vertical else xa) - target > 0.0
    c = 0.5 * (ta + tb)
    for _ in range(100):
        x, y, vx, vy, _, _ = _foot(c, t0, com0, seg, g, rest)
        value = (y if vertical else x) - target
        rate = vy if vertical else vx
        if (value > 0.0) == side_a and value != 0.0:
            ta = c
        else:
            tb = c
        if value == 0.0 or tb - ta <= EVENT_TIME_TOL:
            break
        c_new = next_iterate(c, value, rate, ta, tb)
        if math.isnan(c_new):
            break
        c = c_new
    return c


@njit(cache=True)
def _write_sample(buf: np.ndarray, n: int, t: float, com: np.ndarray, legs: np.ndarray,
                  lp: float, stance: int, foot_x: float, foot_y: float,
                  front: int) -> np.ndarray:
    """Append one sample row (growing ``buf`` when full); returns the buffer."""
    if n == buf.shape[0]:
        buf = _grown(buf)
    _put_sample(buf, n, t, com, legs, lp, stance, foot_x, foot_y, front)
    return buf


@njit(cache=True)
def _grown(buf: np.ndarray) -> np.ndarray:
    """The sample buffer with room for more rows (its rows copied)."""
    grown = np.empty((2 * buf.shape[0] + 16, N_SMP))
    for i in range(buf.shape[0]):
        copy_into(grown[i], buf[i])
    return grown


@njit(cache=True, _nrt=False)
def _put_sample(buf: np.ndarray, n: int, t: float, com: np.ndarray, legs: np.ndarray,
                lp: float, stance: int, foot_x: float, foot_y: float, front: int) -> None:
    """Write sample row ``n`` of ``buf`` (which has room for it)."""
    buf[n, SMP_T] = t
    copy_into(buf[n], com, SMP_X)
    copy_into(buf[n], legs, SMP_PHI0)
    buf[n, SMP_LP] = lp
    buf[n, SMP_STANCE] = stance
    buf[n, SMP_FOOT_X] = foot_x if stance >= 0 else math.nan
    buf[n, SMP_FOOT_Y] = foot_y if stance >= 0 else math.nan
    buf[n, SMP_FRONT] = front


@njit(cache=True)
def _flight_samples(t_until: float, buf: np.ndarray, n: int, i_next: int, sample_dt: float,
                    t0: float, com0: np.ndarray, g: float, segs: np.ndarray, lp: float,
                    front: int, com: np.ndarray, legs: np.ndarray) -> tuple:
    """The flight samples at i_next * sample_dt up to t_until (ballistic CoM from com0 at t0,
    legs on their swing motions ``segs``), appended to ``buf`` from row n; ``com`` and ``legs``
    are scratch. Returns (buf, n, i_next) after them."""
    while i_next * sample_dt <= t_until:
        ts = i_next * sample_dt
        _flight_com(ts, t0, com0, g, com)
        _legs(ts, com, segs, -1, 0.0, 0.0, legs)
        buf = _write_sample(buf, n, ts, com, legs, lp, -1, 0.0, 0.0, front)
        n += 1
        i_next += 1
    return buf, n, i_next


# What advance_run returns: the run waits for its stance's steps (slipmj.analytic.stance), or
# it has ended.
STANCE_WANTED, RUN_DONE = 0, 1


@njit(cache=True)
def new_workspace():
    """The scratch arrays of one run, which a batch allocates once and reuses for every run
    (an allocation and its release cost more than a short run's bookkeeping): the 4-vectors
    (``W_*`` rows), the integrator's stages, the strategy kernels' model and hybrid-state
    vectors, the stance parameters, two ground levels, an empty sample buffer, and the run's
    mailbox (``IO_*``) with whoever takes its stance steps."""
    return (np.empty((N_W, N_STATE)), np.empty((WORK_ROWS, N_STATE)), np.empty(N_MP),
            np.empty(N_H), np.empty(N_PARAM), np.empty((2, 1)), np.empty((0, N_SMP)),
            np.zeros(N_IO))


@njit(cache=True)
def run_hybrid(mass: float, gravity: float, stiffness: float, rest: float, code: int,
               sp: np.ndarray, edges: np.ndarray, levels: np.ndarray, state: np.ndarray,
               segs: np.ndarray, steps: int, apex_stop: int, stance_timeout: float,
               rtol: float, atol: float, sample_dt: float, work_limit: int):
    """Run the gait from ``state`` (an ``ST_*`` vector) and ``segs`` ((2, SEG_N): both legs'
    swing motions) until touchdown ``steps + 1`` (touchdown 1 is the start if it is a stance,
    else the first landing), until the apex of step ``apex_stop`` if that is > 0, or an
    earlier end.

    Strategy ``code`` with kernel parameters ``sp`` decides the swing motions at each takeoff;
    the ground is ``edges``/``levels`` (:mod:`slipmj.analytic.ground`); with no edges it is
    footfall ground: ``levels[k]`` is the ground of this call's touchdown k + 1 (touchdown 1 is
    the start if it is a stance), the ground is that of the last touchdown (``levels[0]``
    before the first) and switches to the next one's at the apex, the last level going on.
    Returns ``(outcome, records, end_state, end_segs, max_energy_drift, samples)``: the outcome
    code of :mod:`slipmj.outcomes` (``COMPLETED`` when the stop point was reached); a
    ``(steps + 1, N_REC)`` array (NaN where an event did not happen; the last row holds only
    touchdown steps+1); the hybrid state at the end (resumable with another call when it ends
    at a touchdown); the largest relative deviation of the energy from ``state[ST_E0]`` over all
    accepted stance steps and events; and the ``(n, N_SMP)`` trajectory sampled at the times
    ``i * sample_dt`` from ``i = state[ST_NEXT_SAMPLE]`` on (empty when ``sample_dt <= 0``).
    """
    rec = np.empty((steps + 1, N_REC))
    end = np.empty(N_ST)
    end_segs = segs.copy()
    outcome, drift, samples, _rows = run_hybrid_into(
        new_workspace(), rec, steps + 1, end, end_segs, mass, gravity, stiffness, rest, code,
        sp, edges, levels, state, steps, apex_stop, stance_timeout, rtol, atol, sample_dt,
        work_limit)
    return outcome, rec, end, end_segs, drift, samples


@njit(cache=True)
def run_hybrid_into(work: tuple, rec: np.ndarray, dirty: int, end: np.ndarray,
                    segs: np.ndarray, mass: float, gravity: float, stiffness: float,
                    rest: float, code: int, sp: np.ndarray, edges: np.ndarray,
                    levels: np.ndarray, state: np.ndarray, steps: int, apex_stop: int,
                    stance_timeout: float, rtol: float, atol: float, sample_dt: float,
                    work_limit: int):
    """:func:`run_hybrid` into given arrays, allocating nothing unless it samples: ``work``
    (:func:`new_workspace`), ``rec`` ((steps + 1, N_REC)) whose first ``dirty`` rows may hold
    anything and the rest NaN, ``end`` (N_ST) and ``segs`` (the start's swing motions, which
    become the end's). Returns ``(outcome, max_energy_drift, samples, rows)``: records are
    written only to the first ``rows`` rows (a batch resets only those for its next run: most
    of a sweep's runs end in their first step or two). The run's stances take their steps
    here, one at a time (:func:`advance_run`)."""
    vecs, k, _mp, _hs, p, levs, no_samples, io = work
    ground = levs[0] if edges.shape[0] == 0 else levels  # (advance_run's)
    buf = np.empty((256, N_SMP)) if sample_dt > 0.0 else no_samples
    io[IO_RESUME] = 0.0
    while True:
        wanted, buf = advance_run(work, rec, dirty, end, segs, buf, mass, gravity, stiffness,
                                  rest, code, sp, edges, levels, state, steps, apex_stop,
                                  stance_timeout, sample_dt, work_limit)
        if wanted == RUN_DONE:
            break
        buf = _stance(vecs, k, p, edges, ground, segs, buf, mass, gravity, stiffness, rest,
                      rtol, atol, sample_dt, work_limit, io)
    samples = buf[:int(io[IO_N_SMP])].copy() if sample_dt > 0.0 else buf
    return int(io[IO_OUTCOME]), io[IO_DRIFT], samples, int(io[IO_ROWS])


@njit(cache=True)
def _stance(vecs: np.ndarray, k: np.ndarray, p: np.ndarray, edges: np.ndarray,
            ground: np.ndarray, segs: np.ndarray, buf: np.ndarray, mass: float, gravity: float,
            stiffness: float, rest: float, rtol: float, atol: float, sample_dt: float,
            work_limit: int, io: np.ndarray) -> np.ndarray:
    """The stance advance_run stopped for, its steps taken one at a time, sampled into ``buf``
    (from row io[IO_N_SMP], grown when full); returns the buffer."""
    s, f, s1, f1 = vecs[W_S], vecs[W_F], vecs[W_S1], vecs[W_F1]
    com, legs = vecs[W_COM], vecs[W_LEGS]
    while next_step(io, work_limit):
        err = dop853_step(s, f, io[IO_H], p, k, s1, f1, rtol, atol)
        taken = step_taken(err, vecs, p, edges, ground, io)
        while taken == LOCATING:  # (an event inside the step: its root search's steps)
            state_after(s, f, io[IO_H], p, k, s1, f1)
            taken = location_step(vecs, p, io)
        if taken == FAILED:
            break
        if taken == REJECTED:
            continue
        if sample_dt > 0.0:  # the samples inside the accepted step, (t, t + dt]
            t, n, i_next = io[IO_T], int(io[IO_N_SMP]), int(io[IO_I_NEXT])
            stance, front, lp = int(io[IO_STANCE]), int(io[IO_FRONT]), io[IO_LP]
            fx, fy = p[P_FOOT_X], p[P_FOOT_Y]
            while i_next * sample_dt <= t + io[IO_DT]:
                ts = i_next * sample_dt
                state_after(s, f, ts - t, p, k, com, vecs[W_SE2])
                _legs(ts, com, segs, stance, fx, fy, legs)
                buf = _write_sample(buf, n, ts, com, legs, lp, stance, fx, fy, front)
                n += 1
                i_next += 1
            io[IO_N_SMP], io[IO_I_NEXT] = n, i_next
        if not step_accepted(vecs, mass, gravity, stiffness, rest, io):
            break
    return buf


@njit(cache=True)
def advance_run(work: tuple, rec: np.ndarray, dirty: int, end: np.ndarray, segs: np.ndarray,
                buf: np.ndarray, mass: float, gravity: float, stiffness: float, rest: float,
                code: int, sp: np.ndarray, edges: np.ndarray, levels: np.ndarray,
                state: np.ndarray, steps: int, apex_stop: int, stance_timeout: float,
                sample_dt: float, work_limit: int) -> tuple:
    """A run of the hybrid loop up to its next stance, whose steps it leaves to the caller.

    With io[IO_RESUME] (the workspace's mailbox) 0 it starts the run from ``state`` and
    ``segs``; else it goes on after the stance it stopped for, whose end the caller has left
    in io (:mod:`slipmj.analytic.stance`). Returns ``(STANCE_WANTED, buf)`` at the next
    touchdown, with the stance's start in io and the workspace, or ``(RUN_DONE, buf)`` at the
    run's end: the end state in ``end`` and ``segs``, and io's IO_OUTCOME, IO_DRIFT, IO_ROWS
    and IO_N_SMP (the rows of ``buf``, the sample buffer, grown as needed) set; see
    :func:`run_hybrid_into` for the rest. A batch runs several at once
    (:func:`slipmj.analytic.batch.run_range`), one sweep point after another in each."""
    vecs, _k, mp, hs, p, levs, _no_samples, io = work
    s, f = vecs[W_S], vecs[W_F]
    com0, com, legs = vecs[W_COM0], vecs[W_COM], vecs[W_LEGS]
    # what the strategy's kernels are given: the model (mp), the hybrid state (hs)
    mp[0], mp[1], mp[2], mp[3] = mass, gravity, stiffness, rest
    at_apex = decides_at_apex(code)
    sampling = sample_dt > 0.0
    footfalls = edges.shape[0] == 0
    n_lev = levels.shape[0]
    lev, lev_next = levs[0], levs[1]
    ground = lev if footfalls else levels
    resume = io[IO_RESUME] != 0.0
    if resume:  # after a stance: the loop's state from the mailbox
        t, h, drift, lp, e0 = io[IO_T], io[IO_H], io[IO_DRIFT], io[IO_LP], io[IO_E0]
        n_smp, i_next = int(io[IO_N_SMP]), int(io[IO_I_NEXT])
        stance, front, row, nxt = int(io[IO_STANCE]), int(io[IO_FRONT]), int(io[IO_ROW]), \
            int(io[IO_NXT])
        outcome = -1
    else:
        for r in range(min(dirty, steps + 1)):
            for c in range(N_REC):
                rec[r, c] = np.nan
        t = state[ST_T]
        copy_into(s, state[ST_X:ST_VY + 1])
        lp = state[ST_LP]
        e0 = state[ST_E0]
        n_smp = 0
        i_next = int(state[ST_NEXT_SAMPLE])
        h = INITIAL_STEP
        outcome = -1
        set_stance_params(p, mass, gravity, stiffness, rest, state[ST_FOOT_X], state[ST_FOOT_Y])
        if state[ST_PHASE] == PHASE_STANCE:
            stance = int(state[ST_LEG])
            front = 1 - stance
            row = 0
            phi_td, _ = takeoff_map(s[0] - p[P_FOOT_X], s[1] - p[P_FOOT_Y], s[2], s[3])
            rec[0, REC_TD_T], rec[0, REC_TD_PHI], rec[0, REC_LEG] = t, phi_td, float(stance)
            rec[0, REC_TD_FOOT_X], rec[0, REC_TD_FOOT_Y] = p[P_FOOT_X], p[P_FOOT_Y]
            spring = leg_length(s, p)
        else:
            stance = -1
            front = int(state[ST_LEG])
            row = -1  # the flight before the first touchdown belongs to no step
            spring = rest
        # Footfall ground: the current level lives in `lev`, read by the same code as a block
        # terrain of one block; `nxt` indexes the level of the coming touchdown.
        nxt = 1 if stance >= 0 else 0
        lev[0] = state[ST_FOOT_Y] if stance >= 0 else levels[0]
        drift = 0.0
        if math.isnan(e0):
            e0 = energy(mass, gravity, stiffness, rest, s[1], s[2], s[3], spring)

    while outcome < 0:
        if stance >= 0:
            # ---- stance of leg `stance`, foot at (x_f, y_f); the other leg swings ----
            fx, fy = p[P_FOOT_X], p[P_FOOT_Y]
            if not resume:
                # The leg length of the last accepted state, which its takeoff guard and its
                # energy share (one square root a state).
                leg = leg_length(s, p)
                at_rest = leg >= rest * (1.0 - AT_REST)
                if at_rest and (s[0] - fx) * s[2] + (s[1] - fy) * s[3] >= 0.0:
                    outcome = NO_COMPRESSION  # moving away from the foot: cannot load
                    break
                rhs(s, p, f)
                io[IO_T], io[IO_H], io[IO_T_LIMIT], io[IO_WORK] = t, h, t + stance_timeout, 0.0
                io[IO_LEG], io[IO_E0], io[IO_DRIFT], io[IO_END] = leg, e0, drift, STANCE_GOES_ON
                io[IO_STANCE], io[IO_FRONT], io[IO_LP], io[IO_ROW], io[IO_NXT] = \
                    stance, front, lp, row, nxt
                io[IO_N_SMP], io[IO_I_NEXT] = n_smp, i_next
                io[IO_RESUME] = 1.0
                return STANCE_WANTED, buf
            resume = False
            if io[IO_END] >= 0.0:
                outcome = int(io[IO_END])
            if outcome >= 0:
                break

            # ---- takeoff: eq. 4 for the leg leaving the ground; the strategy sets the swings --
            phi_to, w_to = takeoff_map(s[0] - fx, s[1] - fy, s[2], s[3])
            rec[row, REC_TO_T], rec[row, REC_TO_VX], rec[row, REC_TO_VY] = t, s[2], s[3]
            rec[row, REC_TO_PHI], rec[row, REC_TO_PHIDOT] = phi_to, w_to
            if s[3] <= 0.0:
                outcome = NO_APEX
                break
            hind = stance
            front = 1 - stance
            phi_f, w_f = segment_angle(segs[front], t)
            hs[H_T] = t
            copy_into(hs, s, H_X)
            hs[H_PHI0 + 2 * hind], hs[H_PHI0 + 2 * hind + 1] = phi_to, w_to
            hs[H_PHI0 + 2 * front], hs[H_PHI0 + 2 * front + 1] = phi_f, w_f
            hs[H_FRONT], hs[H_FOOT_X], hs[H_FOOT_Y], hs[H_LP] = front, fx, fy, lp
            lp = takeoff_segments(code, sp, mp, hs, segs[front], segs[hind])
            rec[row, REC_LP] = lp
            stance = -1

        # ---- flight: closed form; only the front foot may land, and only from above ----
        flight_t0 = t
        copy_into(com0, s)
        t_apex = t + com0[3] / gravity
        switched = True  # footfalls: the coming touchdown's level has taken over
        if footfalls:
            lev_next[0] = levels[min(nxt, n_lev - 1)]
            # (no switch to make when the level stays: flat ground runs as it always has)
            switched = t_apex <= t or lev_next[0] == lev[0]
            if switched:
                lev[0] = lev_next[0]
        t_ground = com_landing_time(t, com0[0], com0[1], com0[2], com0[3], gravity, edges,
                                    lev_next if footfalls else levels)
        seg = segs[front]
        ta = t
        scan, phi_k, rate_k, ca, clear = _scan_start(ta, flight_t0, com0, seg, gravity, rest,
                                                     edges, ground)
        t_k = ta
        t_event = t_ground
        landed = False
        tripped = False
        land_level = 0.0
        work = 0
        # A rule that decides at the apex: the scan stops there once for the new motions.
        apex_due = at_apex and flight_t0 < t_apex < t_ground
        # A run that ends at this apex (moving backward, or apex_stop) needs no scan past it:
        # no later landing, trip or work limit changes its outcome (see after the loop).
        ends_at_apex = flight_t0 <= t_apex and (
            com0[2] <= 0.0 or (apex_stop > 0 and row + 1 == apex_stop))
        # The scan; a rule that decides at the apex stops it there once (the inner loop is
        # left for that, so that nothing it rebinds, the sample buffer, costs numba's
        # reference counting at every scan point).
        while True:
            decide = False
            while ta < t_ground and not (landed or tripped):
                work += 1
                if work > work_limit:
                    outcome = STEP_LIMIT
                    t_event = ta
                    break
                if apex_due and ta >= t_apex:
                    decide = True
                    break
                if ends_at_apex and ta >= t_apex:
                    break
                tb = min(ta + scan, t_ground)
                if (apex_due or not switched) and tb >= t_apex:  # (apex decision, footfalls)
                    tb = t_apex
                if footfalls and tb != t_apex:
                    # Flat ground: where the foot surely stays on its side (or rises above), the
                    # scan point's outcome is known without evaluating the motion.
                    side = _foot_side(tb, flight_t0, com0, seg, gravity, rest, ground[0], t_k,
                                      phi_k, rate_k)
                    if side > 0 or (side < 0 and not clear):
                        clear = clear or side > 0
                        ta = tb
                        continue
                xb, yb, _, _, phi_k, rate_k = _foot(tb, flight_t0, com0, seg, gravity, rest)
                t_k = tb
                cb = cell(edges, xb)
                # Walk through the step edges the foot crossed in (ta, tb], one block at a time.
                while True:
                    if ca == cb:
                        level = ground[ca]
                        if clear and yb - level <= 0.0:
                            t_event = _foot_root(ta, tb, level, True, flight_t0, com0, seg,
                                                 gravity, rest)
                            landed, land_level = True, level
                        clear = clear or yb - level > 0.0  # a foot below ground came back above
                        break
                    c_next = ca + 1 if cb > ca else ca - 1
                    edge = edges[ca] if cb > ca else edges[ca - 1]
                    tc = _foot_root(ta, tb, edge, False, flight_t0, com0, seg, gravity, rest)
                    _, yc, _, _, _, _ = _foot(tc, flight_t0, com0, seg, gravity, rest)
                    if clear and yc - ground[ca] <= 0.0:  # landed on this block before the edge
                        t_event = _foot_root(ta, tc, ground[ca], True, flight_t0, com0, seg,
                                             gravity, rest)
                        landed, land_level = True, ground[ca]
                        break
                    clear = clear or yc - ground[ca] > 0.0
                    if clear and yc - ground[c_next] <= 0.0:  # the foot meets a riser
                        t_event = tc
                        tripped = True
                        break
                    clear = clear or yc - ground[c_next] > 0.0
                    ta, ca = tc, c_next
                if not (switched or landed) and tb == t_apex:
                    # footfalls: the apex; the coming touchdown's ground takes over. A foot below
                    # it lands only once it comes down onto it from above, as a foot below the
                    # ground after takeoff does.
                    switched = True
                    lev[0] = lev_next[0]
                    clear = yb - lev[0] > 0.0
                ta, ca = tb, cb
            if not decide:
                break
            apex_due = False
            if sampling:  # up to the apex with the old motions
                buf, n_smp, i_next = _flight_samples(
                    t_apex, buf, n_smp, i_next, sample_dt, flight_t0, com0, gravity, segs,
                    lp, front, com, legs)
            _flight_com(t_apex, flight_t0, com0, gravity, com)
            _legs(t_apex, com, segs, -1, 0.0, 0.0, legs)
            hs[H_T] = t_apex
            copy_into(hs, com, H_X)
            copy_into(hs, legs, H_PHI0)
            hs[H_X + 3] = 0.0
            hs[H_FRONT], hs[H_FOOT_X], hs[H_FOOT_Y], hs[H_LP] = \
                front, p[P_FOOT_X], p[P_FOOT_Y], lp
            lp = apex_segments(code, sp, mp, hs, segs[front], segs[1 - front])
            if row >= 0:
                rec[row, REC_LP] = lp
            # (a foot the new motion puts below ground passes through it, as after takeoff)
            scan, phi_k, rate_k, ca, clear = _scan_start(ta, flight_t0, com0, seg, gravity,
                                                         rest, edges, ground)
            t_k = ta
            work -= 1  # (the scan goes on with this scan point, counted once)
        t_end = t_event
        if flight_t0 <= t_apex <= t_event:
            if row >= 0:
                rec[row, REC_APEX_T] = t_apex
                rec[row, REC_APEX_VX] = com0[2]
                y_apex = com0[1] + com0[3] ** 2 / (2.0 * gravity)
                rec[row, REC_APEX_Y_ABS] = y_apex
                rec[row, REC_APEX_Y] = y_apex - height(edges, ground,
                                                       com0[0] + com0[2] * (t_apex - t))
            if com0[2] <= 0.0:
                outcome = BACKWARD
                t_end = t_apex
            elif apex_stop > 0 and row + 1 == apex_stop:
                outcome = COMPLETED
                t_end = t_apex
        if outcome < 0:
            if tripped:
                outcome = TRIP
            elif not landed:
                outcome = NO_TOUCHDOWN
        if sampling:
            buf, n_smp, i_next = _flight_samples(t_end, buf, n_smp, i_next, sample_dt,
                                                 flight_t0, com0, gravity, segs, lp, front,
                                                 com, legs)
        t = t_end
        _flight_com(t, flight_t0, com0, gravity, s)
        if t_end == t_apex and outcome >= 0:
            s[3] = 0.0  # exactly at the apex
        if outcome >= 0:
            break

        # ---- touchdown of the front leg: it becomes the stance leg ----
        row += 1
        stance = front
        front = 1 - stance
        phi_td, _ = segment_angle(segs[stance], t)
        p[P_FOOT_X] = foot_x(s[0], phi_td, rest)
        p[P_FOOT_Y] = land_level
        rec[row, REC_TD_T], rec[row, REC_TD_PHI] = t, phi_td
        rec[row, REC_TD_FOOT_X], rec[row, REC_LEG] = p[P_FOOT_X], float(stance)
        rec[row, REC_TD_FOOT_Y] = land_level
        nxt += 1
        e = energy(mass, gravity, stiffness, rest, s[1], s[2], s[3], rest)
        drift = max(drift, abs(e - e0) / e0)
        if row == steps:
            outcome = COMPLETED

    # Runs that end on the ground (no_apex: at the takeoff instant) report the stance leg's
    # geometric angle, which at takeoff is eq. 4's.
    in_stance = stance >= 0
    end_stance = stance if in_stance else -1
    _legs(t, s, segs, end_stance, p[P_FOOT_X], p[P_FOOT_Y], legs)
    if sampling and (n_smp == 0 or buf[n_smp - 1, SMP_T] < t):
        buf = _write_sample(buf, n_smp, t, s, legs, lp, end_stance, p[P_FOOT_X], p[P_FOOT_Y],
                            front)
        n_smp += 1
    end[ST_PHASE] = PHASE_STANCE if in_stance else PHASE_FLIGHT
    end[ST_T] = t
    copy_into(end, s, ST_X)
    end[ST_LEG] = float(end_stance if in_stance else front)
    end[ST_FOOT_X] = p[P_FOOT_X] if in_stance else math.nan
    end[ST_FOOT_Y] = p[P_FOOT_Y] if in_stance else math.nan
    end[ST_LP] = lp
    end[ST_E0] = e0
    end[ST_NEXT_SAMPLE] = i_next
    io[IO_N_SMP], io[IO_OUTCOME], io[IO_DRIFT], io[IO_ROWS] = n_smp, outcome, drift, row + 1
    io[IO_RESUME] = 0.0
    return RUN_DONE, buf


@njit(cache=True)
def end_legs(end: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """Both legs' [phi0, phi0', phi1, phi1'] at an end state (geometry for the stance leg)."""
    legs = np.empty(4)
    stance = int(end[ST_LEG]) if end[ST_PHASE] == PHASE_STANCE else -1
    _legs(end[ST_T], end[ST_X:ST_VY + 1], segs, stance, end[ST_FOOT_X], end[ST_FOOT_Y], legs)
    return legs

