"""The stance flow of the hybrid model and its guards, as compiled functions.

Only stance needs integrating: flight is closed form (the ballistic CoM, eq. 2, and the exact
pendulums of :mod:`slipmj.pendulum`). Stance state (4): ``[x, y, vx, vy]`` of the CoM (m, m/s);
parameter vector (see ``P_*``): ``[M, g, k, l0, x_foot, y_foot, ground, k / M]``: the foot
stands at (x_foot, y_foot) (on uneven ground y_foot is the level it landed on), ``ground`` is
the height of the ground under the CoM that the fall guard compares y with, and k / M is kept
so that the flow, evaluated 12 times per integrator step, divides once.

Stance is eq. 3 as corrected by docs/MODEL.md (divided by M): the spring acts along the foot-to-CoM
vector with force ``k (l0 - l)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

N_STATE = 4
P_MASS, P_GRAVITY, P_STIFFNESS, P_REST, P_FOOT_X, P_FOOT_Y, P_GROUND, P_K_OVER_M = range(8)
N_PARAM = 8

# Stance guards: scalar functions of the state whose sign change marks the event; the comment
# gives the direction that counts.
GUARD_TAKEOFF = 0  # l - l0, crossing from < 0 to >= 0 (spring back at rest length, lengthening)
GUARD_FALL = 1     # y - ground, crossing to <= 0 (the CoM reaches the ground under it)


@njit(cache=True)
def stance_params(mass: float, gravity: float, stiffness: float, rest_length: float,
                  foot_x: float, foot_y: float) -> np.ndarray:
    p = np.empty(N_PARAM)
    set_stance_params(p, mass, gravity, stiffness, rest_length, foot_x, foot_y)
    return p


@njit(cache=True, _nrt=False)
def set_stance_params(p: np.ndarray, mass: float, gravity: float, stiffness: float,
                      rest_length: float, foot_x: float, foot_y: float) -> None:
    """Fill the parameter vector ``p`` (shape (N_PARAM,)) in place."""
    p[P_MASS], p[P_GRAVITY], p[P_STIFFNESS], p[P_REST], p[P_FOOT_X], p[P_FOOT_Y] = (
        mass, gravity, stiffness, rest_length, foot_x, foot_y)
    p[P_GROUND] = foot_y
    p[P_K_OVER_M] = stiffness / mass


@njit(cache=True, inline="always")
def flow(x: float, y: float, vx: float, vy: float, foot_x: float, foot_y: float,
         k_over_m: float, rest: float, gravity: float) -> tuple[float, float, float, float]:
    """Time derivative of the stance state (x, y, vx, vy), all scalars: the form the unrolled
    integrator step keeps in registers (inlined into its caller at numba's level)."""
    xr = x - foot_x
    yr = y - foot_y
    length = math.sqrt(xr * xr + yr * yr)
    a = k_over_m * (rest - length) / length  # = k / M * (l0 - l) / l
    return vx, vy, a * xr, a * yr - gravity


@njit(cache=True, _nrt=False)
def rhs(s: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Time derivative of the stance state ``s`` into ``out`` (both shape (4,))."""
    out[0], out[1], out[2], out[3] = flow(s[0], s[1], s[2], s[3], p[P_FOOT_X], p[P_FOOT_Y],
                                          p[P_K_OVER_M], p[P_REST], p[P_GRAVITY])


@njit(cache=True, _nrt=False)
def leg_length(s: np.ndarray, p: np.ndarray) -> float:
    xr = s[0] - p[P_FOOT_X]
    yr = s[1] - p[P_FOOT_Y]
    return math.sqrt(xr * xr + yr * yr)


@njit(cache=True, _nrt=False)
def takeoff_guard(length: float, p: np.ndarray) -> float:
    """The takeoff guard of a stance state whose leg is ``length`` long (the stance loop
    computes the length once a state, for the guard and the energy)."""
    return length - p[P_REST]


@njit(cache=True, _nrt=False)
def guard(kind: int, s: np.ndarray, p: np.ndarray) -> float:
    """Value of stance guard ``kind`` (a ``GUARD_*``) at state ``s``."""
    if kind == GUARD_TAKEOFF:
        return takeoff_guard(leg_length(s, p), p)
    return s[1] - p[P_GROUND]


@njit(cache=True, _nrt=False)
def guard_rate(kind: int, s: np.ndarray, f: np.ndarray, p: np.ndarray) -> float:
    """Time derivative of guard ``kind`` at state ``s`` with ``f = rhs(s)`` (for Newton)."""
    if kind == GUARD_TAKEOFF:
        return ((s[0] - p[P_FOOT_X]) * f[0] + (s[1] - p[P_FOOT_Y]) * f[1]) / leg_length(s, p)
    return f[1]
