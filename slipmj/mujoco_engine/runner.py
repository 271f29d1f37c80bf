"""The runner: owns the physics steps and the events of MODEL.md, and assembles the result.

Every physics step it hands the controller's ctrl to MuJoCo, steps, and evaluates the guards of
the current phase on the new state (readouts of :mod:`slipmj.mujoco_engine.readouts`):

- stance: takeoff when the stance spring's compression s crosses from > 0 to <= 0 (the spring is
  back at rest length, so its force, and the vertical ground reaction, is zero); fall when the
  CoM height z reaches 0; a stance timeout.
- flight: apex when vz crosses from > 0 to <= 0; touchdown when the front foot, contact enabled,
  crosses z = 0 from above; no_touchdown when the CoM reaches the ground.

An event is placed within its physics step by linear interpolation of its guard between the two
step ends (theta = g0 / (g0 - g1)), and the state at the event is interpolated linearly with the
same theta: the error of that is second order in the 1e-4 s step (below 1e-8 m and 1e-6 m/s).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from slipmj import outcomes
from slipmj.analysis import make_result
from slipmj.analytic import RECORD_COLUMNS
from slipmj.analytic import engine as rec_layout
from slipmj.control import takeoff_map
from slipmj.mechanics import attack_to_leg_angle, start_state
from slipmj.mujoco_engine.controller import SwingLegController
from slipmj.mujoco_engine.model import ModelIds, build_model
from slipmj.mujoco_engine.readouts import (
    body_energy,
    foot_height,
    foot_position,
    ground_reaction,
    leg_length,
)
from slipmj.params import GaitInit, ModelParams, ParameterError, RunSettings
from slipmj.result import SimResult, Trajectory, step_records_from_array

# The energy drift is evaluated every ENERGY_STRIDE physics steps (1 ms) and at every event.
ENERGY_STRIDE = 10

Callback = Callable[[mujoco.MjModel, mujoco.MjData], None]
SampleSink = Callable[[Trajectory], None]

# With on_samples, samples are handed on in chunks of this many (0.25 s of simulated time at
# the default 1 ms rate), so a log can be written while the run goes on.
STREAM_CHUNK = 250


class MujocoWarningError(RuntimeError):
    """MuJoCo raised a warning during a run (the run is then not to be trusted)."""


def check_warnings(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Raise :class:`MujocoWarningError` if MuJoCo has recorded any warning in ``data``."""
    counts = data.warning.number
    if not counts.any():
        return
    names = {int(getattr(mujoco.mjtWarning, n)): n for n in dir(mujoco.mjtWarning)
             if n.startswith("mjWARN_")}
    raised = [(names.get(i, str(i)), int(counts[i]), int(data.warning.lastinfo[i]))
              for i in np.nonzero(counts)[0]]
    if raised:
        text = ", ".join(f"{name} (x{count}, last info {info})" for name, count, info in raised)
        raise MujocoWarningError(f"MuJoCo warning(s) at t = {data.time:.6f} s: {text}")


def sample_stride(model: mujoco.MjModel, sample_dt: float) -> int:
    """sample_dt as a whole number of physics steps (at least one)."""
    dt = float(model.opt.timestep)
    stride = round(sample_dt / dt)
    if not (isinstance(sample_dt, (int, float)) and math.isfinite(sample_dt)) or stride < 1:
        raise ParameterError(
            f"sample_dt must be >= the physics timestep {dt:g} s (it is rounded to a whole "
            f"number of steps), got {sample_dt!r}")
    return stride


def _lerp(a: list[float], b: list[float], theta: float) -> list[float]:
    return [x + theta * (y - x) for x, y in zip(a, b, strict=True)]


class _Samples:
    """Uniform samples of the run (every ``stride`` physics steps), for the Trajectory; with a
    ``sink``, also handed on in chunks of STREAM_CHUNK as the run goes (see :func:`run`)."""

    def __init__(self, sink: SampleSink | None = None) -> None:
        self.rows: list[tuple] = []
        self.sink = sink
        self.sent = 0  # rows already handed to the sink

    def add(self, t: float, q: list[float], v: list[float], ids: ModelIds, params: ModelParams,
            stance: int, front: int, lp: float, phi_ref: np.ndarray, torque: np.ndarray,
            grf: np.ndarray) -> None:
        l0 = params.rest_length
        foot_x = foot_position(q, ids, stance, l0)[0] if stance >= 0 else math.nan
        ref = phi_ref.copy()
        if stance >= 0:
            ref[stance] = math.nan
        self.rows.append((
            t, (q[ids.qpos_x], q[ids.qpos_z]), (v[ids.qvel_x], v[ids.qvel_z]),
            tuple(q[i] for i in ids.qpos_hip), tuple(v[i] for i in ids.qvel_hip), lp, stance,
            front, foot_x, tuple(leg_length(q, ids, leg, l0) for leg in (0, 1)),
            body_energy(q, v, ids, params, stance), ref, torque.copy(), grf))
        if self.sink is not None and len(self.rows) - self.sent >= STREAM_CHUNK:
            self.flush()

    def flush(self) -> None:
        """Hand the rows not yet sent to the sink."""
        if self.sink is not None and len(self.rows) > self.sent:
            chunk = self.trajectory(start=self.sent)
            self.sent = len(self.rows)
            self.sink(chunk)

    def trajectory(self, start: int = 0) -> Trajectory:
        cols = list(zip(*self.rows[start:], strict=True))
        arr = [np.array(c, dtype=float) for c in cols]
        return Trajectory(
            t=arr[0], com=arr[1], com_vel=arr[2], phi=arr[3], phidot=arr[4], lp=arr[5],
            stance_leg=arr[6].astype(int), front_leg=arr[7].astype(int), stance_foot_x=arr[8],
            leg_length=arr[9], energy=arr[10], phi_ref=arr[11], hip_torque=arr[12], grf=arr[13])


def run(init: GaitInit, params: ModelParams | None = None, settings: RunSettings | None = None,
        *, sample_dt: float | None = None, callback: Callback | None = None,
        model: mujoco.MjModel | None = None, on_samples: SampleSink | None = None
        ) -> SimResult:
    """Run the gait from ``init`` in MuJoCo; the result is built like the analytic engine's.

    sample_dt: if given (s; rounded to a whole number of physics steps, at least one), the result
        carries a Trajectory with phi_ref (NaN for the stance leg), hip_torque (N m) and grf (N),
        sampled at the physics-step times t = j * stride * timestep up to the last one before
        the run's end (each sample's forces are those MuJoCo computed at that state).
    callback(model, data): called after every physics step (as after ``mj_step``: data's state
        is the new one, its kinematics and forces those computed at the start of the step).
    model: optionally a model from ``build_model(params)`` that the caller has modified (for
        perturbation studies or the error budget of models/README.md); it is copied, not changed.
    on_samples(chunk): with sample_dt, called with each new stretch of samples (a Trajectory of
        STREAM_CHUNK samples, the rest at the end) while the run goes on: a log written from it
        keeps what was simulated if the process dies mid-run.
    Raises MujocoWarningError if MuJoCo warns; early ends are outcomes, as for the analytic
    engine.
    """
    params = params or ModelParams()
    settings = settings or RunSettings()
    if not isinstance(init, GaitInit):
        raise ParameterError(f"init must be a slipmj.GaitInit, got {type(init).__name__}")
    # The run switches contact and actuator flags of its model: it gets its own copy.
    model = build_model(params) if model is None else copy.copy(model)
    if on_samples is not None and sample_dt is None:
        raise ParameterError("on_samples needs sample_dt (the interval of the samples)")
    return _Run(model, params, init, settings, sample_dt, callback, on_samples).result()


def start_data(init: GaitInit, params: ModelParams | None = None
               ) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """A fresh model and data at the run's start state (touchdown 1, stance hip passive, only
    the stance foot colliding), without running: for benchmarks of bare ``mj_step``."""
    params = params or ModelParams()
    r = _Run(build_model(params), params, init, RunSettings(), None, None)
    r._start()
    return r.model, r.data


@dataclass
class _Phase:
    """Where the run is in the hybrid model's cycle (mutable, owned by one _Run)."""

    stance: int = 0           # stance leg; -1 in flight
    front: int = 1            # the leg that lands next
    row: int = 0              # record row of the current step (step row + 1)
    k: int = 0                # physics steps since the reference's last restart
    td_t: float = 0.0         # time of the last touchdown, s
    clear: bool = False       # the front foot has been above ground since takeoff
    apex_done: bool = False
    outcome: int = -1         # an outcomes code once the run has ended


class _Run:
    """One run: the step loop with its guards and resets (see the module docstring)."""

    def __init__(self, model: mujoco.MjModel, params: ModelParams, init: GaitInit,
                 settings: RunSettings, sample_dt: float | None, callback: Callback | None,
                 on_samples: SampleSink | None = None):
        self.model, self.params, self.init, self.settings = model, params, init, settings
        self.stride = sample_stride(model, sample_dt) if sample_dt is not None else 0
        self.callback = callback
        self.ids = ModelIds.of(model)
        self.data = mujoco.MjData(model)
        self.control = SwingLegController(model, self.ids, params, init)
        self.rec = np.full((settings.steps + 1, rec_layout.N_REC), np.nan)
        self.samples = _Samples(on_samples) if self.stride else None

    # ---- start: a touchdown (MODEL.md) -----------------------------------------------------

    def _start(self) -> None:
        ids, d, p, init = self.ids, self.data, self.params, self.init
        l0 = p.rest_length
        x, y, vx, vy = start_state(init.speed, init.vy0, init.attack_deg, l0)
        phi_td = attack_to_leg_angle(init.attack_deg)
        # The stance foot starts at rest on the ground at x = 0: the leg's angle rate and the
        # spring's compression rate are those of the foot-to-CoM vector.
        _, w_td = takeoff_map(x, y, vx, vy)
        d.qpos[ids.qpos_x], d.qpos[ids.qpos_z] = x, y
        d.qvel[ids.qvel_x], d.qvel[ids.qvel_z] = vx, vy
        d.qpos[ids.qpos_hip[0]], d.qvel[ids.qvel_hip[0]] = phi_td, w_td
        d.qvel[ids.qvel_spring[0]] = -(x * vx + y * vy) / l0
        d.qpos[ids.qpos_hip[1]] = init.phi0
        self.control.restart(np.array([phi_td, init.phi0]), np.array([w_td, 0.0]), 0.0)
        self.control.set_stance(0)
        self.control.set_foot_contact(0, True)
        self.control.set_foot_contact(1, False)
        r = self.rec[0]
        r[rec_layout.REC_TD_T], r[rec_layout.REC_TD_PHI] = 0.0, phi_td
        r[rec_layout.REC_TD_FOOT_X], r[rec_layout.REC_LEG] = 0.0, 0.0

    # ---- the loop --------------------------------------------------------------------------

    def result(self) -> SimResult:
        m, d, ids, p = self.model, self.data, self.ids, self.params
        c = self.control
        dt = float(m.opt.timestep)
        self._start()
        qpos, qvel, ctrl = d.qpos, d.qvel, d.ctrl
        a0, a1 = ids.hip_actuator
        step, callback, stride, samples = mujoco.mj_step, self.callback, self.stride, self.samples
        ph = self.phase = _Phase()
        q0, v0 = qpos.tolist(), qvel.tolist()
        self.e0 = body_energy(q0, v0, ids, p, ph.stance)
        self.drift = 0.0
        self.end_t = 0.0
        if (q0[ids.qpos_x] * v0[ids.qvel_x] + q0[ids.qpos_z] * v0[ids.qvel_z]) >= 0.0:
            ph.outcome = outcomes.NO_COMPRESSION  # the start moves away from the foot
        n = 0  # physics steps taken

        while ph.outcome < 0:
            ctrl[a0], ctrl[a1] = c.ctrl(ph.k)
            step(m, d)
            if callback is not None:
                callback(m, d)
            if samples is not None and n % stride == 0:
                samples.add(n * dt, q0, v0, ids, p, ph.stance, ph.front, c.lp, c.phi_ref(ph.k),
                            d.actuator_force, ground_reaction(m, d, ids))
            n += 1
            ph.k += 1
            q1, v1 = qpos.tolist(), qvel.tolist()
            if n % ENERGY_STRIDE == 0:
                self._track_energy(q1, v1)
            if ph.stance >= 0:
                event, theta = self._stance_guards(q0, q1, n * dt)
            else:
                event, theta = self._flight_guards(q0, v0, q1, v1)
            if event:
                check_warnings(m, d)
                self._on_event(event, (n - 1 + theta) * dt, theta, q0, v0, q1, v1)
            q0, v0 = q1, v1

        check_warnings(m, d)
        trajectory = None
        if samples is not None:  # (the samples end at the last grid time before the end)
            samples.flush()
            trajectory = samples.trajectory()
        return make_result(
            engine="mujoco", params=p, init=self.init, settings=self.settings,
            outcome=outcomes.name(ph.outcome),
            steps=step_records_from_array(self.rec, RECORD_COLUMNS), end_t=self.end_t,
            energy_drift=self.drift, trajectory=trajectory)

    def _track_energy(self, q: list[float], v: list[float]) -> None:
        e = body_energy(q, v, self.ids, self.params, self.phase.stance)
        self.drift = max(self.drift, abs(e - self.e0) / self.e0)

    # ---- guards: (event, theta), theta the guard's zero as a fraction of the step ----------

    def _stance_guards(self, q0: list[float], q1: list[float], t1: float) -> tuple[str, float]:
        ph, ids = self.phase, self.ids
        event, theta = "", 2.0
        spring = ids.qpos_spring[ph.stance]
        s0, s1 = q0[spring], q1[spring]
        if s0 > 0.0 and s1 <= 0.0:  # compression from > 0 to <= 0: spring back at rest
            event, theta = "takeoff", s0 / (s0 - s1)
        z0, z1 = q0[ids.qpos_z], q1[ids.qpos_z]
        if z1 <= 0.0 and z0 / (z0 - z1) < theta:  # CoM height to <= 0
            event, theta = "fall", z0 / (z0 - z1)
        if not event and t1 - ph.td_t > self.settings.stance_timeout:
            event, theta = "stance_timeout", 1.0
        return event, theta

    def _flight_guards(self, q0: list[float], v0: list[float], q1: list[float],
                       v1: list[float]) -> tuple[str, float]:
        ph, ids, l0 = self.phase, self.ids, self.params.rest_length
        event, theta = "", 2.0
        vz0, vz1 = v0[ids.qvel_z], v1[ids.qvel_z]
        if not ph.apex_done and vz0 > 0.0 and vz1 <= 0.0:  # vz from > 0 to <= 0
            event, theta = "apex", vz0 / (vz0 - vz1)
        h0, h1 = foot_height(q0, ids, ph.front, l0), foot_height(q1, ids, ph.front, l0)
        if ph.clear and h0 > 0.0 and h1 <= 0.0 and h0 / (h0 - h1) < theta:  # from above
            event, theta = "touchdown", h0 / (h0 - h1)
        z0, z1 = q0[ids.qpos_z], q1[ids.qpos_z]
        if z1 <= 0.0 and z0 / (z0 - z1) < theta:
            event, theta = "no_touchdown", z0 / (z0 - z1)
        if not ph.clear and h1 > 0.0:  # a foot that swung below ground is back above it
            ph.clear = True
            self.control.set_foot_contact(ph.front, True)
        return event, theta

    # ---- resets and records --------------------------------------------------------------

    def _on_event(self, event: str, te: float, theta: float, q0: list[float],
                  v0: list[float], q1: list[float], v1: list[float]) -> None:
        """Record the event at time te (state interpolated with theta) and apply its reset."""
        ph, lay = self.phase, rec_layout
        qe, ve = _lerp(q0, q1, theta), _lerp(v0, v1, theta)
        self.end_t = te
        self._track_energy(qe, ve)
        r = self.rec[ph.row]
        if event == "takeoff":
            self._takeoff(te, theta, qe, ve, q1, r)
        elif event == "apex":
            ph.apex_done = True
            vx = ve[self.ids.qvel_x]
            r[lay.REC_APEX_T], r[lay.REC_APEX_VX], r[lay.REC_APEX_Y] = te, vx, qe[self.ids.qpos_z]
            if vx <= 0.0:
                ph.outcome = outcomes.BACKWARD
        elif event == "touchdown":
            self._touchdown(te, qe, ve)
        else:
            ph.outcome = {"fall": outcomes.FALL, "no_touchdown": outcomes.NO_TOUCHDOWN,
                          "stance_timeout": outcomes.STANCE_TIMEOUT}[event]

    def _takeoff(self, te: float, theta: float, qe: list[float], ve: list[float],
                 q1: list[float], r: np.ndarray) -> None:
        """Eq. 4 and eq. 5 on the simulated takeoff state; the leg becomes the hind pendulum."""
        ph, ids, c, lay = self.phase, self.ids, self.control, rec_layout
        l0 = self.params.rest_length
        fx, fz = foot_position(qe, ids, ph.stance, l0)
        vx, vy = ve[ids.qvel_x], ve[ids.qvel_z]
        phi_to, w_to, lp = c.takeoff(qe[ids.qpos_x] - fx, qe[ids.qpos_z] - fz, vx, vy)
        r[lay.REC_TO_T], r[lay.REC_TO_VX], r[lay.REC_TO_VY] = te, vx, vy
        r[lay.REC_TO_PHI], r[lay.REC_TO_PHIDOT] = phi_to, w_to
        if vy <= 0.0:
            ph.outcome = outcomes.NO_APEX
            return
        r[lay.REC_LP] = lp
        phi, phidot = c.pendulums(ph.k - 1, theta)  # both pendulums at te: the front leg's
        phi[ph.stance], phidot[ph.stance] = phi_to, w_to
        c.restart(phi, phidot, (1.0 - theta) * float(self.model.opt.timestep))
        ph.k = 0
        c.set_foot_contact(ph.stance, False)
        ph.front, ph.stance = 1 - ph.stance, -1
        c.set_stance(-1)
        ph.clear = foot_height(q1, ids, ph.front, l0) > 0.0
        c.set_foot_contact(ph.front, ph.clear)
        ph.apex_done = False

    def _touchdown(self, te: float, qe: list[float], ve: list[float]) -> None:
        """The front leg lands and becomes the stance leg (its hip goes passive)."""
        ph, ids, lay = self.phase, self.ids, rec_layout
        ph.row += 1
        ph.stance, ph.front = ph.front, 1 - ph.front
        fx, fz = foot_position(qe, ids, ph.stance, self.params.rest_length)
        r = self.rec[ph.row]
        r[lay.REC_TD_T], r[lay.REC_TD_PHI] = te, qe[ids.qpos_hip[ph.stance]]
        r[lay.REC_TD_FOOT_X], r[lay.REC_LEG] = fx, float(ph.stance)
        ph.td_t = te
        self.control.set_stance(ph.stance)
        xr, y = qe[ids.qpos_x] - fx, qe[ids.qpos_z] - fz
        if ph.row == self.settings.steps:
            ph.outcome = outcomes.COMPLETED
        elif xr * ve[ids.qvel_x] + y * ve[ids.qvel_z] >= 0.0:
            ph.outcome = outcomes.NO_COMPRESSION  # moving away from the foot: no stance
