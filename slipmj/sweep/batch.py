"""What one sweep task does on a worker: run a batch of grid points and summarise each run.

This module is imported once per worker process (Dask pickles :func:`run_batch` by reference),
and with it the compiled analytic engine, which numba loads from its on-disk cache: no task
recompiles anything.

Each point becomes one row of :data:`COLUMNS`. The classification is
:func:`slipmj.analysis.periodicity`, the same function ``slipmj.simulate`` uses, applied to the
engine's plain record arrays, so a sweep row and a ``simulate`` result always agree.
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping
from typing import Any

import numpy as np

from slipmj import analytic, outcomes
from slipmj.analysis import periodicity
from slipmj.analytic import engine as _engine
from slipmj.params import GaitInit, ModelParams, RunSettings, no_limits
from slipmj.result import SimResult
from slipmj.sweep.grid import AXES

# Result columns: the grid point, how the run ended and its Fig. 2 classification.
#   point: index of the point in the grid (Grid.points() row); outcome: slipmj.outcomes name;
#   steps: steps survived (touchdown i+1 reached); n: period (0 = none up to N);
#   kind: "running", "hopping" (in place: |Vx_bar| < eps_v) or "none" (n = 0), see
#   slipmj.analysis.gait_kind;
#   vx_mean (m/s), ya_mean (m), lp_mean (m): means over the last n apexes (NaN when n = 0);
#   energy: E = 1/2 M Vx_bar^2 + M g y_a_bar (J, NaN when n = 0); corr_vx_lp: eq. 7 over the
#   last m apexes (NaN unless n > 1); energy_drift: largest relative energy error of the run.
FLOAT_RESULTS = ("vx_mean", "ya_mean", "lp_mean", "energy", "corr_vx_lp", "energy_drift")
COLUMNS = ("point", *AXES, "outcome", "steps", "n", "kind", *FLOAT_RESULTS)


def summarise_raw(code: int, rec: np.ndarray, drift: float, *, params: ModelParams,
                  settings: RunSettings) -> dict[str, Any]:
    """One row from ``analytic.run_raw``'s ``(outcome_code, records, ..., energy_drift)``.

    ``rec`` is the ``(K+1, 13)`` record array; its rows 0..K-1 are steps 1..K, exactly the steps
    a SimResult holds, and its touchdown column says how many steps were survived.
    """
    k = rec.shape[0] - 1
    touchdowns = int(np.count_nonzero(~np.isnan(rec[:, _engine.REC_TD_T])))
    per = periodicity(*analytic.classification_columns(rec, k),
                      completed=code == outcomes.COMPLETED, params=params, settings=settings)
    return {"outcome": outcomes.name(code), "steps": touchdowns - 1, "n": per.n,
            "kind": per.kind, **_periodicity_values(per), "energy_drift": float(drift)}


def summarise_result(result: SimResult) -> dict[str, Any]:
    """The same row from a full SimResult (any engine)."""
    return {"outcome": result.outcome, "steps": result.n_steps, "n": result.periodicity.n,
            "kind": result.periodicity.kind, **_periodicity_values(result.periodicity),
            "energy_drift": result.energy_drift}


def _periodicity_values(per) -> dict[str, float]:
    return {name: np.nan if getattr(per, name) is None else float(getattr(per, name))
            for name in ("vx_mean", "ya_mean", "lp_mean", "energy", "corr_vx_lp")}


def run_batch(points: np.ndarray, *, first_point: int, model: Mapping[str, Any],
              run: Mapping[str, Any], engine: str = "analytic",
              limits: bool = True) -> dict[str, np.ndarray]:
    """Run every row of ``points`` (``(B, 5)``, columns in AXES order) for K steps.

    first_point: grid index of ``points[0]`` (rows are numbered consecutively from it).
    model, run: ModelParams and RunSettings as dicts (plain data crosses process boundaries
        without pickling classes). engine: "analytic" (fast path) or "mujoco" (slow; small sweeps).
    limits: False when the sweep was started with plausibility limits off (``--no-limits``).
    Returns the columns of :data:`COLUMNS` as arrays of length B.
    """
    with contextlib.nullcontext() if limits else no_limits():
        return _run_batch(points, first_point=first_point, model=model, run=run, engine=engine)


def _run_batch(points: np.ndarray, *, first_point: int, model: Mapping[str, Any],
               run: Mapping[str, Any], engine: str) -> dict[str, np.ndarray]:
    params = ModelParams(**model)
    settings = RunSettings(**run)
    out: dict[str, np.ndarray] = {
        "point": np.arange(first_point, first_point + len(points), dtype=np.int64)}
    for j, axis in enumerate(AXES):
        out[axis] = np.asarray(points[:, j], dtype=float)
    if engine != "analytic":
        from slipmj.api import simulate

        rows = [summarise_result(simulate(
            GaitInit(**dict(zip(AXES, (float(v) for v in values), strict=True))),
            engine=engine, params=params, settings=settings)) for values in points]
        return _columns(out, rows)
    return rows_from_runs(out, analytic.run_batch(np.asarray(points, dtype=float),
                                                  params=params, settings=settings,
                                                  records="completed"),
                          params=params, settings=settings)


def rows_from_runs(out: dict[str, np.ndarray], runs: analytic.BatchRuns, *,
                   params: ModelParams, settings: RunSettings) -> dict[str, np.ndarray]:
    """The sweep columns of a compiled batch (``analytic.run_batch`` with
    ``records="completed"``), added to ``out``.

    A run that ended early has no period (n = 0, kind "none", NaN means), as
    :func:`slipmj.analysis.periodicity` says of it; a completed run is classified by that same
    function on its records (a completed run costs K steps of engine time, its classification
    a few tens of microseconds).
    """
    b = len(runs.code)
    out["outcome"] = runs.outcome
    out["steps"] = runs.steps.astype(np.int32)
    n = np.zeros(b, dtype=np.int32)
    kind = np.full(b, "none", dtype=object)
    floats = {name: np.full(b, np.nan) for name in FLOAT_RESULTS}
    floats["energy_drift"] = runs.energy_drift.astype(float)
    for row, rec in zip(runs.record_rows, runs.records, strict=True):
        summary = summarise_raw(int(runs.code[row]), rec, 0.0, params=params,
                                settings=settings)
        n[row], kind[row] = summary["n"], summary["kind"]
        for name in FLOAT_RESULTS[:-1]:
            floats[name][row] = summary[name]
    out["n"] = n
    out["kind"] = kind
    out.update(floats)
    return out


def _columns(out: dict[str, np.ndarray], rows: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    out["outcome"] = np.array([r["outcome"] for r in rows], dtype=object)
    out["steps"] = np.array([r["steps"] for r in rows], dtype=np.int32)
    out["n"] = np.array([r["n"] for r in rows], dtype=np.int32)
    out["kind"] = np.array([r["kind"] for r in rows], dtype=object)
    for name in FLOAT_RESULTS:
        out[name] = np.array([r[name] for r in rows], dtype=float)
    return out
