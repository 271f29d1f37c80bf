"""Gait analysis that does not care which engine made the run.

- n-step periodicity of the apex sequence (Fig. 2, eq. 6) with the means of Fig. 2, and the
  gait's kind: running, or hopping in place (:func:`gait_kind`, :func:`hopping_orbit`);
- the eq. 7 correlation of Vx and l_p;
- the Appendix A recurrence (eq. 12), its polynomial (eq. 13) and the sqrt(3) bound (eq. 14).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slipmj import control, mechanics
from slipmj.params import GaitInit, ModelParams, RunSettings
from slipmj.result import Periodicity, SimResult, StepRecord, Trajectory, step_column
from slipmj.starts import HybridState


def find_period(vx: np.ndarray, ya: np.ndarray, *, max_period: int, window: int,
                eps_v: float, eps_y: float) -> int:
    """Smallest n in 1..N with |Vx(i) - Vx(i-n)| < eps_v and |y_a(i) - y_a(i-n)| < eps_y for
    every i among the last ``window`` apexes; 0 if there is none.

    ``vx`` and ``ya`` are per-step apex values (NaN for a step without apex, which fails the
    test). A period n needs ``window + n`` apexes; with fewer it cannot be confirmed.
    """
    vx = np.asarray(vx, dtype=float)
    ya = np.asarray(ya, dtype=float)
    k = len(vx)
    last = np.arange(k - window, k)
    for n in range(1, max_period + 1):
        if k - window - n < 0:
            break
        dv = np.abs(vx[last] - vx[last - n])
        dy = np.abs(ya[last] - ya[last - n])
        if np.all(dv < eps_v) and np.all(dy < eps_y):  # NaN compares False: not periodic
            return n
    return 0


def pearson(a: np.ndarray, b: np.ndarray) -> float | None:
    """Pearson correlation (eq. 7: covariance over the product of standard deviations)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if len(a) < 2 or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return None
    sa, sb = a.std(), b.std()
    if sa == 0.0 or sb == 0.0:
        return None
    return float(np.mean((a - a.mean()) * (b - b.mean())) / (sa * sb))


def gait_kind(n: int, vx_mean: float | None, eps_v: float) -> str:
    """What a classified run is: "none", "hopping" or "running".

    "none": no period (n = 0). "hopping" (in place): periodic with ``|Vx_bar| < eps_v``.
    "running": periodic with ``|Vx_bar| >= eps_v``.

    Why eps_v: the periodicity test counts two apex speeds within eps_v of each other as the
    same, so a gait slower than eps_v is, at the test's own resolution, the hop with Vx = 0 (an
    exact periodic orbit of the model, :func:`hopping_orbit`). A larger threshold would call
    real running gaits hopping: the paper's rule has slow 1-step running gaits that settle at
    a constant few cm/s. A run still slowing down towards the hop after K steps can pass the
    Fig. 2 test with Vx_bar above eps_v; it is running by this rule until it gets there
    (REPRODUCTION.md counts how many do, with longer runs).
    """
    if n == 0:
        return "none"
    return "hopping" if abs(vx_mean) < eps_v else "running"


def periodicity(vx: np.ndarray, ya: np.ndarray, lp: np.ndarray, *, completed: bool,
                params: ModelParams, settings: RunSettings) -> Periodicity:
    """Classify a run from its per-step apex speed, apex height and l_p (Fig. 2)."""
    window = settings.window_size
    common = dict(k_step_stable=completed, eps_v=settings.eps_v, eps_y=settings.eps_y,
                  window=window, max_period=settings.max_period,
                  classified=completed and len(vx) >= window + 1)
    n = find_period(vx, ya, max_period=settings.max_period, window=window,
                    eps_v=settings.eps_v, eps_y=settings.eps_y) if completed else 0
    if n == 0:
        return Periodicity(n=0, kind="none", vx_mean=None, ya_mean=None, lp_mean=None,
                           energy=None, corr_vx_lp=None, **common)
    vx_mean = float(np.mean(vx[-n:]))
    ya_mean = float(np.mean(ya[-n:]))
    energy = 0.5 * params.mass * vx_mean**2 + params.mass * params.gravity * ya_mean
    corr = pearson(vx[-window:], lp[-window:]) if n > 1 else None
    return Periodicity(n=n, kind=gait_kind(n, vx_mean, settings.eps_v), vx_mean=vx_mean,
                       ya_mean=ya_mean, lp_mean=float(np.mean(lp[-n:])), energy=float(energy),
                       corr_vx_lp=corr, **common)


# ---- hopping in place --------------------------------------------------------------------

@dataclass(frozen=True)
class HoppingOrbit:
    """The hop in place that a start's energy allows (:func:`hopping_orbit`).

    apex_y: apex height, m; takeoff_vy: vertical speed at takeoff, m/s; lp: the pendulum
    length eq. 5 sets at every takeoff, m; stance, flight: their durations, s.
    """

    apex_y: float
    takeoff_vy: float
    lp: float
    stance: float
    flight: float

    def apex_state(self, params: ModelParams, vx: float = 0.0) -> HybridState:
        """The hop's apex as a flight HybridState (x = 0, both legs vertical and still, leg 0
        in front), with forward speed ``vx`` (m/s) at the same energy (y lowered by
        vx^2 / 2g). The ``backward`` outcome ends a run at an apex with Vx <= 0, so the exact
        hop (vx = 0) ends there at once: push it with a small vx > 0."""
        return HybridState(phase="flight", x=0.0,
                           y=self.apex_y - 0.5 * vx * vx / params.gravity,
                           vx=vx, vy=0.0, leg=0, foot_x=None, phi=(0.0, 0.0),
                           phidot=(0.0, 0.0), lp=self.lp)


def hopping_orbit(init: GaitInit, params: ModelParams) -> HoppingOrbit | None:
    """The hop in place, Vx = 0, at the energy of the touchdown start ``init`` (closed form).

    With no forward speed and both legs vertical, the model bounces straight up and down: a
    vertical stance ends with the leg vertical at rest length (xr = 0, vx = 0), eq. 4 turns it
    into a pendulum at rest at the bottom of its swing (phi = 0, phi' = 0), which stays there
    whatever l_p eq. 5 gives it, so the next foot lands vertically below the CoM again. Every
    step is then the same: takeoff at y = l0 with ``vy_TO = sqrt(2 g (y_a - l0))``, where
    ``y_a = E / (M g)`` holds all the energy; eq. 5 sets ``l_p = l_p0 sqrt(vy_TO / vy0)``;
    flight lasts ``2 vy_TO / g``; stance is half an oscillation of the spring-mass about its
    static compression ``M g / k``, ``(pi + 2 atan(g / (w vy_TO))) / w`` with
    ``w = sqrt(k / M)``. A run that settles into hopping converges to exactly these values.
    None if the energy is too low to leave the ground (y_a <= l0).
    """
    p = params
    _, y, vx, vy = mechanics.start_state(init.speed, init.vy0, init.attack_deg, p.rest_length)
    e = mechanics.energy(p.mass, p.gravity, p.stiffness, p.rest_length, y, vx, vy,
                         p.rest_length)
    apex_y = e / (p.mass * p.gravity)
    if apex_y <= p.rest_length:
        return None
    vy_to = math.sqrt(2.0 * p.gravity * (apex_y - p.rest_length))
    w = math.sqrt(p.stiffness / p.mass)
    return HoppingOrbit(apex_y=apex_y, takeoff_vy=vy_to,
                        lp=control.updated_pendulum_length(init.lp0, vy_to, init.vy0),
                        stance=(math.pi + 2.0 * math.atan(p.gravity / (w * vy_to))) / w,
                        flight=2.0 * vy_to / p.gravity)


def decay_factor(vx: np.ndarray, *, low: float = 1e-10, high: float = 1e-3) -> float | None:
    """The factor by which a run's apex speed shrinks per step while it lies in (low, high) m/s:
    exp of the slope of a straight-line fit of ln Vx(i) against i there (None with fewer than 5
    such apexes).

    A run settling into the hop approaches it linearly once Vx is small, Vx(i) ~ c lambda^i, so
    this is lambda, the hop's Floquet multiplier along its forward-speed mode, as the run
    measures it. Below ``low`` rounding (~1e-14 m/s) takes over; above ``high`` the approach is
    not yet linear.
    """
    vx = np.asarray(vx, dtype=float)
    steps = np.nonzero((vx > low) & (vx < high))[0]
    if len(steps) < 5:
        return None
    slope = np.polyfit(steps, np.log(vx[steps]), 1)[0]
    return float(np.exp(slope))


# ---- Appendix A --------------------------------------------------------------------------

def recurrence(v0: float, v1: float, count: int) -> np.ndarray:
    """Takeoff speeds v_1..v_count of eq. 12: ``v_{k+1}^2 = (v_1^2 - v_0^2) + sqrt(v_0^3 v_k)``.

    v0 is the desired vertical speed, v1 the first takeoff's (m/s). The sequence ends in NaN
    where the right-hand side turns negative (no real speed: the model has fallen).
    """
    beta = v1 * v1 - v0 * v0
    v = np.full(count, np.nan)
    v[0] = v1
    for i in range(1, count):
        rhs = beta + math.sqrt(v0**3 * v[i - 1])
        if rhs < 0.0:
            break
        v[i] = math.sqrt(rhs)
    return v


def polynomial(a: float | np.ndarray, v0: float, v1: float) -> float | np.ndarray:
    """Eq. 13: ``P(A) = A^4 - 2 beta A^2 - v_0^3 A + beta^2`` with ``beta = v_1^2 - v_0^2``."""
    beta = v1 * v1 - v0 * v0
    return a**4 - 2.0 * beta * a**2 - v0**3 * a + beta**2


def fixed_point(v0: float, v1: float) -> float | None:
    """The limit A of eq. 12: the root of P with ``A^2 - beta = sqrt(v0^3 A) >= 0`` nearest v0.

    Squaring eq. 12 to get P adds spurious roots; only those that satisfy the unsquared fixed
    point equation are kept. None if there is none.
    """
    beta = v1 * v1 - v0 * v0
    roots = np.roots([1.0, 0.0, -2.0 * beta, -(v0**3), beta * beta])
    good = [r.real for r in roots
            if abs(r.imag) < 1e-9 and r.real > 0.0
            and abs(r.real**2 - beta - math.sqrt(v0**3 * r.real)) < 1e-9 * max(1.0, v0**2)]
    return min(good, key=lambda r: abs(r - v0)) if good else None


def root_bracket(v0: float, v1: float) -> tuple[float, float]:
    """The interval (v0, v0 + delta) that Appendix A says holds a root of P when
    v1 < sqrt(3) v0, with ``delta = sgn(beta) sqrt(|beta|)`` (eq. 14, 15)."""
    beta = v1 * v1 - v0 * v0
    delta = math.copysign(math.sqrt(abs(beta)), beta)
    return (min(v0, v0 + delta), max(v0, v0 + delta))


def make_result(*, engine: str, params: ModelParams, init: GaitInit, settings: RunSettings,
                outcome: str, steps: tuple[StepRecord, ...], end_t: float, energy_drift: float,
                trajectory: Trajectory | None = None, columns: tuple | None = None,
                **extra) -> SimResult:
    """Assemble an engine's run into a SimResult, classifying it the same way for every engine.

    ``columns``: the steps' (apex_vx, apex_y, lp) as float arrays (NaN for None) where the
    engine has them already, instead of reading them back out of the StepRecords.
    ``extra``: the SimResult fields beyond these (strategy, terrain, message, touchdown_states).
    """
    completed = outcome == "completed"
    apex_vx, apex_y, lp = columns if columns is not None else \
        (step_column(steps, c) for c in ("apex_vx", "apex_y", "lp"))
    return SimResult(
        engine=engine, params=params, init=init, settings=settings, outcome=outcome,
        end_t=float(end_t), steps=steps,
        periodicity=periodicity(apex_vx, apex_y, lp, completed=completed, params=params,
                                settings=settings),
        energy_drift=float(energy_drift), trajectory=trajectory, **extra)
