"""The piecewise-flat ground of :class:`slipmj.terrain.Terrain` for the compiled engine.

``edges`` (n,) and ``levels`` (n + 1,): the ground is ``levels[j]`` on
``[edges[j-1], edges[j])`` (``levels[0]`` before the first edge). On flat ground ``edges`` is
empty and everything below reduces to the plain ``y = 0`` of docs/MODEL.md.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, _nrt=False)
def cell(edges: np.ndarray, x: float) -> int:
    """Index into ``levels`` of the ground at x (an edge belongs to the level after it)."""
    return int(np.searchsorted(edges, x, side="right"))


@njit(cache=True, _nrt=False)
def height(edges: np.ndarray, levels: np.ndarray, x: float) -> float:
    if edges.shape[0] == 0:
        return levels[0]
    return levels[cell(edges, x)]


@njit(cache=True)
def com_landing_time(t0: float, x0: float, y0: float, vx: float, vy: float, g: float,
                     edges: np.ndarray, levels: np.ndarray) -> float:
    """First time >= t0 at which the ballistic CoM from (x0, y0, vx, vy) at t0 reaches the
    ground under it: a tread (y = level, descending) or the riser of a higher block it flies
    into. Exact (closed form per block)."""
    c = cell(edges, x0)
    t_enter = 0.0  # time (since t0) the CoM entered block c
    n = edges.shape[0]
    while True:
        h = levels[c]
        disc = vy * vy + 2.0 * g * (y0 - h)
        tau = (vy + math.sqrt(disc)) / g if disc >= 0.0 else t_enter
        # When does the CoM leave block c (forward through edges[c], back through edges[c-1])?
        if vx > 0.0 and c < n:
            t_exit = (edges[c] - x0) / vx
        elif vx < 0.0 and c > 0:
            t_exit = (edges[c - 1] - x0) / vx
        else:
            t_exit = math.inf
        if tau <= t_exit:
            return t0 + max(tau, t_enter)
        c_next = c + 1 if vx > 0.0 else c - 1
        y_exit = y0 + vy * t_exit - 0.5 * g * t_exit * t_exit
        if y_exit <= levels[c_next]:
            return t0 + t_exit  # into the riser of a higher block
        c = c_next
        t_enter = t_exit
