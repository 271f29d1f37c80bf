"""A straightforward SciPy implementation of the same hybrid model: the slow, obvious reference.

This is how most SLIP code is written: ``solve_ivp`` per phase with event functions. It shares
the control law (eq. 4, eq. 5) and the geometry with the fast engine but none of its integrator,
event location or loop, so the tests can check the compiled engine against it, and the benchmark
can measure how much faster the compiled engine is at the same tolerance.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from slipmj import outcomes
from slipmj.control import takeoff_map, updated_pendulum_length
from slipmj.mechanics import attack_to_leg_angle, foot_height, start_state
from slipmj.params import GaitInit, ModelParams, RunSettings


def _terminal(fun, direction: float):
    fun.terminal = True
    fun.direction = direction
    return fun


def run_reference(init: GaitInit, params: ModelParams | None = None,
                  settings: RunSettings | None = None, *, method: str = "DOP853"
                  ) -> tuple[str, list[dict[str, float]]]:
    """Run the gait with ``solve_ivp``; returns (outcome, per-step dicts of the record fields)."""
    params = params or ModelParams()
    settings = settings or RunSettings()
    m, g, k, l0 = params.mass, params.gravity, params.stiffness, params.rest_length
    tol = {"rtol": settings.rtol, "atol": settings.atol, "method": method}

    x, y, vx, vy = start_state(init.speed, init.vy0, init.attack_deg, l0)
    phi = [attack_to_leg_angle(init.attack_deg), init.phi0]
    phidot = [0.0, 0.0]
    lp, t, stance, foot = init.lp0, 0.0, 0, 0.0
    steps = [{"td_t": 0.0, "td_phi": phi[0], "leg": 0}]

    while True:
        # Stance: CoM on the spring (eq. 3 / M) plus the other leg's pendulum (eq. 1).
        def stance_rhs(_t, s, foot=foot, lp=lp):
            xr, yy = s[0] - foot, s[1]
            length = math.hypot(xr, yy)
            a = k / m * (l0 - length) / length
            return [s[2], s[3], a * xr, a * yy - g, s[5], -(g / lp) * math.sin(s[4])]

        def takeoff(_t, s, foot=foot):
            return math.hypot(s[0] - foot, s[1]) - l0

        def fall(_t, s):
            return s[1]

        swing = 1 - stance
        sol = solve_ivp(stance_rhs, (t, t + settings.stance_timeout),
                        [x, y, vx, vy, phi[swing], phidot[swing]],
                        events=[_terminal(takeoff, 1.0), _terminal(fall, -1.0)], **tol)
        if sol.t_events[1].size:
            return outcomes.NAMES[outcomes.FALL], steps
        if not sol.t_events[0].size:
            return outcomes.NAMES[outcomes.STANCE_TIMEOUT], steps
        t = float(sol.t_events[0][0])
        x, y, vx, vy, phi[swing], phidot[swing] = sol.y_events[0][0]
        phi[stance], phidot[stance] = takeoff_map(x - foot, y, vx, vy)
        step = steps[-1]
        step.update(to_t=t, to_vx=vx, to_vy=vy, to_phi=phi[stance], to_phidot=phidot[stance])
        if vy <= 0.0:
            return outcomes.NAMES[outcomes.NO_APEX], steps
        lp = updated_pendulum_length(init.lp0, vy, init.vy0)
        step["lp"] = lp
        front = swing

        # Flight: ballistic CoM and both pendulums; the front foot lands from above.
        def flight_rhs(_t, s, lp=lp):
            return [s[2], s[3], 0.0, -g, s[5], -(g / lp) * math.sin(s[4]),
                    s[7], -(g / lp) * math.sin(s[6])]

        def foot_up(_t, s):
            return foot_height(s[1], s[6], l0)

        def apex(_t, s):
            return s[3]

        apex.direction = -1.0

        state = [x, y, vx, vy, phi[stance], phidot[stance], phi[front], phidot[front]]
        t_ground = t + (vy + math.sqrt(vy * vy + 2.0 * g * y)) / g
        if foot_height(y, phi[front], l0) <= 0.0:
            # The front foot swung through the ground; it must come back above it first.
            sol = solve_ivp(flight_rhs, (t, t_ground), state,
                            events=[_terminal(foot_up, 1.0), apex], **tol)
            _record_apex(step, sol)
            if step.get("apex_vx", 1.0) <= 0.0:
                return outcomes.NAMES[outcomes.BACKWARD], steps
            if not sol.t_events[0].size:
                return outcomes.NAMES[outcomes.NO_TOUCHDOWN], steps
            t, state = float(sol.t_events[0][0]), sol.y_events[0][0]
        sol = solve_ivp(flight_rhs, (t, t_ground), state,
                        events=[_terminal(foot_up, -1.0), apex], **tol)
        if "apex_t" not in step:
            _record_apex(step, sol)
        if step.get("apex_vx", 1.0) <= 0.0:
            return outcomes.NAMES[outcomes.BACKWARD], steps
        if not sol.t_events[0].size:
            return outcomes.NAMES[outcomes.NO_TOUCHDOWN], steps
        t = float(sol.t_events[0][0])
        x, y, vx, vy, phi[stance], phidot[stance], phi[front], phidot[front] = sol.y_events[0][0]
        stance, foot = front, x - l0 * math.sin(phi[front])
        step["next_td_t"] = t
        if len(steps) == settings.steps:
            return outcomes.NAMES[outcomes.COMPLETED], steps
        steps.append({"td_t": t, "td_phi": phi[stance], "leg": stance})
        if (x - foot) * vx + y * vy >= 0.0:
            return outcomes.NAMES[outcomes.NO_COMPRESSION], steps


def _record_apex(step: dict[str, float], sol) -> None:
    """Copy the first downward vy crossing found by ``sol`` into the step record."""
    for t_ev, s_ev in zip(sol.t_events[1], sol.y_events[1], strict=True):
        if s_ev[3] <= 1e-9 and "apex_t" not in step:
            step.update(apex_t=float(t_ev), apex_vx=float(s_ev[2]), apex_y=float(s_ev[1]))


def apex_heights(steps: list[dict[str, float]]) -> np.ndarray:
    return np.array([s.get("apex_y", np.nan) for s in steps])
