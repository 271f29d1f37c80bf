"""Typed, engine-independent results: per-step records, periodicity and the run.

Both engines return a :class:`SimResult`; ``to_dict()`` gives the same JSON for both, so the
analysis, comparison and plotting code never asks which engine made a run.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from slipmj.params import ModelParams, RunSettings


@dataclass(frozen=True)
class StepRecord:
    """Step i: stance i, takeoff i, flight i with apex i, up to touchdown i+1.

    Times in s, angles in rad (docs/MODEL.md convention), speeds in m/s, lengths in m. A field is
    None where its event did not happen (the run ended first, or touchdown came before apex).
    """

    index: int                 # i, from 1
    leg: int                   # which leg (0 or 1) is the stance leg of this step
    td_t: float                # touchdown i
    td_phi: float              # stance leg angle at touchdown i
    td_foot_x: float           # where its foot landed
    to_t: float | None = None  # takeoff i
    to_vx: float | None = None
    to_vy: float | None = None
    to_phi: float | None = None     # eq. 4 pendulum angle of the leg taking off
    to_phidot: float | None = None  # eq. 4 pendulum rate
    lp: float | None = None         # l_p(i), set at takeoff i by eq. 5
    apex_t: float | None = None
    apex_vx: float | None = None
    apex_y: float | None = None
    next_td_t: float | None = None  # touchdown i+1
    td_foot_y: float | None = None  # height of the ground the foot landed on (0 on flat ground)
    apex_y_abs: float | None = None  # apex height above the datum (apex_y: above the ground
                                     # under the CoM at the apex; equal on flat ground)

    @property
    def stance_duration(self) -> float | None:
        return None if self.to_t is None else self.to_t - self.td_t

    @property
    def flight_duration(self) -> float | None:
        if self.to_t is None or self.next_td_t is None:
            return None
        return self.next_td_t - self.to_t

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["stance_duration"] = self.stance_duration
        d["flight_duration"] = self.flight_duration
        return d


@dataclass(frozen=True)
class Periodicity:
    """n-step periodicity of the apex sequence (Fig. 2) and its means; eq. 7 correlation.

    n = 0: no period up to N was found (or the run did not complete). The means are over the
    last n apexes and None when n = 0; corr_vx_lp is None unless n > 1. classified is False
    when the run was not tested at all: it ended early, or K < window + 1 (a period n needs
    window + n apexes).
    kind: "running" (periodic and moving forward), "hopping" (periodic with |Vx_bar| < eps_v:
    hopping in place) or "none" (n = 0); :func:`slipmj.analysis.gait_kind` says why.
    """

    n: int
    kind: str                  # "running", "hopping" or "none"
    vx_mean: float | None
    ya_mean: float | None
    lp_mean: float | None
    energy: float | None
    corr_vx_lp: float | None
    k_step_stable: bool        # completed all K steps without an early end
    eps_v: float
    eps_y: float
    window: int
    max_period: int
    classified: bool = True

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Trajectory:
    """A uniformly sampled run, arrays of shape (n,) (legs: shape (n, 2)).

    stance_leg is -1 in flight; front_leg is the leg that lands next (in stance, the one
    swinging); stance_foot_x is NaN in flight. Angles are rad, lengths m, speeds m/s.
    """

    t: np.ndarray
    com: np.ndarray           # (n, 2) x, y
    com_vel: np.ndarray       # (n, 2) vx, vy
    phi: np.ndarray           # (n, 2) leg angles: pendulum angle if swinging, geometric if stance
    phidot: np.ndarray        # (n, 2)
    lp: np.ndarray
    stance_leg: np.ndarray    # int
    front_leg: np.ndarray     # int
    stance_foot_x: np.ndarray
    leg_length: np.ndarray    # (n, 2) l0 for swinging legs, spring length for the stance leg
    energy: np.ndarray        # J, docs/MODEL.md's E
    phi_ref: np.ndarray | None = None     # (n, 2) swing reference angle (NaN in stance)
    hip_torque: np.ndarray | None = None  # (n, 2) N m (zero in the massless analytic model)
    grf: np.ndarray | None = None         # (n, 2) ground reaction force (x, y) on the body, N
    stance_foot_y: np.ndarray | None = None  # height of the stance foot (NaN in flight), m


@dataclass(frozen=True)
class SimResult:
    """One run. ``init`` is its start (a GaitInit, ApexStart or HybridState); ``strategy`` the
    swing-leg strategy with its defaults filled in; ``message`` says more about an early end
    (the MuJoCo warning, say); ``touchdown_states`` (MuJoCo runs) is the HybridState at every
    touchdown."""

    engine: str
    params: ModelParams
    init: Any
    settings: RunSettings
    outcome: str
    end_t: float
    steps: tuple[StepRecord, ...]
    periodicity: Periodicity
    energy_drift: float        # max |E - E0| / E0 over the run
    trajectory: Trajectory | None = field(default=None, compare=False, repr=False)
    strategy: Any = None
    terrain: Any = None
    message: str | None = None
    touchdown_states: tuple | None = field(default=None, compare=False, repr=False)

    @property
    def n_steps(self) -> int:
        """Number of completed steps (touchdown i+1 reached)."""
        return sum(1 for s in self.steps if s.next_td_t is not None)

    def column(self, name: str) -> np.ndarray:
        """One StepRecord field over all steps as a float array, NaN where it is None."""
        return step_column(self.steps, name)

    def to_dict(self) -> dict[str, Any]:
        return {
            "engine": self.engine,
            "params": self.params.to_dict(),
            "init": self.init.to_dict(),
            "start_kind": start_kind(self.init),
            "strategy": None if self.strategy is None else self.strategy.to_dict(),
            "terrain": None if self.terrain is None else self.terrain.to_dict(),
            "settings": self.settings.to_dict(),
            "outcome": self.outcome,
            "message": self.message,
            "end_t": self.end_t,
            "steps_completed": self.n_steps,
            "energy_drift": self.energy_drift,
            "steps": [s.to_dict() for s in self.steps],
            "periodicity": self.periodicity.to_dict(),
        }


def start_kind(start: Any) -> str:
    from slipmj.starts import start_kind as kind

    return kind(start)


def step_column(steps: tuple[StepRecord, ...], name: str) -> np.ndarray:
    """One StepRecord field over ``steps`` as a float array, NaN where it is None."""
    return np.array([getattr(s, name) for s in steps], dtype=float)  # None -> NaN


def step_records_from_array(rec: np.ndarray, columns: dict[str, int]) -> tuple[StepRecord, ...]:
    """Build StepRecords from an engine's (K+1, n) record array (NaN = did not happen).

    Row i is step i+1; the last row holds only touchdown K+1, which becomes step K's
    next_td_t.
    """
    td_t = rec[:, columns["td_t"]]
    n = min(int(np.count_nonzero(~np.isnan(td_t))), rec.shape[0] - 1)
    names = [name for name in columns if name != "leg"]
    table = np.column_stack([rec[:n, [columns[name] for name in names]], td_t[1:n + 1]])
    # One conversion to Python objects, NaN -> None: much faster than per-cell checks.
    keys = ("index", "leg", *names, "next_td_t")
    cells = np.empty((n, len(keys)), dtype=object)
    cells[:, 0] = np.arange(1, n + 1)
    cells[:, 1] = rec[:n, columns["leg"]].astype(int)
    cells[:, 2:] = np.where(np.isnan(table), None, table)
    defaults = {f.name: f.default for f in dataclasses.fields(StepRecord)  # fields the engine
                if f.name not in keys}                                  # has no column for
    # The attributes set directly in the instance's own dict, as the frozen __init__ would set
    # them field by field at several times the cost (a 100-step run's records: ~0.09 ms
    # instead of ~0.5 ms; a dict built and then assigned as __dict__, ~0.12 ms).
    new = object.__new__
    records = []
    for row in cells.tolist():  # (each row has a cell for every key)
        record = new(StepRecord)
        attributes = record.__dict__
        attributes.update(zip(keys, row, strict=True))
        if defaults:
            attributes.update(defaults)
        records.append(record)
    return tuple(records)
