"""Hopping in place: the gait kind, the hop's closed-form orbit, a sweep gait that converges to
it, and how the sweep, figures and findings keep it apart from running."""

from __future__ import annotations

import math

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from slipmj import GaitInit, ModelParams, RunSettings, simulate
from slipmj.analysis import decay_factor, gait_kind, hopping_orbit, periodicity
from slipmj.sweep import parse_grid, read_sweep, run_sweep

# Sweep point 16160 of the committed reproduction: a 1-step gait at 1.2 m/s that slows down to
# hopping in place (Vx_bar = 2.7e-11 m/s after K = 100 steps).
HOP_START = dict(speed=1.2169027961790562, vy0=0.4087315438315272,
                 attack_deg=69.66776412697509, phi0=0.05615663900971413,
                 lp0=0.12662864378653468)
RUNNING_START = dict(speed=1.2, vy0=0.8, attack_deg=82.0, phi0=0.2, lp0=0.15)  # the reference


@pytest.mark.parametrize(("n", "vx", "kind"), [
    (0, None, "none"), (0, 1.3, "none"), (1, 0.0, "hopping"), (1, 9.99e-4, "hopping"),
    (3, -5e-4, "hopping"), (1, 1e-3, "running"), (4, 1.3, "running")])
def test_gait_kind_threshold_is_eps_v(n, vx, kind):
    assert gait_kind(n, vx, 1e-3) == kind


def test_periodicity_names_the_kind():
    k = 100
    lp = np.full(k, 0.15)
    ya = np.full(k, 1.02)
    opts = dict(params=ModelParams(), settings=RunSettings())
    assert periodicity(np.full(k, 2e-4), ya, lp, completed=True, **opts).kind == "hopping"
    assert periodicity(np.full(k, 1.3), ya, lp, completed=True, **opts).kind == "running"
    assert periodicity(np.full(k, 1.3), ya, lp, completed=False, **opts).kind == "none"
    wider = RunSettings(eps_v=1e-2)  # the threshold is the settings' eps_v
    assert periodicity(np.full(k, 5e-3), ya, lp, completed=True, params=ModelParams(),
                       settings=wider).kind == "hopping"


def test_hop_closed_form_against_a_direct_integration():
    """hopping_orbit's stance time and takeoff speed against SciPy on the vertical bounce
    y'' = k/M (l0 - y) - g from touchdown at y = l0 (an independent reference)."""
    from scipy.integrate import solve_ivp

    params = ModelParams()
    hop = hopping_orbit(GaitInit(**HOP_START), params)
    k_m, g, l0 = params.stiffness / params.mass, params.gravity, params.rest_length

    def leave(t, s):
        return s[0] - l0
    leave.terminal, leave.direction = True, 1
    sol = solve_ivp(lambda t, s: [s[1], k_m * (l0 - s[0]) - g], (0.0, 2.0),
                    [l0, -hop.takeoff_vy], events=leave, rtol=1e-12, atol=1e-12,
                    method="DOP853")
    assert sol.t_events[0][0] == pytest.approx(hop.stance, abs=1e-9)
    assert sol.y_events[0][0][1] == pytest.approx(hop.takeoff_vy, abs=1e-9)
    # apex: all the start's energy is potential; flight is the vertical throw
    e0 = 0.5 * params.mass * (HOP_START["speed"] ** 2 + HOP_START["vy0"] ** 2) + \
        params.mass * g * l0 * math.sin(math.radians(HOP_START["attack_deg"]))
    assert hop.apex_y == pytest.approx(e0 / (params.mass * g), abs=1e-12)
    assert hop.flight == pytest.approx(2 * math.sqrt(2 * (hop.apex_y - l0) / g), abs=1e-12)
    assert hop.lp == pytest.approx(
        HOP_START["lp0"] * math.sqrt(hop.takeoff_vy / HOP_START["vy0"]), abs=1e-12)
    assert hopping_orbit(GaitInit(speed=0.1, vy0=0.1, attack_deg=60.0, phi0=0.0, lp0=0.1),
                         params) is None  # not enough energy to leave the ground


def test_a_sweep_hopping_gait_converges_to_the_hop():
    init = GaitInit(**HOP_START)
    run = simulate(init, steps=400)
    p = run.periodicity
    assert run.outcome == "completed" and p.n == 1 and p.kind == "hopping"
    vx = run.column("apex_vx")
    assert vx[0] > 0.1 and abs(vx[-1]) < 1e-12  # it started out running
    hop = hopping_orbit(init, ModelParams())
    last = run.steps[-2]
    assert last.apex_y == pytest.approx(hop.apex_y, abs=1e-9)
    assert last.lp == pytest.approx(hop.lp, abs=1e-9)
    assert last.to_vy == pytest.approx(hop.takeoff_vy, abs=1e-9)
    assert last.stance_duration == pytest.approx(hop.stance, abs=1e-9)
    assert last.flight_duration == pytest.approx(hop.flight, abs=1e-9)
    assert abs(last.td_phi) < 1e-12 and abs(last.to_phi) < 1e-12  # legs vertical
    # the approach is geometric: the fitted factor is the ratio of successive apex speeds
    lam = decay_factor(vx)
    assert 0.0 < lam < 1.0
    small = np.nonzero((vx > 1e-9) & (vx < 1e-4))[0]
    assert np.allclose(vx[small[1:]] / vx[small[:-1]], lam, atol=1e-3)
    # after K = 100 steps (the sweep's run) it is already hopping
    assert simulate(init, steps=100).periodicity.kind == "hopping"


def test_a_running_gait_is_running():
    p = simulate(GaitInit(**RUNNING_START), steps=100).periodicity
    assert p.n == 1 and p.kind == "running" and p.vx_mean > 1.0


def test_result_json_adds_kind_and_keeps_every_key():
    d = simulate(GaitInit(**HOP_START), steps=100).to_dict()["periodicity"]
    assert d["kind"] == "hopping"
    assert {"n", "vx_mean", "ya_mean", "lp_mean", "energy", "corr_vx_lp", "k_step_stable",
            "eps_v", "eps_y", "window", "max_period"} <= set(d)


def test_decay_factor_of_an_exact_geometric_sequence():
    vx = 0.5 * 0.8 ** np.arange(200)
    assert decay_factor(vx) == pytest.approx(0.8, rel=1e-12)
    assert decay_factor(np.full(50, 1.3)) is None  # no apex in the band


def test_simulate_cli_says_hopping_in_place(capsys):
    from slipmj.cli import main

    args = ["simulate", *(f"--{k}={v}" for k, v in (
        ("speed", HOP_START["speed"]), ("vy0", HOP_START["vy0"]),
        ("attack", HOP_START["attack_deg"]), ("phi0", HOP_START["phi0"]),
        ("lp0", HOP_START["lp0"]))), "--steps", "100"]
    assert main(args) == 0
    assert "1-step periodic, hopping in place; Vx_bar = 2.68e-11 m/s" in capsys.readouterr().out


# ---- in a sweep ------------------------------------------------------------------------------

# The hopping and the running start's coordinates crossed: 32 points, among them both gaits.
GRID = {k: [HOP_START[k], RUNNING_START[k]] for k in HOP_START}


@pytest.fixture(scope="module")
def hop_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "hop"
    run_sweep(parse_grid(GRID), out, workers=1, progress=False)
    return out


def test_sweep_rows_carry_the_kind(hop_sweep):
    table = read_sweep(hop_sweep)
    kinds = table.column("kind").to_pylist()
    n = table.column("n").to_pylist()
    vx = table.column("vx_mean").to_pylist()
    assert kinds == [gait_kind(a, b, 1e-3) for a, b in zip(n, vx, strict=True)]
    assert {"hopping", "running", "none"} == set(kinds)
    hop_row = table.column("point").to_pylist().index(0)  # point 0 is HOP_START
    assert kinds[hop_row] == "hopping"


def test_figures_and_findings_leave_hopping_out(hop_sweep, tmp_path):
    from slipmj.figures import draw_figures, of_kind, periodic_gaits
    from slipmj.sweep.findings import measure, reproduction_markdown

    table = read_sweep(hop_sweep)
    kinds = table.column("kind").to_pylist()
    hopping, running = kinds.count("hopping"), kinds.count("running")
    gaits = periodic_gaits(table)
    assert len(of_kind(gaits, "running")["n"]) == running
    m = measure(hop_sweep, stride_sample=2)
    assert m["sweep"]["kinds"]["hopping"] == hopping
    assert m["groups"]["all"]["count"] == running  # the findings count running gaits only
    assert sum(m["sweep"]["running_periods"].values()) == running
    h = m["hopping"]
    assert h["count"] == hopping
    assert h["ya_minus_closed_form"] < 1e-9 and h["lp_minus_closed_form"] < 1e-9
    assert h["rerun_kinds"] == {"hopping": hopping}
    assert 0.0 < h["decay_factor"]["max"] < 1.0
    assert h["placement_ratio"]["min"] > 1.0  # the foot lands beyond the neutral point
    text = reproduction_markdown(m, figures="figs")
    assert "## Hopping in place" in text
    assert f"- {hopping} of the {hopping + running} periodic gaits hop in place" in text
    assert "(figs/hopping_in_place.png)" in text
    names = {p.name for p in draw_figures(hop_sweep, tmp_path / "f", formats=("png",))}
    assert "hopping_in_place.png" in names and "fig6_speed.png" in names


def test_a_sweep_without_the_kind_column_gets_it(hop_sweep, tmp_path):
    """A sweep written before the kind column existed: figures compute it by the same rule."""
    import shutil

    from slipmj.figures import read_gaits_table

    old = tmp_path / "old"
    shutil.copytree(hop_sweep, old)
    for shard in (old / "shards").glob("*.parquet"):
        t = pq.read_table(shard)
        pq.write_table(t.drop_columns(["kind"]).replace_schema_metadata(t.schema.metadata),
                       shard)
    table = read_gaits_table(old)
    assert table.column("kind").to_pylist() == read_sweep(hop_sweep).column("kind").to_pylist()
    assert table.column("kind").type == pa.string()


def test_findings_report_the_multipliers_find_periodic_gives(hop_sweep, monkeypatch):
    """The hook to slipmj.stability.find_periodic: each example gait's closed-form hop, pushed
    forward by NEWTON_PUSH, goes in with the gait's rule, its orbit's multipliers come out in
    REPRODUCTION.md (a stand-in module plays find_periodic and finds the hop)."""
    import sys
    import types

    from slipmj.sweep.findings import NEWTON_PUSH, measure, reproduction_markdown

    calls = []

    class Orbit:
        def __init__(self, apex_y):
            self.apex_y = apex_y

        def to_dict(self):
            return {"n": 1, "apex_vx": 0.0, "apex_y": self.apex_y, "spectral_radius": 0.78,
                    "stable": True, "multipliers": [[0.78, 0.0], [0.1, 0.2], [0.1, -0.2]],
                    "converged": True, "residual": 1e-12, "state": {}}

    def find_periodic(start, strategy=None, *, n=1, params=None):
        calls.append((start, strategy, n))
        return Orbit(start.y + 0.5 * start.vx ** 2 / ModelParams().gravity)  # the hop's y_a

    fake = types.ModuleType("slipmj.stability")
    fake.find_periodic = find_periodic
    monkeypatch.setitem(sys.modules, "slipmj.stability", fake)
    m = measure(hop_sweep, stride_sample=2)
    floquet = m["hopping"]["floquet"]
    assert floquet["available"] and len(floquet["orbits"]) == m["hopping"]["count"]
    assert all(n == 1 and start.phase == "flight" and start.vx == NEWTON_PUSH
               for start, _, n in calls)
    hop = hopping_orbit(GaitInit(**HOP_START), ModelParams())
    g = ModelParams().gravity
    assert any(start.y == pytest.approx(hop.apex_y - 0.5 * NEWTON_PUSH ** 2 / g, abs=1e-12)
               and rule.vy_ref == HOP_START["vy0"] and rule.lp0 == HOP_START["lp0"]
               for start, rule, _ in calls)
    assert "state" not in floquet["orbits"][0]
    text = reproduction_markdown(m)
    assert "0.7800, 0.1000+0.2000i, 0.1000-0.2000i (radius 0.780)" in text
    assert "is not part of this slipmj yet" not in text
    assert "Two independent measures of the forward-speed mode agree" in text
    assert "another orbit" not in text
    # Newton may find another orbit than the hop: that orbit's multipliers are not the
    # hop's, and the table says whose they are.
    for o in floquet["orbits"]:
        o.update(apex_vx=0.6875, apex_y=0.9984, stable=False)
    text = reproduction_markdown(m)
    assert "another orbit: running, Vx 0.688 m/s, y_a 0.9984 m, unstable; 0.7800" in text
    assert "its multipliers are that orbit's, not the hop's" in text


def test_the_exact_hop_ends_backward_and_a_push_dies_out_as_in_the_sweep_run():
    """From the closed-form apex: Vx = 0 is ended by the backward rule at once; a 1e-6 m/s push
    shrinks geometrically at the factor the sweep run showed on its way in (same orbit, same
    mode), and the state stays on the closed form."""
    from slipmj import Pendulum

    params = ModelParams()
    init = GaitInit(**HOP_START)
    hop = hopping_orbit(init, params)
    rule = Pendulum(lp0=init.lp0, vy_ref=init.vy0)
    exact = simulate(hop.apex_state(params), rule, steps=10)
    assert exact.outcome == "backward" and exact.n_steps == 0
    pushes = [simulate(hop.apex_state(params, v), rule, steps=200) for v in (1e-6, 1e-9)]
    a, b = (p.column("apex_vx") for p in pushes)
    assert np.allclose(a[:30] * 1e-3, b[:30], rtol=1e-6)  # linear: the response scales with v
    assert pushes[0].periodicity.kind == "hopping" and a[-1] < 1e-17
    assert pushes[0].steps[-2].apex_y == pytest.approx(hop.apex_y, abs=1e-9)
    sweep = decay_factor(simulate(init, steps=400).column("apex_vx"))
    assert decay_factor(a, high=1e-6) == pytest.approx(sweep, abs=2e-3)


def test_hops_ended_by_the_backward_rule_are_found(tmp_path):
    """Sweep point 10580: it slows down into the hop and is ended ``backward`` after some 85
    steps, when rounding takes Vx below zero (-5e-16 m/s; at which step depends on the last bits
    of every event time before: 84 before the touchdown search stopped at Newton's
    converged iterate); the findings count it as a hop lost to that rule, and the reference
    gait (running) is not."""
    from slipmj.figures import read_gaits_table
    from slipmj.sweep.findings import _backward_hops

    lost = dict(speed=0.586483258754015, vy0=0.5432764394208789,
                attack_deg=82.3884241479449, phi0=0.012374761328101114,
                lp0=0.14872876894660295)
    grid = {k: [lost[k], RUNNING_START[k]] for k in lost}
    run_sweep(parse_grid(grid), tmp_path / "s", workers=1, progress=False)
    table = read_gaits_table(tmp_path / "s")
    out = _backward_hops(table, params=ModelParams(), settings=RunSettings())
    assert out["count"] >= 1 and 0 in out["points"]  # point 0 is the lost hop
    row = table.column("point").to_pylist().index(0)
    assert table.column("outcome")[row].as_py() == "backward"
    assert 80 <= table.column("steps")[row].as_py() < 100


def test_newton_on_the_pushed_hop_finds_the_decay_factor_as_its_multiplier():
    """Two independent measures of the hop's forward-speed mode: Newton's finite-difference
    Jacobian at the orbit (find_periodic from the hop pushed by NEWTON_PUSH) and the decay of
    a small push over many steps (a fit of ln Vx)."""
    from slipmj import Pendulum
    from slipmj.stability import find_periodic
    from slipmj.sweep.findings import NEWTON_PUSH

    params = ModelParams()
    init = GaitInit(**HOP_START)
    hop = hopping_orbit(init, params)
    rule = Pendulum(lp0=init.lp0, vy_ref=init.vy0)
    orbit = find_periodic(hop.apex_state(params, NEWTON_PUSH), rule, n=1, params=params)
    assert orbit.converged and abs(orbit.to_dict()["apex_vx"]) < 1e-9
    assert orbit.to_dict()["apex_y"] == pytest.approx(hop.apex_y, abs=1e-9)
    pushed = simulate(hop.apex_state(params, 1e-6), rule, steps=200).column("apex_vx")
    decay = decay_factor(pushed, high=1e-6)
    assert orbit.spectral_radius == pytest.approx(decay, abs=1e-3)
    assert orbit.stable
