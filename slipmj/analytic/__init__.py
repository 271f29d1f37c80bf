"""The exact analytic engine: the paper's hybrid model, integrated to tight tolerance.

``run(start, strategy, params, settings, terrain=...)`` is what
``slipmj.simulate(..., engine="analytic")`` calls; ``apex_map`` is the apex-to-apex return map
of :mod:`slipmj.stability.reduction`.

The compiled loop (:mod:`.engine`) runs at most ``CHUNK_STEPS`` steps per call and this module
chains the calls, so a long run returns to Python every few milliseconds: Ctrl-C and SIGTERM
reach it there (no signal can interrupt compiled code), and the run stops within a chunk.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from slipmj import outcomes
from slipmj.analysis import make_result
from slipmj.analytic import batch as _batch
from slipmj.analytic import engine as _engine
from slipmj.analytic.batch import gait_start
from slipmj.analytic.engine import (
    N_ST,
    PHASE_FLIGHT,
    PHASE_STANCE,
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
)
from slipmj.control import takeoff_map
from slipmj.interrupts import signals_held
from slipmj.mechanics import attack_to_leg_angle, energy, start_state
from slipmj.params import (
    STEP_BYTES,
    GaitInit,
    ModelParams,
    ParameterError,
    RunSettings,
    check_memory,
    sample_budget_error,
    sample_limit,
)
from slipmj.result import SimResult, Trajectory, step_records_from_array
from slipmj.starts import ApexStart, HybridState, apex_state, start_kind
from slipmj.strategies import Pendulum, Strategy
from slipmj.strategies import check as check_strategy
from slipmj.strategies.base import H_FOOT_X, H_FOOT_Y, H_FRONT, H_LP, H_PHI0, H_T, H_X, N_H, N_MP
from slipmj.strategies.compiled import builtin as builtin_compiled
from slipmj.strategies.compiled import for_strategy
from slipmj.swing import SEG_N, hold_segment
from slipmj.terrain import Terrain
from slipmj.terrain import check as check_terrain

RECORD_COLUMNS = {
    "td_t": _engine.REC_TD_T, "td_phi": _engine.REC_TD_PHI, "td_foot_x": _engine.REC_TD_FOOT_X,
    "leg": _engine.REC_LEG, "to_t": _engine.REC_TO_T, "to_vx": _engine.REC_TO_VX,
    "to_vy": _engine.REC_TO_VY, "to_phi": _engine.REC_TO_PHI,
    "to_phidot": _engine.REC_TO_PHIDOT, "lp": _engine.REC_LP, "apex_t": _engine.REC_APEX_T,
    "apex_vx": _engine.REC_APEX_VX, "apex_y": _engine.REC_APEX_Y,
    "td_foot_y": _engine.REC_TD_FOOT_Y, "apex_y_abs": _engine.REC_APEX_Y_ABS,
}

CHUNK_STEPS = 500       # steps per compiled call (~10 ms): the latency of Ctrl-C
WORK_LIMIT = 50_000     # integrator steps per stance / scan intervals per flight (step_limit)
STANCE_SLACK = 1e-7     # relative: a stance state may have its spring this much past l0
# (MuJoCo touchdown states, interpolated within a physics step, are up to ~1e-9 past it)


class Prepared:
    """A start turned into the compiled engine's inputs: the ``ST_*`` state vector, both
    legs' swing motions (2, SEG_N), the strategy's code and kernel parameters, the ground."""

    def __init__(self, start: Any, strategy: Strategy | None, params: ModelParams,
                 terrain: Terrain | None, sample_dt: float = 0.0) -> None:
        kind = start_kind(start)
        strategy = check_strategy(strategy)
        if kind == "apex" and strategy.has_pendulum:
            raise ParameterError(
                "an apex start (ApexStart) has no swing-leg state, which the pendulum strategy "
                "needs: start from a GaitInit (touchdown) or a HybridState")
        self.strategy = strategy.resolved(start)
        self.code = self.strategy.code
        self.sp = self.strategy.kernel_params(start)
        self.compiled = for_strategy(self.strategy)  # the engines' compiled functions for it
        self.mp = np.array([params.mass, params.gravity, params.stiffness, params.rest_length])
        self.terrain = check_terrain(terrain)
        self.edges = np.ascontiguousarray(self.terrain.edges, dtype=float)
        self.levels = np.ascontiguousarray(self.terrain.levels, dtype=float)
        self.params = params
        self.state, self.segs = self._initial(start, params)
        self.state[ST_NEXT_SAMPLE] = math.ceil(self.state[ST_T] / sample_dt - 1e-9) \
            if sample_dt > 0.0 else 0.0

    def _start_segment(self, leg: int, is_front: bool, t: float, com, phi, phidot, front: int,
                       foot: tuple[float, float], lp: float) -> np.ndarray:
        """The strategy's start kernel for ``leg`` at the start state."""
        hs = np.full(N_H, math.nan)
        hs[H_T], hs[H_X:H_X + 4] = t, com
        hs[H_PHI0:H_PHI0 + 4] = phi[0], phidot[0], phi[1], phidot[1]
        hs[H_FRONT], (hs[H_FOOT_X], hs[H_FOOT_Y]), hs[H_LP] = front, foot, lp
        return self.compiled.start_segment(self.code, self.sp, self.mp, hs, leg, is_front)

    def _initial(self, start: Any, params: ModelParams) -> tuple[np.ndarray, np.ndarray]:
        g, l0 = params.gravity, params.rest_length
        lp = self.strategy.lp0 if self.strategy.has_pendulum else math.nan
        state = np.full(N_ST, math.nan)
        segs = np.zeros((2, SEG_N))
        if isinstance(start, GaitInit) and self.compiled is builtin_compiled():
            # the batch's compiled start set-up, one implementation (built-in rules)
            gait_start(self.code, self.sp, lp, g, l0, start.speed, start.vy0, start.attack_deg,
                       start.phi0, self.terrain.height(0.0), state, segs, np.empty(N_MP),
                       np.empty(N_H))
            return state, segs
        if isinstance(start, GaitInit):  # (a rule of the user's: its own start kernel)
            x, y, vx, vy = start_state(start.speed, start.vy0, start.attack_deg, l0)
            state[ST_PHASE], state[ST_LEG] = PHASE_STANCE, 0.0
            foot = (0.0, self.terrain.height(0.0))
            state[ST_FOOT_X], state[ST_FOOT_Y] = foot
            state[ST_T], state[ST_X:ST_VY + 1] = 0.0, (x, y, vx, vy)
            phi_td = attack_to_leg_angle(start.attack_deg)
            segs[0] = hold_segment(phi_td)
            segs[1] = self._start_segment(1, False, 0.0, (x, y, vx, vy),
                                          (phi_td, start.phi0), (0.0, 0.0), 1, foot, lp)
        else:
            hs = apex_state(start) if isinstance(start, ApexStart) else start
            if hs.lp is not None and self.strategy.has_pendulum:
                lp = hs.lp
            com = (hs.x, hs.y, hs.vx, hs.vy)
            state[ST_T], state[ST_X:ST_VY + 1] = hs.t, com
            state[ST_LEG] = float(hs.leg)
            other = 1 - hs.leg
            if hs.phase == "stance":
                foot_y = self.terrain.height(hs.foot_x) if hs.foot_y is None else hs.foot_y
                length = math.hypot(hs.x - hs.foot_x, hs.y - foot_y)
                if length > l0 * (1.0 + STANCE_SLACK):
                    raise ParameterError(
                        f"a stance state's spring cannot be longer than the rest length "
                        f"{l0:g} m: the CoM is {length:.9g} m from the foot")
                state[ST_PHASE], state[ST_FOOT_X], state[ST_FOOT_Y] = \
                    PHASE_STANCE, hs.foot_x, foot_y
                phi, rate = takeoff_map(hs.x - hs.foot_x, hs.y - foot_y, hs.vx, hs.vy)
                segs[hs.leg] = hold_segment(phi)
                angles, rates = list(hs.phi), list(hs.phidot)
                angles[hs.leg], rates[hs.leg] = phi, rate
                segs[other] = self._start_segment(other, False, hs.t, com, angles, rates,
                                                  other, (hs.foot_x, foot_y), lp)
            else:
                state[ST_PHASE] = PHASE_FLIGHT
                front, nan2 = hs.leg, (math.nan, math.nan)
                apex = isinstance(start, ApexStart)  # no leg state: the kernels get NaN
                angles, rates = (nan2, nan2) if apex else (hs.phi, hs.phidot)
                segs[front] = self._start_segment(front, True, hs.t, com, angles, rates,
                                                  front, nan2, lp)
                if apex:  # the hind leg starts where the front one is
                    phi_h, w_h = self.compiled.evaluate_segment(segs[front], hs.t)[:2]
                    angles, rates = (phi_h, phi_h), (w_h, w_h)
                segs[other] = self._start_segment(other, False, hs.t, com, angles, rates,
                                                  front, nan2, lp)
        state[ST_LP] = lp
        state[ST_E0] = math.nan  # computed by the engine from the start state
        return state, segs

    def call(self, settings: RunSettings, steps: int, *, apex_stop: int = 0,
             sample_dt: float = 0.0):
        p = self.params
        # every compiled run allocates its (steps + 1)-row record array here: the one check
        # that no caller (a sweep, stability's settle, robustness's orbit steps) passes the
        # budget, whatever limits are in force
        check_memory(f"the per-step records of {steps} steps", (steps + 1) * STEP_BYTES,
                     "fewer steps")
        with signals_held():
            return self.compiled.run_hybrid(
                p.mass, p.gravity, p.stiffness, p.rest_length, self.code, self.sp, self.edges,
                self.levels, self.state, self.segs, steps, apex_stop, settings.stance_timeout,
                settings.rtol, settings.atol, float(sample_dt), WORK_LIMIT)


def run_raw(init: Any, params: ModelParams, settings: RunSettings, *, sample_dt: float = 0.0,
            strategy: Strategy | None = None, terrain: Terrain | None = None):
    """The compiled engine's plain-array output for a whole run, chained over chunks:
    ``(outcome_code, records, end_state, max_energy_drift, samples)`` with ``records`` of shape
    ``(steps + 1, N_REC)`` as one call would give; used by sweeps."""
    prep = Prepared(init, strategy, params, terrain, sample_dt)
    code, rec, end, _segs, drift, samples, _prep = _run_chunks(prep, settings, sample_dt)
    return code, rec, end, drift, samples


def _run_chunks(prep: Prepared, settings: RunSettings, sample_dt: float):
    rows, chunks = [], []
    drift = 0.0
    n_samples, limit = 0, sample_limit("analytic")
    remaining = settings.steps
    while True:
        n = min(CHUNK_STEPS, remaining)
        code, rec, end, segs, d, smp = prep.call(settings, n, sample_dt=sample_dt)
        drift = max(drift, d)
        if smp.shape[0]:
            chunks.append(smp)
            n_samples += smp.shape[0]
            if n_samples > limit:
                raise sample_budget_error("analytic", sample_dt, float(end[ST_T]))
        remaining -= n
        # A chunk that reached its last touchdown hands its state to the next; its last row
        # (that touchdown) is the next chunk's first.
        if code == outcomes.COMPLETED and remaining > 0:
            rows.append(rec[:n])
            prep.state, prep.segs = end, segs  # (end carries E0 and the next sample)
            if prep.terrain.is_footfalls:  # the next call's touchdown 1 is this one's n + 1
                prep.levels = prep.levels[min(n, len(prep.levels) - 1):]
            continue
        rows.append(rec)
        break
    rec = rows[0] if len(rows) == 1 else np.concatenate(rows)
    samples = chunks[0] if len(chunks) == 1 else (
        np.concatenate(chunks) if chunks else np.empty((0, _engine.N_SMP)))
    return code, rec, end, segs, drift, samples, prep


def run(init: Any, params: ModelParams | None = None, settings: RunSettings | None = None,
        *, sample_dt: float | None = None, strategy: Strategy | None = None,
        terrain: Terrain | None = None) -> SimResult:
    """Simulate one gait from ``init`` (GaitInit, ApexStart or HybridState) with ``strategy``
    (default: the paper's Pendulum) on ``terrain`` (default flat); ``sample_dt`` (s) also
    returns the trajectory sampled at that rate."""
    params = params or ModelParams()
    settings = settings or RunSettings()
    prep = Prepared(init, strategy, params, terrain, sample_dt or 0.0)
    code, rec, end, _segs, drift, samples, prep = _run_chunks(prep, settings, sample_dt or 0.0)
    steps = step_records_from_array(rec, RECORD_COLUMNS)
    return make_result(
        engine="analytic", params=params, init=init, settings=settings,
        outcome=outcomes.name(code), steps=steps,
        columns=classification_columns(rec, len(steps)),  # (the rows the steps came from)
        end_t=float(end[ST_T]), energy_drift=float(drift),
        trajectory=trajectory_from_samples(samples, params) if sample_dt else None,
        strategy=prep.strategy, terrain=prep.terrain)


def classification_columns(rec: np.ndarray, rows: int
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (apex_vx, apex_y, lp) columns of a record array's first ``rows`` rows (steps 1 to
    ``rows``, NaN where an event did not happen): what the Fig. 2 classification,
    :func:`slipmj.analysis.periodicity`, reads."""
    return rec[:rows, _engine.REC_APEX_VX], rec[:rows, _engine.REC_APEX_Y], \
        rec[:rows, _engine.REC_LP]


BATCH_BUDGET = CHUNK_STEPS  # steps per compiled batch call: the same Ctrl-C latency as a run
KEEP = {"none": 0, "completed": 1, "all": 2}


@dataclass(frozen=True)
class BatchRuns:
    """What :func:`run_batch` returns: one entry per start, as plain arrays.

    code: outcome codes (:mod:`slipmj.outcomes`; ``outcome`` gives the names); steps: steps
    survived (touchdown i+1 reached); energy_drift: largest relative energy error of each run;
    end, end_segs: the hybrid state each run ended in (``ST_*`` rows) and both legs' swing
    motions there (``end_state(i)`` turns one into a HybridState); record_rows, records: the
    per-step record arrays (``(steps + 1, N_REC)``, columns ``RECORD_COLUMNS``, as
    ``run_raw`` gives them) of the runs asked for with ``records=``, in point order.
    """

    code: np.ndarray
    steps: np.ndarray
    energy_drift: np.ndarray
    end: np.ndarray
    end_segs: np.ndarray
    record_rows: np.ndarray
    records: np.ndarray

    @property
    def outcome(self) -> np.ndarray:
        """Outcome names, an object array."""
        return np.asarray(outcomes.NAMES, dtype=object)[self.code]

    def end_state(self, i: int) -> HybridState:
        return end_hybrid_state(self.end[i], self.end_segs[i])


def run_batch(starts: Any, strategy: Strategy | None = None, params: ModelParams | None = None,
              settings: RunSettings | None = None, terrain: Terrain | None = None, *,
              records: str = "none", apex_stop: int = 0) -> BatchRuns:
    """Run many starts with the same strategy, model, settings and ground, Python once per
    batch: the runs are those ``run`` (``slipmj.simulate``) makes, to the last bit.

    starts: a ``(B, 5)`` array of GaitInit values (columns speed, vy0, attack_deg, phi0, lp0,
        as :data:`slipmj.sweep.grid.AXES`), whose start set-up is compiled too; or a sequence
        of starts (GaitInit, ApexStart, HybridState), prepared one by one in Python.
    records: "none", "completed" (the record arrays of the runs that completed) or "all".
    apex_stop: > 0 ends every run at the apex of that step (as :func:`apex_map`; "completed").
    Each compiled call runs about BATCH_BUDGET steps, so Ctrl-C is answered within ~10 ms.
    Runs longer than CHUNK_STEPS steps are chained in chunks as ``run`` chains them.
    """
    params = params or ModelParams()
    settings = settings or RunSettings()
    strategy = check_strategy(strategy)
    terrain = check_terrain(terrain)
    if records not in KEEP:
        raise ParameterError(f"records must be one of {', '.join(KEEP)}, got {records!r}")
    if isinstance(apex_stop, bool) or not isinstance(apex_stop, int) or apex_stop < 0:
        raise ParameterError(f"apex_stop must be an integer >= 0, got {apex_stop!r}")
    compiled = for_strategy(strategy)
    gaits, states, segs, sps, lps = _batch_inputs(starts, strategy, params, terrain, compiled)
    n = max(gaits.shape[0], states.shape[0])
    out_code = np.zeros(n, dtype=np.int64)
    out_steps = np.zeros(n, dtype=np.int64)
    out_drift = np.zeros(n)
    out_end = np.zeros((n, N_ST))
    out_segs = np.zeros((n, 2, SEG_N))
    if settings.steps > CHUNK_STEPS:  # chained per run, exactly as run() chains it
        return _batch_chained(gaits, states, segs, sps, lps, strategy, params, settings,
                              terrain, KEEP[records], apex_stop)
    p = params
    edges = np.ascontiguousarray(terrain.edges, dtype=float)
    levels = np.ascontiguousarray(terrain.levels, dtype=float)
    rows, recs = [], []
    lanes = compiled.new_lanes(p.mass, p.gravity, p.stiffness, p.rest_length, settings.steps)
    i = ended = 0
    while ended < n:
        with signals_held():
            i, n_ended, kept_rows, kept = compiled.run_range(  # (a rule of the user's: its own)
                gaits, states, segs, sps, lps, strategy.code, p.mass, p.gravity, p.stiffness,
                p.rest_length, edges, levels, terrain.height(0.0), settings.steps, apex_stop,
                settings.stance_timeout, settings.rtol, settings.atol, WORK_LIMIT, lanes, i,
                BATCH_BUDGET, KEEP[records], out_code, out_steps, out_drift, out_end, out_segs)
        ended += n_ended
        if len(kept_rows):
            rows.append(kept_rows)
            recs.append(kept)
    record_rows = np.concatenate(rows) if rows else np.zeros(0, dtype=np.int64)
    order = np.argsort(record_rows)  # (the runs end in no particular order)
    return BatchRuns(
        code=out_code, steps=out_steps, energy_drift=out_drift, end=out_end, end_segs=out_segs,
        record_rows=record_rows[order],
        records=np.concatenate(recs)[order] if recs else np.zeros((0, settings.steps + 1,
                                                                   _engine.N_REC)))


def _batch_inputs(starts: Any, strategy: Strategy, params: ModelParams, terrain: Terrain,
                  compiled: Any):
    """The compiled batch's inputs: (gaits, states, segs, sps, lps); either ``gaits`` has a
    row per point (GaitInit values) or ``states``/``segs`` do (prepared starts). A rule of the
    user's has its GaitInit rows prepared as ``run`` prepares them (its own start kernel)."""
    if isinstance(starts, np.ndarray) and starts.dtype.kind == "f":
        gaits = _checked_gait_rows(starts)
        if compiled is builtin_compiled():
            sps, lps = _gait_kernel_rows(strategy, gaits)
            return (gaits, np.zeros((0, N_ST)), np.zeros((0, 2, SEG_N)), sps, lps)
        starts = [_gait_init(row) for row in gaits]
    preps = [Prepared(s, strategy, params, terrain) for s in starts]
    if not preps:
        return (np.zeros((0, _batch.N_GAIT)), np.zeros((0, N_ST)), np.zeros((0, 2, SEG_N)),
                np.zeros((0, 1)), np.zeros(0))
    return (np.zeros((0, _batch.N_GAIT)), np.stack([q.state for q in preps]),
            np.stack([q.segs for q in preps]), np.stack([q.sp for q in preps]),
            np.array([q.state[ST_LP] for q in preps]))


_GAIT_FIELDS = ("speed", "vy0", "attack_deg", "phi0", "lp0")


def _gait_init(row: np.ndarray) -> GaitInit:
    """The GaitInit of one (5,) row of GaitInit values."""
    return GaitInit(**dict(zip(_GAIT_FIELDS, map(float, row), strict=True)))


def _checked_gait_rows(starts: np.ndarray) -> np.ndarray:
    gaits = np.ascontiguousarray(starts, dtype=float)
    if gaits.ndim != 2 or gaits.shape[1] != _batch.N_GAIT:
        raise ParameterError(f"starts must be a (B, {_batch.N_GAIT}) array of GaitInit "
                             f"values (speed, vy0, attack_deg, phi0, lp0), got shape "
                             f"{gaits.shape}")
    check_gait_rows(gaits)
    return gaits


def check_gait_rows(gaits: np.ndarray) -> None:
    """GaitInit's own rules on every row of a (B, 5) array (ParameterError naming the value):
    each field's valid range is an interval, so its smallest and largest values decide."""
    for j, name in enumerate(_GAIT_FIELDS):
        column = gaits[:, j]
        if column.size == 0:
            continue
        if not np.all(np.isfinite(column)):
            bad = column[~np.isfinite(column)][0]
            raise ParameterError(f"{name} must be finite, got {bad!r} (starts row "
                                 f"{int(np.nonzero(~np.isfinite(column))[0][0])})")
        for value in (column.min(), column.max()):
            dataclasses.replace(_VALID_GAIT, **{name: float(value)})


_VALID_GAIT = GaitInit(speed=1.0, vy0=0.5, attack_deg=80.0, phi0=0.0, lp0=0.15)


def _gait_kernel_rows(strategy: Strategy, gaits: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each GaitInit row's strategy kernel parameters and start pendulum length, as the
    strategy resolves them for that start (``Strategy.resolved``, ``kernel_params``).

    A strategy without start defaults has one row for all; the paper's Pendulum takes l_p0 and
    vy_ref from the start where it does not set them, filled here column-wise; any other is
    asked point by point. The column-wise rows are checked against the strategy's own answer
    on the first and last point."""
    def one(row: np.ndarray) -> tuple[np.ndarray, float]:
        start = _gait_init(row)
        resolved = strategy.resolved(start)
        lp = resolved.lp0 if strategy.has_pendulum else math.nan
        return np.asarray(strategy.kernel_params(start), dtype=float), float(lp)

    b = gaits.shape[0]
    if b == 0:
        return np.zeros((0, 1)), np.zeros(0)
    sp0, lp0 = one(gaits[0])
    if type(strategy).resolved is Strategy.resolved:
        return np.tile(sp0, (b, 1)), np.full(b, lp0)
    if isinstance(strategy, Pendulum) and sp0.shape == (3,):
        sps = np.empty((b, 3))
        sps[:, 0] = sp0[0]
        sps[:, 1] = gaits[:, _batch.G_LP0] if strategy.lp0 is None else strategy.lp0
        sps[:, 2] = gaits[:, _batch.G_VY0] if strategy.vy_ref is None else strategy.vy_ref
        lps = sps[:, 1].copy()
        sp_last, lp_last = one(gaits[-1])
        if (np.array_equal(sps[0], sp0) and np.array_equal(sps[-1], sp_last)
                and lps[0] == lp0 and lps[-1] == lp_last):
            return sps, lps
    pairs = [one(row) for row in gaits]
    return np.stack([sp for sp, _ in pairs]), np.array([lp for _, lp in pairs])


def _batch_chained(gaits, states, segs, sps, lps, strategy, params, settings, terrain, keep,
                   apex_stop) -> BatchRuns:
    """run_batch for runs longer than one chunk: each run chained as ``run`` chains it."""
    if apex_stop:
        raise ParameterError(f"apex_stop needs steps <= {CHUNK_STEPS}")
    if gaits.shape[0]:
        preps = [Prepared(_gait_init(row), strategy, params, terrain) for row in gaits]
    else:
        preps = []
        compiled = for_strategy(strategy)
        for st, sg, sp in zip(states, segs, sps, strict=True):
            q = Prepared.__new__(Prepared)
            q.strategy, q.code, q.sp, q.terrain, q.params = strategy, strategy.code, sp, \
                terrain, params
            q.compiled = compiled
            q.edges = np.ascontiguousarray(terrain.edges, dtype=float)
            q.levels = np.ascontiguousarray(terrain.levels, dtype=float)
            q.state, q.segs = st.copy(), sg.copy()
            preps.append(q)
    n = len(preps)
    out = BatchRuns(code=np.zeros(n, dtype=np.int64), steps=np.zeros(n, dtype=np.int64),
                    energy_drift=np.zeros(n), end=np.zeros((n, N_ST)),
                    end_segs=np.zeros((n, 2, SEG_N)), record_rows=np.zeros(0, dtype=np.int64),
                    records=np.zeros((0, settings.steps + 1, _engine.N_REC)))
    rows, recs = [], []
    for i, prep in enumerate(preps):
        code, rec, end, end_segs, drift, _samples, _prep = _run_chunks(prep, settings, 0.0)
        out.code[i] = code
        out.steps[i] = int(np.count_nonzero(~np.isnan(rec[:, _engine.REC_TD_T]))) - 1
        out.energy_drift[i] = drift
        out.end[i], out.end_segs[i] = end, end_segs
        if keep == 2 or (keep == 1 and code == outcomes.COMPLETED):
            rows.append(i)
            recs.append(rec)
    if rows:
        out = dataclasses.replace(out, record_rows=np.array(rows, dtype=np.int64),
                                  records=np.stack(recs))
    return out


def end_hybrid_state(end: np.ndarray, segs: np.ndarray, compiled=None) -> HybridState:
    """The engine's end state as a HybridState (both legs' angles and rates included;
    ``compiled``: the strategy's compiled set, :mod:`slipmj.strategies.compiled`)."""
    legs = (compiled.end_legs if compiled is not None else _engine.end_legs)(end, segs)
    stance = end[ST_PHASE] == PHASE_STANCE
    lp = float(end[ST_LP])
    return HybridState(
        phase="stance" if stance else "flight", x=float(end[ST_X]), y=float(end[ST_Y]),
        vx=float(end[ST_VX]), vy=float(end[ST_VY]), leg=int(end[ST_LEG]),
        phi=(float(legs[0]), float(legs[2])), phidot=(float(legs[1]), float(legs[3])),
        foot_x=float(end[ST_FOOT_X]) if stance else None,
        foot_y=float(end[ST_FOOT_Y]) if stance else None,
        lp=None if math.isnan(lp) else lp, t=float(end[ST_T]))


def apex_map(state: Any, strategy: Strategy | None = None, *, n: int = 1,
             params: ModelParams | None = None, settings: RunSettings | None = None,
             terrain: Terrain | None = None) -> tuple[str, HybridState | None]:
    """The apex return map: from ``state`` (any start; typically a flight HybridState at an
    apex) run ``n`` steps and return ``(outcome, the HybridState at the apex of step n)``; the
    state is None unless the outcome is "completed". A flight start's own apex is not counted:
    step 1 begins at the first touchdown."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ParameterError(f"n must be an integer >= 1, got {n!r}")
    params = params or ModelParams()
    settings = settings or RunSettings()
    prep = Prepared(state, strategy, params, terrain)
    code, _rec, end, segs, _d, _s = prep.call(settings, n, apex_stop=n)
    if code != outcomes.COMPLETED:
        return outcomes.name(code), None
    return "completed", end_hybrid_state(end, segs, prep.compiled)


def trajectory_from_samples(samples: np.ndarray, params: ModelParams) -> Trajectory:
    """Turn the engine's sample array into a Trajectory, deriving leg lengths and energy."""
    e = _engine
    stance = samples[:, e.SMP_STANCE].astype(int)
    com = samples[:, [e.SMP_X, e.SMP_Y]]
    vel = samples[:, [e.SMP_VX, e.SMP_VY]]
    phi = samples[:, [e.SMP_PHI0, e.SMP_PHI1]]
    foot = samples[:, e.SMP_FOOT_X]
    foot_y = samples[:, e.SMP_FOOT_Y]
    in_stance = stance >= 0
    xr = com[:, 0] - foot
    yr = com[:, 1] - np.where(in_stance, foot_y, 0.0)
    spring = np.where(in_stance, np.hypot(xr, yr), params.rest_length)
    leg_length = np.full((len(samples), 2), params.rest_length)
    rows = np.nonzero(in_stance)[0]
    leg_length[rows, stance[rows]] = spring[rows]
    phi_ref = phi.copy()
    phi_ref[rows, stance[rows]] = np.nan
    force = np.zeros((len(samples), 2))  # spring force on the body along foot-to-CoM, N
    push = params.stiffness * (params.rest_length - spring[rows]) / spring[rows]
    force[rows, 0] = push * xr[rows]
    force[rows, 1] = push * yr[rows]
    # The same compiled energy function, applied to whole columns at once.
    total = energy(params.mass, params.gravity, params.stiffness, params.rest_length,
                   np.ascontiguousarray(com[:, 1]), np.ascontiguousarray(vel[:, 0]),
                   np.ascontiguousarray(vel[:, 1]), spring)
    return Trajectory(
        t=samples[:, e.SMP_T].copy(), com=com, com_vel=vel, phi=phi,
        phidot=samples[:, [e.SMP_PHIDOT0, e.SMP_PHIDOT1]].copy(), lp=samples[:, e.SMP_LP].copy(),
        stance_leg=stance, front_leg=samples[:, e.SMP_FRONT].astype(int),
        stance_foot_x=foot.copy(), leg_length=leg_length, energy=total, phi_ref=phi_ref,
        hip_torque=np.zeros((len(samples), 2)), grf=force, stance_foot_y=foot_y.copy())
