"""Compiled batches (slipmj.analytic.run_batch, the sweep's run_batch): the same runs and rows as
slipmj.simulate point by point, to the last bit."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import slipmj
from slipmj import analytic
from slipmj.analytic import engine as E
from slipmj.params import GaitInit, ModelParams, ParameterError, RunSettings
from slipmj.result import StepRecord
from slipmj.starts import ApexStart, HybridState
from slipmj.strategies import FixedAttack, Pendulum, Retraction
from slipmj.sweep.batch import COLUMNS, run_batch, summarise_result
from slipmj.sweep.grid import AXES
from slipmj.terrain import Terrain

# Points of the paper grid (grids/paper.toml), two of every outcome and of every kind of
# classification found there: (speed, vy0, attack_deg, phi0, lp0).
PAPER_POINTS = np.array([
    (1.2081228904426098, 0.14805670008063315, 70.18456147210672, 0.2675869222730398, 0.21929698586463928),  # backward  # noqa: E501
    (1.1149137541651726, 0.7886076370254158, 65.23712544478477, -0.4198891930282116, 0.18511507539078592),  # backward  # noqa: E501
    (1.0754486620426178, 0.19382983837276696, 88.80459516923875, 0.5508346281945705, 0.1367253003641963),  # no_apex  # noqa: E501
    (1.1582186929881573, 0.2324563443660736, 80.44303839551286, -0.3393888339400291, 0.10600997712463141),  # no_apex  # noqa: E501
    (1.1829450689256191, 0.477042475529015, 87.41405458236113, -0.49586108699440956, 0.24241668600589036),  # no_touchdown  # noqa: E501
    (1.0272223129868507, 0.37247175276279443, 76.97348701283336, 0.04363376609981062, 0.19950912045314909),  # no_touchdown  # noqa: E501
    (1.2034580018371344, 0.3386647634208202, 84.96369384685532, -0.4511539153754711, 0.11945292302407325),  # no_compression  # noqa: E501
    (1.199863262474537, 0.28315132167190316, 84.1204233020544, -0.44541431330144404, 0.10216952739283443),  # no_compression  # noqa: E501
    (1.0069993827491999, 0.16147152464836836, 85.0434791549109, 0.5619571521878243, 0.21043165419250726),  # fall  # noqa: E501
    (1.1398886200040579, 0.14399342387914657, 83.15500263459981, 0.5555295579135419, 0.1323200508952141),  # fall  # noqa: E501
    (1.1161447241902351, 0.797701589949429, 80.99062293646858, 0.1738229267299175, 0.1682720154989511),  # completed, n = 0  # noqa: E501
    (1.140770148485899, 0.7063965572044253, 82.18246748121456, 0.2109887547791004, 0.16088137170299888),  # completed, n = 0  # noqa: E501
    (1.002631388604641, 0.6966778637841343, 84.86485980339349, 0.1916287411004305, 0.1472302191890776),  # n = 1 running  # noqa: E501
    (1.2169027961790562, 0.4087315438315272, 69.66776412697509, 0.05615663900971413, 0.12662864378653468),  # n = 1 hopping  # noqa: E501
    (1.9178217221051455, 1.0561909345909952, 65.01624255655334, -0.28893522061407567, 0.15343776922672986),  # n = 3  # noqa: E501
    (1.8288286495953798, 0.8927345339208841, 69.01579653369262, 0.021275135502219156, 0.14909204691648484),  # n = 4  # noqa: E501
    (1.1636416278779507, 0.7536311736330389, 88.60066222231836, 0.4907895896583795, 0.15630113827064634),  # n = 6  # noqa: E501
    (1.636175762861967, 1.365227852202952, 70.91552684530616, -0.09869762286543848, 0.21216486315242947),  # n = 10  # noqa: E501
])
SETTINGS = RunSettings(steps=100, max_period=10)


def _same(a, b) -> bool:
    """Equal to the last bit (NaN equals NaN; -0.0 differs from 0.0)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype.kind == "f" or b.dtype.kind == "f":
        return a.shape == b.shape and np.asarray(a, float).tobytes() == \
            np.asarray(b, float).tobytes()
    return a.shape == b.shape and bool(np.all(a == b))


def test_sweep_rows_are_simulate_rows_to_the_last_bit():
    params = ModelParams()
    rows = run_batch(PAPER_POINTS, first_point=7, model=params.to_dict(),
                     run=SETTINGS.to_dict())
    assert set(rows) == set(COLUMNS)
    np.testing.assert_array_equal(rows["point"], np.arange(7, 7 + len(PAPER_POINTS)))
    seen = set()
    for i, values in enumerate(PAPER_POINTS):
        init = GaitInit(**dict(zip(AXES, map(float, values), strict=True)))
        want = summarise_result(slipmj.simulate(init, params=params, settings=SETTINGS))
        for name, value in want.items():
            assert _same(rows[name][i], value), (i, name, rows[name][i], value)
        seen.add((want["outcome"], want["n"], want["kind"]))
    outcomes = {o for o, _, _ in seen}
    assert outcomes == {"backward", "no_apex", "no_touchdown", "no_compression", "fall",
                        "completed"}
    assert {n for _, n, _ in seen} == {0, 1, 3, 4, 6, 10}
    assert {k for _, _, k in seen} == {"none", "running", "hopping"}


def _run_raw_of(start, strategy, params, settings, terrain):
    prep = analytic.Prepared(start, strategy, params, terrain)
    code, rec, end, segs, drift, _smp, _ = analytic._run_chunks(prep, settings, 0.0)
    return code, rec, end, segs, drift


def _check_batch(runs, starts, strategy, params, settings, terrain, *, records="all"):
    kept = dict(zip(runs.record_rows.tolist(), runs.records, strict=True))
    for i, start in enumerate(starts):
        code, rec, end, segs, drift = _run_raw_of(start, strategy, params, settings, terrain)
        assert runs.code[i] == code and runs.outcome[i] == slipmj.outcomes.name(code)
        assert runs.steps[i] == int(np.count_nonzero(~np.isnan(rec[:, E.REC_TD_T]))) - 1
        assert _same(runs.energy_drift[i], drift)
        assert _same(runs.end[i], end) and _same(runs.end_segs[i], segs)
        if records == "all" or (records == "completed" and code == 0):
            assert _same(kept[i], rec)
        else:
            assert i not in kept


@pytest.mark.parametrize("strategy", [None, Pendulum(adapt=False), Pendulum(lp0=0.17),
                                      FixedAttack(attack_deg=72.0),
                                      Retraction(alpha_r_deg=70.0, omega_deg_s=60.0)])
def test_gait_rows_match_single_runs_for_every_strategy(strategy):
    params = ModelParams()
    settings = RunSettings(steps=12)
    starts = [GaitInit(**dict(zip(AXES, map(float, v), strict=True))) for v in PAPER_POINTS]
    runs = analytic.run_batch(PAPER_POINTS, strategy, params, settings, records="completed")
    _check_batch(runs, starts, strategy, params, settings, None, records="completed")


def test_prepared_starts_on_steps_match_single_runs():
    """Any start (HybridState, ApexStart, GaitInit objects) on uneven ground, one compiled
    call per ~BATCH_BUDGET steps: each run is the single run's, records included."""
    params = ModelParams()
    settings = RunSettings(steps=8)
    terrain = Terrain.steps([(0.6, 0.02), (1.4, -0.03)])
    gait = GaitInit(speed=1.2, vy0=0.8, attack_deg=82.0, phi0=0.2, lp0=0.15)
    flight = HybridState(phase="flight", x=0.1, y=1.0, vx=1.3, vy=0.2, leg=1,
                         phi=(0.1, -0.2), phidot=(0.0, 0.5), lp=0.15)
    for strategy, starts in ((Pendulum(lp0=0.15, vy_ref=0.8), [gait, flight]),
                             (FixedAttack(attack_deg=75.0),
                              [ApexStart(height=1.0, speed=1.3), gait, flight])):
        runs = analytic.run_batch(starts, strategy, params, settings, terrain, records="all")
        _check_batch(runs, starts, strategy, params, settings, terrain)
    assert runs.end_state(0) == analytic.end_hybrid_state(runs.end[0], runs.end_segs[0])


def test_short_compiled_calls_and_chained_long_runs_change_nothing(monkeypatch):
    params = ModelParams()
    whole = analytic.run_batch(PAPER_POINTS, None, params, SETTINGS, records="all")
    monkeypatch.setattr(analytic, "BATCH_BUDGET", 1)  # a compiled call per stance
    _check_batch(analytic.run_batch(PAPER_POINTS, None, params, SETTINGS, records="all"),
                 [GaitInit(**dict(zip(AXES, map(float, v), strict=True)))
                  for v in PAPER_POINTS], None, params, SETTINGS, None)
    assert whole.records.shape == (len(PAPER_POINTS), SETTINGS.steps + 1, E.N_REC)
    monkeypatch.setattr(analytic, "CHUNK_STEPS", 7)  # runs longer than a chunk are chained
    starts = [GaitInit(**dict(zip(AXES, map(float, v), strict=True)))
              for v in PAPER_POINTS[10:14]]
    runs = analytic.run_batch(PAPER_POINTS[10:14], None, params, RunSettings(steps=20),
                              records="completed")
    _check_batch(runs, starts, None, params, RunSettings(steps=20), None, records="completed")


def test_apex_stop_is_the_apex_map():
    start = GaitInit(speed=1.2, vy0=0.8, attack_deg=82.0, phi0=0.2, lp0=0.15)
    runs = analytic.run_batch([start], apex_stop=3, settings=RunSettings(steps=3))
    outcome, state = analytic.apex_map(start, n=3, settings=RunSettings(steps=3))
    assert runs.outcome[0] == outcome == "completed"
    assert runs.end_state(0) == state


@pytest.mark.parametrize(("column", "value", "message"), [
    (2, 95.0, "attack_deg"), (1, math.nan, "vy0"), (4, -0.1, "lp0"), (0, math.inf, "speed")])
def test_bad_gait_rows_are_refused_naming_the_value(column, value, message):
    points = PAPER_POINTS[:3].copy()
    points[1, column] = value
    with pytest.raises(ParameterError, match=message):
        analytic.run_batch(points)


def test_bad_batch_options_are_refused():
    with pytest.raises(ParameterError, match="records"):
        analytic.run_batch(PAPER_POINTS[:1], records="some")
    with pytest.raises(ParameterError, match="starts must be"):
        analytic.run_batch(np.zeros((2, 4)))
    with pytest.raises(ParameterError, match="apex_stop"):
        analytic.run_batch(PAPER_POINTS[:1], apex_stop=-1)
    empty = analytic.run_batch(np.zeros((0, 5)))
    assert empty.code.shape == (0,) and empty.records.shape[0] == 0


def test_step_records_are_the_dataclass_records():
    result = slipmj.simulate(GaitInit(speed=1.2, vy0=0.8, attack_deg=82.0, phi0=0.2, lp0=0.15),
                             steps=5)
    for record in result.steps:
        again = StepRecord(**{f.name: getattr(record, f.name)
                              for f in dataclasses.fields(StepRecord)})
        assert again == record and hash(again) == hash(record)
        assert type(record.index) is int and type(record.leg) is int
        assert all(type(getattr(record, f.name)) in (float, type(None))
                   for f in dataclasses.fields(StepRecord) if f.name not in ("index", "leg"))
        with pytest.raises(dataclasses.FrozenInstanceError):
            record.td_t = 0.0  # type: ignore[misc]
    assert result.steps[-1].next_td_t is not None and result.steps[0].index == 1


BATCH_CODE = """
import time
import numpy as np
from slipmj import analytic
row = (1.2, 0.8, 82.0, 0.2, 0.15)  # the 1-step gait: every point runs all K steps
analytic.run_batch(np.array([row]))  # compiled code loaded
print("ready", flush=True)
try:
    analytic.run_batch(np.array([row] * 20_000))  # ~40 s of compiled work
    print("finished", flush=True)
except KeyboardInterrupt:
    print("interrupted", time.time(), flush=True)
"""


def test_sigint_interrupts_a_compiled_batch_within_a_fraction_of_a_second():
    import signal
    import subprocess
    import sys
    import time

    p = subprocess.Popen([sys.executable, "-c", BATCH_CODE], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert p.stdout.readline().strip() == "ready", p.stderr.read()
        time.sleep(1.0)  # well inside the batch
        sent = time.time()
        p.send_signal(signal.SIGINT)
        words = p.stdout.readline().split()
        assert words and words[0] == "interrupted", p.stderr.read()
        assert float(words[1]) - sent < 0.5
        assert p.wait(timeout=30) == 0
    finally:
        p.kill()
