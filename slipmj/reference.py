"""The swing legs' reference trajectory: the virtual pendulums of eq. 1, advanced in time.

Both engines take the swing legs from the same exact pendulum motion (:mod:`slipmj.pendulum`):
the analytic engine evaluates it at events and samples, the MuJoCo controller advances its
reference with this function.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from slipmj.pendulum import evaluate, motion


@njit(cache=True)
def advance_pendulums(phi: np.ndarray, phidot: np.ndarray, stance_leg: int, lp: float,
                      gravity: float, dt: float) -> None:
    """Advance both legs' pendulums (shape (2,) arrays, rad and rad/s) by ``dt`` s in place.

    Exact for any ``dt`` (closed form). The stance leg (0 or 1; -1 in flight) is not a
    pendulum and is left unchanged.
    """
    if dt <= 0.0:
        return
    for leg in range(2):
        if leg != stance_leg:
            phi[leg], phidot[leg] = evaluate(motion(phi[leg], phidot[leg], lp, gravity, 0.0), dt)
