"""The paper's swing-leg control in the simulator, built on :mod:`slipmj.control`.

- Each swinging leg's hip servo tracks its virtual pendulum (eq. 1 with the current l_p). The
  pendulums are the exact closed-form motion of :mod:`slipmj.pendulum`, the analytic engine's
  own, so both engines follow one reference (no second integrator here). The servo's
  ctrl carries velocity and acceleration feedforward (see ``servo_feedforward_gains``), so the
  tracking error is that of a critically damped 1000 rad/s loop driven only by the discrete-time
  and body-acceleration disturbances.
- The stance hip is passive: its actuator group is disabled (``opt.disableactuator``), so it
  applies exactly zero torque.
- At each takeoff, eq. 4 (``takeoff_map``) gives the leg that leaves the ground its pendulum
  state and eq. 5 (``updated_pendulum_length``) sets l_p from the simulated takeoff speed.
- Contact gating: a foot collides with the floor only while it is the stance foot, or the front
  foot in flight once it has been above the ground since takeoff (MODEL.md: a swinging foot below
  ground passes through it). Done by switching that foot geom's contype/conaffinity.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numba import njit

from slipmj.control import pendulum_accel, takeoff_map, updated_pendulum_length
from slipmj.mujoco_engine.model import LEGS, ModelIds, servo_feedforward_gains
from slipmj.params import GaitInit, ModelParams
from slipmj.pendulum import evaluate, motion
from slipmj.reference import advance_pendulums

CHUNK = 4096  # physics steps of reference computed at a time (0.4 s at the default timestep)

# Columns of a reference table row (one row per physics step).
REF_CTRL = 0      # 0, 1: servo ctrl of legs 0 and 1
REF_PHI = 2       # 2, 3: pendulum angles, rad
REF_PHIDOT = 4    # 4, 5: pendulum rates, rad/s


@njit(cache=True)
def reference_table(phi: np.ndarray, phidot: np.ndarray, lp: float, gravity: float,
                    first_dt: float, dt: float, n: int, kv_kp: float, i_kp: float) -> np.ndarray:
    """The pendulums of both legs at n physics-step times, with the servo ctrl for each.

    Row 0 is the state ``first_dt`` s after (phi, phidot) (shape (2,) arrays), row i another i dt
    later; returns shape (n, 6), columns ``REF_*``. ``ctrl = phi + (kv/kp) phi' + (I/kp) phi''``.
    Each row is the exact pendulum motion (:mod:`slipmj.pendulum`, the analytic engine's own),
    evaluated at that step's time.
    """
    out = np.empty((n, 6))
    for leg in range(2):
        mo = motion(phi[leg], phidot[leg], lp, gravity, 0.0)
        for i in range(n):
            ang, rate = evaluate(mo, first_dt + i * dt)
            out[i, REF_CTRL + leg] = ang + kv_kp * rate + i_kp * pendulum_accel(ang, lp, gravity)
            out[i, REF_PHI + leg] = ang
            out[i, REF_PHIDOT + leg] = rate
    return out


class SwingLegController:
    """Decides the hip ctrl, the passive stance hip, the takeoff resets and the contact gate.

    The reference is stored per physics step from the last takeoff on (``row(k)`` for the k-th
    step after it); a takeoff between two steps restarts it from the eq. 4 state.
    """

    def __init__(self, model: mujoco.MjModel, ids: ModelIds, params: ModelParams,
                 init: GaitInit) -> None:
        self.model = model
        self.ids = ids
        self.gravity = params.gravity
        self.lp0 = init.lp0
        self.vy0 = init.vy0
        self.dt = float(model.opt.timestep)
        self.kv_kp, self.i_kp = servo_feedforward_gains(model, ids.hip_actuator[0])
        self.lp = init.lp0
        self._table = np.empty((0, 6))
        self._ctrl: list[list[float]] = []
        self._k0 = 0  # step index (since the reference restart) of the table's first row

    # ---- reference -------------------------------------------------------------------------

    def restart(self, phi: np.ndarray, phidot: np.ndarray, first_dt: float) -> None:
        """Restart both pendulums from (phi, phidot) (shape (2,)) ``first_dt`` s before the
        next physics-step time; row(0) is then that next step."""
        self._fill(np.asarray(phi, float), np.asarray(phidot, float), first_dt, 0)

    def _fill(self, phi: np.ndarray, phidot: np.ndarray, first_dt: float, k0: int) -> None:
        self._table = reference_table(phi, phidot, self.lp, self.gravity, first_dt, self.dt,
                                      CHUNK, self.kv_kp, self.i_kp)
        self._ctrl = self._table[:, REF_CTRL:REF_CTRL + 2].tolist()
        self._k0 = k0

    def ctrl(self, k: int) -> list[float]:
        """Servo ctrl [leg 0, leg 1] for the k-th step since the restart."""
        i = k - self._k0
        if i >= CHUNK:  # extend: continue from the last row
            last = self._table[-1]
            self._fill(last[REF_PHI:REF_PHI + 2].copy(), last[REF_PHIDOT:REF_PHIDOT + 2].copy(),
                       self.dt, self._k0 + CHUNK)
            i = k - self._k0
        return self._ctrl[i]

    def phi_ref(self, k: int) -> np.ndarray:
        """Pendulum reference angles [leg 0, leg 1] (rad) at the k-th step since the restart."""
        self.ctrl(k)
        return self._table[k - self._k0, REF_PHI:REF_PHI + 2]

    def pendulums(self, k: int, frac: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Exact pendulum (phi, phidot) (shape (2,)) at ``frac`` of a step after step k."""
        self.ctrl(k)  # make sure row k is in the table
        row = self._table[k - self._k0]
        phi = row[REF_PHI:REF_PHI + 2].copy()
        phidot = row[REF_PHIDOT:REF_PHIDOT + 2].copy()
        advance_pendulums(phi, phidot, -1, self.lp, self.gravity, frac * self.dt)
        return phi, phidot

    # ---- events ----------------------------------------------------------------------------

    def takeoff(self, xr: float, y: float, vx: float, vy: float) -> tuple[float, float, float]:
        """Eq. 4 on the simulated takeoff state (CoM relative to the foot, m and m/s) and eq. 5
        on its vertical speed; sets l_p and returns (phi, phi', l_p) of the leg taking off.
        The caller restarts the reference. A non-positive vy (no apex) leaves l_p unchanged."""
        phi, phidot = takeoff_map(xr, y, vx, vy)
        if vy > 0.0:
            self.lp = updated_pendulum_length(self.lp0, vy, self.vy0)
        return phi, phidot, self.lp

    # ---- actuation and contact gating -------------------------------------------------------

    def set_stance(self, stance_leg: int) -> None:
        """Make the stance hip passive (its actuator group off); all hips active in flight."""
        off = 0
        if stance_leg >= 0:
            off = 1 << self.ids.hip_actuator_group[stance_leg]
        self.model.opt.disableactuator = off

    def set_foot_contact(self, leg: int, on: bool) -> None:
        """Let ``leg``'s foot collide with the floor (on) or pass through it (off)."""
        geom = self.ids.foot_geom[leg]
        self.model.geom_contype[geom] = 1 if on else 0
        self.model.geom_conaffinity[geom] = 1 if on else 0


__all__ = ["LEGS", "SwingLegController", "reference_table"]
