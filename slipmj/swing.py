"""Swing-leg motions: what a leg that is not in stance does over time, as exact functions.

A strategy (:mod:`slipmj.strategies`) decides at each takeoff which motion each swinging leg
follows until the next takeoff; both engines then evaluate the same motion (the analytic engine
at events and samples, the MuJoCo hip servo at every physics step). A motion is a small float
array (``SEG_N`` long, kind in ``seg[0]``) made by the constructors below and read by
:func:`evaluate_segment`, which returns the angle, rate and acceleration (rad, rad/s, rad/s^2;
angles as docs/MODEL.md: from the downward vertical, positive with the foot behind the body).

Kinds:
- ``SEG_PENDULUM``: the virtual pendulum of eq. 1 in closed form (:mod:`slipmj.pendulum`);
- ``SEG_HOLD``: a fixed angle;
- ``SEG_BLEND``: a quintic from (phi0, phi0', 0) at t0 to (phi1, 0, 0) at t0 + T, then held:
  the smooth return of a fixed-angle or retraction leg to its target after takeoff;
- ``SEG_RAMP``: held at phi_r until t_a, then ``phi_r + omega (t - t_a)``, up to phi_max
  (swing-leg retraction, Seyfarth et al. 2003);
- ``SEG_CUSTOM``: a rule's own motion (its ``motion`` and ``motion_rate`` kernels read the rest
  of the segment, see :mod:`slipmj.strategies.base`): the engines specialised for a rule that
  has one (:mod:`slipmj.strategies.compiled`) evaluate it before these kinds, which the shared
  engines evaluate as they are.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from slipmj.pendulum import N_MOTION, evaluate_at, max_rate, motion

SEG_PENDULUM, SEG_HOLD, SEG_BLEND, SEG_RAMP, SEG_CUSTOM = 0.0, 1.0, 2.0, 3.0, 4.0
SEG_N = 2 + N_MOTION  # kind, the pendulum motion (N_MOTION), g / l_p

# Offsets inside a segment (after seg[0], the kind).
_P_MOTION = 1                      # SEG_PENDULUM: motion array, then g / l_p
_P_W2 = 1 + N_MOTION
_B_T0, _B_T, _B_PHI0, _B_W0, _B_PHI1, _B_C3, _B_C4, _B_C5 = range(1, 9)   # SEG_BLEND
_R_PHI, _R_TA, _R_OMEGA, _R_MAX = range(1, 5)                            # SEG_RAMP


@njit(cache=True)
def pendulum_segment(phi: float, phidot: float, lp: float, g: float, t0: float) -> np.ndarray:
    """The exact pendulum through (phi, phi') at t0 with length lp (m) under gravity g."""
    seg = np.zeros(SEG_N)
    seg[0] = SEG_PENDULUM
    mo = motion(phi, phidot, lp, g, t0)
    for i in range(N_MOTION):  # (element by element: see analytic.engine.copy_into)
        seg[_P_MOTION + i] = mo[i]
    seg[_P_W2] = g / lp
    return seg


@njit(cache=True)
def hold_segment(phi: float) -> np.ndarray:
    seg = np.zeros(SEG_N)
    seg[0] = SEG_HOLD
    seg[1] = phi
    return seg


@njit(cache=True)
def blend_segment(t0: float, duration: float, phi0: float, w0: float,
                  phi1: float) -> np.ndarray:
    """Quintic from (phi0, w0, 0) at t0 to (phi1, 0, 0) at t0 + duration, then held."""
    seg = np.zeros(SEG_N)
    seg[0] = SEG_BLEND
    d = phi1 - phi0
    T = duration
    seg[_B_T0], seg[_B_T], seg[_B_PHI0], seg[_B_W0], seg[_B_PHI1] = t0, T, phi0, w0, phi1
    seg[_B_C3] = (20.0 * d - 12.0 * w0 * T) / (2.0 * T**3)
    seg[_B_C4] = (-30.0 * d + 16.0 * w0 * T) / (2.0 * T**4)
    seg[_B_C5] = (12.0 * d - 6.0 * w0 * T) / (2.0 * T**5)
    return seg


@njit(cache=True)
def ramp_segment(phi_r: float, t_a: float, omega: float, phi_max: float) -> np.ndarray:
    """Held at phi_r until t_a, then rotating at omega (rad/s, >= 0) up to phi_max."""
    seg = np.zeros(SEG_N)
    seg[0] = SEG_RAMP
    seg[_R_PHI], seg[_R_TA], seg[_R_OMEGA], seg[_R_MAX] = phi_r, t_a, omega, phi_max
    return seg


@njit(cache=True, _nrt=False)
def evaluate_segment(seg: np.ndarray, t: float) -> tuple[float, float, float]:
    """(phi, phi', phi'') of the motion ``seg`` at time t (s)."""
    phi, rate = segment_angle(seg, t)
    kind = seg[0]
    if kind == SEG_PENDULUM:
        return phi, rate, -seg[_P_W2] * math.sin(phi)
    if kind == SEG_BLEND:
        tau, ended = _blend_time(seg, t)
        if ended:
            return phi, rate, 0.0
        c3, c4, c5 = seg[_B_C3], seg[_B_C4], seg[_B_C5]
        return phi, rate, tau * (6.0 * c3 + tau * (12.0 * c4 + tau * 20.0 * c5))
    return phi, rate, 0.0


@njit(cache=True, _nrt=False)
def _blend_time(seg: np.ndarray, t: float) -> tuple[float, bool]:
    """Time into the blend ``seg`` at t (0 before it starts), and whether it has ended."""
    tau = t - seg[_B_T0]
    if tau >= seg[_B_T]:
        return tau, True
    return (0.0 if tau < 0.0 else tau), False


@njit(cache=True, _nrt=False)
def segment_angle(seg: np.ndarray, t: float) -> tuple[float, float]:
    """(phi, phi') of the motion ``seg`` at time t (s): :func:`evaluate_segment` without the
    acceleration, which the analytic engine never needs (a pendulum's costs a sine)."""
    kind = seg[0]
    if kind == SEG_PENDULUM:
        return evaluate_at(seg, _P_MOTION, t)
    if kind == SEG_HOLD:
        return seg[1], 0.0
    if kind == SEG_BLEND:
        tau, ended = _blend_time(seg, t)
        if ended:
            return seg[_B_PHI1], 0.0
        c1, c3, c4, c5 = seg[_B_W0], seg[_B_C3], seg[_B_C4], seg[_B_C5]
        phi = seg[_B_PHI0] + tau * (c1 + tau * tau * (c3 + tau * (c4 + tau * c5)))
        rate = c1 + tau * tau * (3.0 * c3 + tau * (4.0 * c4 + tau * 5.0 * c5))
        return phi, rate
    # SEG_RAMP
    tau = t - seg[_R_TA]
    if tau <= 0.0:
        return seg[_R_PHI], 0.0
    phi = seg[_R_PHI] + seg[_R_OMEGA] * tau
    if phi >= seg[_R_MAX]:
        return max(seg[_R_MAX], seg[_R_PHI]), 0.0
    return phi, seg[_R_OMEGA]


@njit(cache=True, _nrt=False)
def segment_max_rate(seg: np.ndarray) -> float:
    """An upper bound of |phi'| over the motion, rad/s (sets the touchdown scan's interval)."""
    kind = seg[0]
    if kind == SEG_PENDULUM:
        return max_rate(seg, _P_MOTION)
    if kind == SEG_HOLD:
        return 0.0
    if kind == SEG_BLEND:
        T = seg[_B_T]
        return (abs(seg[_B_W0]) + 3.0 * abs(seg[_B_C3]) * T * T
                + 4.0 * abs(seg[_B_C4]) * T**3 + 5.0 * abs(seg[_B_C5]) * T**4)
    return seg[_R_OMEGA]


@njit(cache=True, _nrt=False)
def segment_angle_bounds(seg: np.ndarray, t0: float, phi0: float, rate0: float,
                         t: float) -> tuple[float, float]:
    """An interval sure to hold the motion's angle at time t, from its (phi, phi') at t0
    (rad): the rate bound of :func:`segment_max_rate`, and for a pendulum the tighter
    ``phi0 + phi0' (t - t0) +- (g / l_p) (t - t0)^2 / 2`` (|phi''| <= g / l_p). A rule's own
    kind gets no bound (its rate bound is the rule's word, not a proof)."""
    if seg[0] == SEG_CUSTOM:
        return -math.inf, math.inf
    dt = abs(t - t0)
    reach = abs(segment_max_rate(seg)) * dt
    lo, hi = phi0 - reach, phi0 + reach
    if seg[0] == SEG_PENDULUM:
        mid = phi0 + rate0 * (t - t0)
        bend = 0.5 * seg[_P_W2] * dt * dt
        lo, hi = max(lo, mid - bend), min(hi, mid + bend)
    return lo, hi
