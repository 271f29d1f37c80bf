"""The swing legs' reference trajectory: the virtual pendulums of eq. 1, advanced in time.

The analytic engine integrates the pendulums inside its hybrid state; the MuJoCo controller
advances the same pendulums alongside the physics with this function, which runs the very same
DOP853 step on the very same equations (``slipmj.analytic.dynamics.rhs``), so both engines
follow one reference.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from slipmj.analytic.dynamics import N_STATE, P_STANCE, model_params, rhs
from slipmj.analytic.integrator import WORK_ROWS, dop853_step

MAX_SUBSTEP = 1e-3  # s; one DOP853 step of this length is exact to ~1e-16 for l_p >= 0.05 m


@njit(cache=True)
def advance_pendulums(phi: np.ndarray, phidot: np.ndarray, stance_leg: int, lp: float,
                      gravity: float, dt: float) -> None:
    """Advance both legs' pendulums (shape (2,) arrays, rad and rad/s) by ``dt`` s in place.

    The stance leg (0 or 1; -1 in flight) is not a pendulum and is left unchanged.
    """
    if dt <= 0.0:
        return
    s = np.zeros(N_STATE)
    f = np.empty(N_STATE)
    s_new = np.empty(N_STATE)
    f_new = np.empty(N_STATE)
    k = np.empty((WORK_ROWS, N_STATE))
    p = model_params(1.0, gravity, 1.0, 1.0, lp)
    p[P_STANCE] = -1.0  # the CoM entries are unused here; keep them ballistic and harmless
    for leg in range(2):
        s[4 + 2 * leg] = phi[leg]
        s[5 + 2 * leg] = phidot[leg]
    n = int(dt / MAX_SUBSTEP) + 1
    h = dt / n
    for _ in range(n):
        rhs(s, p, f)
        dop853_step(s, f, h, p, k, s_new, f_new, 1.0, 1.0)
        s[:] = s_new
    for leg in range(2):
        if leg != stance_leg:
            phi[leg] = s[4 + 2 * leg]
            phidot[leg] = s[5 + 2 * leg]
