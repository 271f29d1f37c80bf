"""The two flows of the hybrid model and its guards, as compiled functions.

State vector (8): ``[x, y, vx, vy, phi_0, phi_0', phi_1, phi_1']``: the CoM (m, m/s) and both
legs' pendulum angles and rates (rad, rad/s). Parameter vector (see ``P_*``):
``[M, g, k, l0, l_p, x_foot, stance_leg]`` with ``stance_leg = -1`` in flight.

Flight (eq. 2): ballistic CoM, both legs pendulums (eq. 1). Stance (eq. 3, corrected by MODEL.md
to divide by M): the spring along the foot-to-CoM vector; the stance leg's angle is geometry, not
state, so its pendulum entries are frozen; the other leg keeps swinging.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from slipmj.control import pendulum_accel
from slipmj.mechanics import foot_height

N_STATE = 8
P_MASS, P_GRAVITY, P_STIFFNESS, P_REST, P_LP, P_FOOT_X, P_STANCE = range(7)
N_PARAM = 7

# Guards. Each is a scalar function of the state whose sign change marks the event; the comment
# gives the direction that counts.
GUARD_TAKEOFF = 0   # l - l0, crossing from < 0 to >= 0 (spring back at rest length, lengthening)
GUARD_FALL = 1      # y, crossing to <= 0 (the CoM reaches the ground)
GUARD_TOUCHDOWN = 2  # front foot height y - l0 cos(phi_front), from > 0 to <= 0 (from above)
GUARD_APEX = 3      # vy, from > 0 to <= 0


@njit(cache=True)
def model_params(mass: float, gravity: float, stiffness: float, rest_length: float,
                 lp: float) -> np.ndarray:
    p = np.empty(N_PARAM)
    p[P_MASS], p[P_GRAVITY], p[P_STIFFNESS], p[P_REST], p[P_LP] = (
        mass, gravity, stiffness, rest_length, lp)
    p[P_FOOT_X] = 0.0
    p[P_STANCE] = -1.0
    return p


@njit(cache=True)
def rhs(s: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Time derivative of the state ``s`` into ``out`` (both shape (8,))."""
    g = p[P_GRAVITY]
    stance = int(p[P_STANCE])
    out[0] = s[2]
    out[1] = s[3]
    if stance < 0:
        out[2] = 0.0
        out[3] = -g
    else:
        xr = s[0] - p[P_FOOT_X]
        y = s[1]
        length = math.sqrt(xr * xr + y * y)
        a = p[P_STIFFNESS] / p[P_MASS] * (p[P_REST] - length) / length
        out[2] = a * xr
        out[3] = a * y - g
    for leg in range(2):
        i = 4 + 2 * leg
        if leg == stance:
            out[i] = 0.0
            out[i + 1] = 0.0
        else:
            out[i] = s[i + 1]
            out[i + 1] = pendulum_accel(s[i], p[P_LP], g)


@njit(cache=True)
def stance_leg_length(s: np.ndarray, p: np.ndarray) -> float:
    xr = s[0] - p[P_FOOT_X]
    return math.sqrt(xr * xr + s[1] * s[1])


@njit(cache=True)
def guard(kind: int, s: np.ndarray, p: np.ndarray, front: int) -> float:
    """Value of guard ``kind`` (a ``GUARD_*``) at state ``s``; ``front`` is the front leg."""
    if kind == GUARD_TAKEOFF:
        return stance_leg_length(s, p) - p[P_REST]
    if kind == GUARD_FALL:
        return s[1]
    if kind == GUARD_TOUCHDOWN:
        return foot_height(s[1], s[4 + 2 * front], p[P_REST])
    return s[3]
