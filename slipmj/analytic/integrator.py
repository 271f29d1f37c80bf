"""Adaptive DOP853 steps of the stance flow and event location by root finding on the step length.

The step and its error control follow Hairer's DOP853 as SciPy implements it (same tableau, same
error norm, same step-size factors), compiled with numba so a step costs microseconds, not the
tens of microseconds of interpreted Python.

Events are never stepped past: when a guard changes sign over an accepted step from ``s0``, the
crossing is found by root finding on the length ``dt`` of a single fresh DOP853 step from ``s0``
(:func:`slipmj.analytic.stance.location_step`, Newton's iterates by :func:`next_iterate`).
That function of ``dt`` is smooth and at least as accurate as the step itself, so the event time
is exact to the integrator's accuracy, and the root finder brackets it to ``EVENT_TIME_TOL``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from slipmj.analytic.dop853_tableau import E3, E5, N_STAGES, A, B
from slipmj.analytic.dop853_unrolled import dop853_step4
from slipmj.analytic.dynamics import (
    P_FOOT_X,
    P_FOOT_Y,
    P_GRAVITY,
    P_K_OVER_M,
    P_REST,
    rhs,
)

SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
ERROR_EXPONENT = -1.0 / 8.0
EVENT_TIME_TOL = 1e-13  # s, width of the final bracket around an event time
WORK_ROWS = N_STAGES + 2  # rows of the scratch array k: the stages, f_new, one stage input


@njit(cache=True, _nrt=False)
def dop853_step(s: np.ndarray, f: np.ndarray, h: float, p: np.ndarray, k: np.ndarray,
                s_new: np.ndarray, f_new: np.ndarray, rtol: float, atol: float) -> float:
    """One DOP853 step of length ``h`` from ``s`` (with ``f = rhs(s)``).

    Writes the 8th-order solution into ``s_new`` and its derivative into ``f_new``; ``k`` is
    (WORK_ROWS, n) scratch. Returns the scaled error norm (accept the step when it is <= 1).
    The stance flow's 4 states take the unrolled copy of :func:`dop853_step_loops`
    (:mod:`.dop853_unrolled`, the same arithmetic in the same order).
    """
    if s.shape[0] == 4:
        err, s_new[0], s_new[1], s_new[2], s_new[3], f_new[0], f_new[1], f_new[2], f_new[3] = \
            dop853_step4(s[0], s[1], s[2], s[3], f[0], f[1], f[2], f[3], h, p[P_FOOT_X],
                         p[P_FOOT_Y], p[P_K_OVER_M], p[P_REST], p[P_GRAVITY], rtol, atol)
        return err
    return dop853_step_loops(s, f, h, p, k, s_new, f_new, rtol, atol)


@njit(cache=True, _nrt=False)
def dop853_step_loops(s: np.ndarray, f: np.ndarray, h: float, p: np.ndarray, k: np.ndarray,
                      s_new: np.ndarray, f_new: np.ndarray, rtol: float, atol: float) -> float:
    """:func:`dop853_step` for any number of states, written as loops over the tableau."""
    n = s.shape[0]
    tmp = k[N_STAGES + 1]
    for j in range(n):  # (element by element: slice assignment would need the runtime)
        k[0, j] = f[j]
    for stage in range(1, N_STAGES):
        for j in range(n):
            acc = 0.0
            for m in range(stage):
                acc += A[stage, m] * k[m, j]
            tmp[j] = s[j] + h * acc
        rhs(tmp, p, k[stage])
    for j in range(n):
        acc = 0.0
        for m in range(N_STAGES):
            acc += B[m] * k[m, j]
        s_new[j] = s[j] + h * acc
    rhs(s_new, p, f_new)
    for j in range(n):
        k[N_STAGES, j] = f_new[j]
    err5 = 0.0
    err3 = 0.0
    for j in range(n):
        scale = atol + max(abs(s[j]), abs(s_new[j])) * rtol
        e5 = 0.0
        e3 = 0.0
        for m in range(N_STAGES + 1):
            e5 += E5[m] * k[m, j]
            e3 += E3[m] * k[m, j]
        err5 += (e5 / scale) ** 2
        err3 += (e3 / scale) ** 2
    if err5 == 0.0 and err3 == 0.0:
        return 0.0
    return abs(h) * err5 / math.sqrt((err5 + 0.01 * err3) * n)


@njit(cache=True, _nrt=False)
def copy_into(dst: np.ndarray, src: np.ndarray, at: int = 0) -> None:
    """dst[at:at + len(src)] = src, element by element. A slice assignment checks for overlap
    and counts references (several times per integrator step), and compiles a shape check
    with a formatted error message: seconds of numba's time for each engine built."""
    for i in range(src.shape[0]):
        dst[at + i] = src[i]


@njit(cache=True, _nrt=False)
def step_factor(err: float) -> float:
    """Factor for the next step length from the error norm of the last one."""
    if err == 0.0:
        return MAX_FACTOR
    factor = SAFETY * err ** ERROR_EXPONENT
    return min(MAX_FACTOR, max(MIN_FACTOR, factor))


@njit(cache=True, _nrt=False)
def state_after(s0: np.ndarray, f0: np.ndarray, dt: float, p: np.ndarray, k: np.ndarray,
                out: np.ndarray, f_out: np.ndarray) -> None:
    """State a time ``dt`` (within one accepted step) after ``s0``, by one fresh DOP853 step."""
    if dt == 0.0:
        for i in range(s0.shape[0]):  # (element by element: see engine.copy_into)
            out[i] = s0[i]
            f_out[i] = f0[i]
    else:
        dop853_step(s0, f0, dt, p, k, out, f_out, 1.0, 1.0)


@njit(cache=True, _nrt=False)
def next_iterate(c: float, value: float, rate: float, a: float, b: float) -> float:
    """The next iterate of Newton's method kept inside the bracket (a, b), from c where the
    function has ``value`` and derivative ``rate`` (bisection where Newton would leave it);
    NaN once the step is within EVENT_TIME_TOL: c is then that close to the root.

    The converged test comes before the bracket's: at the root a Newton step below rounding
    lands on c, which is the bracket's end, and bisecting from there only shrank the
    bracket to the tolerance (some 35 more evaluations) to end no closer to the root."""
    if rate != 0.0:
        step = value / rate
        if abs(step) <= EVENT_TIME_TOL:
            return math.nan  # quadratic convergence: c is already within the tolerance
        if a < c - step < b:
            return c - step
    mid = 0.5 * (a + b)
    return math.nan if abs(mid - c) <= EVENT_TIME_TOL else mid
