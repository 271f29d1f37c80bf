"""The exact analytic engine: the paper's hybrid model, integrated to tight tolerance.

``run(init, params, settings)`` is what ``slipmj.simulate(..., engine="analytic")`` calls.
"""

from __future__ import annotations

import numpy as np

from slipmj import outcomes
from slipmj.analysis import make_result
from slipmj.analytic import engine as _engine
from slipmj.mechanics import energy
from slipmj.params import GaitInit, ModelParams, RunSettings
from slipmj.result import SimResult, Trajectory, step_records_from_array

RECORD_COLUMNS = {
    "td_t": _engine.REC_TD_T, "td_phi": _engine.REC_TD_PHI, "td_foot_x": _engine.REC_TD_FOOT_X,
    "leg": _engine.REC_LEG, "to_t": _engine.REC_TO_T, "to_vx": _engine.REC_TO_VX,
    "to_vy": _engine.REC_TO_VY, "to_phi": _engine.REC_TO_PHI,
    "to_phidot": _engine.REC_TO_PHIDOT, "lp": _engine.REC_LP, "apex_t": _engine.REC_APEX_T,
    "apex_vx": _engine.REC_APEX_VX, "apex_y": _engine.REC_APEX_Y,
}


def run_raw(init: GaitInit, params: ModelParams, settings: RunSettings, *,
            sample_dt: float = 0.0):
    """The compiled engine's plain-array output (see ``engine.run_hybrid``); for sweeps."""
    return _engine.run_hybrid(
        params.mass, params.gravity, params.stiffness, params.rest_length, init.speed,
        init.vy0, init.attack_deg, init.phi0, init.lp0, settings.steps,
        settings.stance_timeout, settings.rtol, settings.atol, float(sample_dt))


def run(init: GaitInit, params: ModelParams | None = None, settings: RunSettings | None = None,
        *, sample_dt: float | None = None) -> SimResult:
    """Simulate one gait; ``sample_dt`` (s) also returns the trajectory sampled at that rate."""
    params = params or ModelParams()
    settings = settings or RunSettings()
    code, rec, end, drift, samples = run_raw(init, params, settings,
                                             sample_dt=sample_dt or 0.0)
    return make_result(
        engine="analytic", params=params, init=init, settings=settings,
        outcome=outcomes.name(code), steps=step_records_from_array(rec, RECORD_COLUMNS),
        end_t=float(end[0]), energy_drift=float(drift),
        trajectory=trajectory_from_samples(samples, params) if sample_dt else None)


def trajectory_from_samples(samples: np.ndarray, params: ModelParams) -> Trajectory:
    """Turn the engine's sample array into a Trajectory, deriving leg lengths and energy."""
    e = _engine
    stance = samples[:, e.SMP_STANCE].astype(int)
    com = samples[:, [e.SMP_X, e.SMP_Y]]
    vel = samples[:, [e.SMP_VX, e.SMP_VY]]
    phi = samples[:, [e.SMP_PHI0, e.SMP_PHI1]]
    foot = samples[:, e.SMP_FOOT_X]
    in_stance = stance >= 0
    xr = com[:, 0] - foot
    spring = np.where(in_stance, np.hypot(xr, com[:, 1]), params.rest_length)
    leg_length = np.full((len(samples), 2), params.rest_length)
    rows = np.nonzero(in_stance)[0]
    leg_length[rows, stance[rows]] = spring[rows]
    phi_ref = phi.copy()
    phi_ref[rows, stance[rows]] = np.nan
    force = np.zeros((len(samples), 2))  # spring force on the body along foot-to-CoM, N
    push = params.stiffness * (params.rest_length - spring[rows]) / spring[rows]
    force[rows, 0] = push * xr[rows]
    force[rows, 1] = push * com[rows, 1]
    # The same compiled energy function, applied to whole columns at once.
    total = energy(params.mass, params.gravity, params.stiffness, params.rest_length,
                   np.ascontiguousarray(com[:, 1]), np.ascontiguousarray(vel[:, 0]),
                   np.ascontiguousarray(vel[:, 1]), spring)
    return Trajectory(
        t=samples[:, e.SMP_T].copy(), com=com, com_vel=vel, phi=phi,
        phidot=samples[:, [e.SMP_PHIDOT0, e.SMP_PHIDOT1]].copy(), lp=samples[:, e.SMP_LP].copy(),
        stance_leg=stance, front_leg=samples[:, e.SMP_FRONT].astype(int),
        stance_foot_x=foot.copy(), leg_length=leg_length, energy=total, phi_ref=phi_ref,
        hip_torque=np.zeros((len(samples), 2)), grf=force)
