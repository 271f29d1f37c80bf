"""The public entry point: ``simulate(init, ...)`` on either engine."""

from __future__ import annotations

import dataclasses

from slipmj.params import GaitInit, ModelParams, ParameterError, RunSettings
from slipmj.result import SimResult

ENGINES = ("analytic", "mujoco")


def simulate(init: GaitInit, *, steps: int | None = None, engine: str = "analytic",
             params: ModelParams | None = None, settings: RunSettings | None = None,
             sample_dt: float | None = None) -> SimResult:
    """Run the gait that starts from ``init`` for ``steps`` steps (K; default settings.steps).

    engine: "analytic" (exact reference) or "mujoco" (the physical embodiment).
    sample_dt: if given (s), the result also carries the trajectory sampled at that interval.
    Early ends (a fall, ...) are reported in ``result.outcome``, never raised; bad input raises
    ParameterError.
    """
    if not isinstance(init, GaitInit):
        raise ParameterError(f"init must be a slipmj.GaitInit, got {type(init).__name__}")
    params = params or ModelParams()
    settings = settings or RunSettings()
    if steps is not None:
        settings = dataclasses.replace(settings, steps=steps)
    if sample_dt is not None and not (isinstance(sample_dt, (int, float)) and sample_dt > 0):
        raise ParameterError(f"sample_dt must be > 0 s, got {sample_dt!r}")
    if engine == "analytic":
        from slipmj import analytic

        return analytic.run(init, params, settings, sample_dt=sample_dt)
    if engine == "mujoco":
        from slipmj import mujoco_engine

        return mujoco_engine.run(init, params, settings, sample_dt=sample_dt)
    raise ParameterError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
