"""A rule of the user's own, from a file outside slipmj: the example, the CLI, bad rule files.

The rule is examples/own_rule.py (its engines compile once and are cached, shared by these
tests); nothing in slipmj/ names it.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import pytest

import slipmj
from slipmj.cli import main

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "own_rule.py"
APEX = ["--height", "1.0", "--speed", "5.0"]
RULE = ["--strategy-file", str(EXAMPLE), "--strategy", "apex-height", "--attack-deg", "68",
        "--gain-deg-per-m", "20"]


@pytest.fixture(scope="module", autouse=True)
def _registry_restored():
    """The rules these tests register are forgotten after them (the registry is global)."""
    from slipmj.strategies import STRATEGIES, user

    before, loaded = dict(STRATEGIES), dict(user._loaded)
    yield
    STRATEGIES.clear()
    STRATEGIES.update(before)
    user._loaded.clear()
    user._loaded.update(loaded)


@pytest.fixture(scope="module")
def rule_class():
    (cls,) = slipmj.strategies.load_file(EXAMPLE)
    return cls


@pytest.mark.slow  # its own process compiles the engine with the rule's kernels: ~45 s cold
def test_the_example_runs_as_a_script_and_prints_its_gait_and_orbit():
    """How CI runs it: ``python examples/own_rule.py``, slipmj on the path."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, str(EXAMPLE)], env=env, cwd=ROOT, capture_output=True,
                         text=True, timeout=900, check=False)
    assert out.returncode == 0, out.stderr
    lines = {ln.split(":", 1)[0].strip(): ln for ln in out.stdout.splitlines()}
    for engine in ("analytic", "mujoco"):
        assert "completed, 40 steps, period 1" in lines[engine]
    orbit = float(re.search(r"apex height ([0-9.]+) m", lines["orbit"]).group(1))
    last = float(lines["analytic"].rsplit(",", 1)[1].split()[0])
    assert orbit == pytest.approx(last, abs=1e-4)  # the gait settles on the orbit found
    assert "stable" in lines["orbit"] and "unstable" not in lines["orbit"]


def test_the_rule_is_its_own_kind_outside_the_package():
    for path in (ROOT / "slipmj").rglob("*.py"):
        assert "own_rule" not in path.read_text(), path


def test_it_runs_in_both_engines_from_the_api_and_decides_at_the_apex(rule_class):
    """The apex decision is real: landing angles follow the apex height (alpha = 68 + 20
    (y - 1) deg at a landing after the swing is done), not the ready angle."""
    rule = rule_class(attack_deg=68.0, gain_deg_per_m=20.0, swing_time=0.02)
    start = slipmj.ApexStart(height=1.0, speed=5.0)
    settings = slipmj.RunSettings(steps=6)
    for engine in slipmj.ENGINES:
        r = slipmj.simulate(start, rule, engine=engine, settings=settings)
        assert r.outcome == "completed"
        assert r.to_dict()["strategy"]["name"] == "apex-height"
        for prev, step in zip(r.steps, r.steps[1:], strict=False):
            alpha = 68.0 + 20.0 * (prev.apex_y - 1.0)
            landed = 90.0 + step.td_phi * 180.0 / 3.141592653589793
            tol = 1e-9 if engine == "analytic" else 0.05  # (MuJoCo: the servo's tracking)
            assert landed == pytest.approx(alpha, abs=tol)


def test_a_batch_of_its_runs_is_the_runs_simulate_makes(rule_class):
    """analytic.run_batch with the rule runs its own kernels (it once ran the built-in loop,
    whose apex never came: every run ended no_touchdown): apex and GaitInit starts, each run's
    outcome, steps and records those of simulate to the bit."""
    import numpy as np

    from slipmj import analytic, outcomes

    rule = rule_class(attack_deg=68.0)
    apexes = [slipmj.ApexStart(height=h, speed=v) for h in (0.98, 1.0, 1.03) for v in (4.8, 5.0)]
    rows = np.array([[5.0, 0.5, 68.0, 0.3, 0.15], [4.5, 0.8, 70.0, 0.0, 0.2]])
    gaits = [slipmj.GaitInit(*map(float, row)) for row in rows]
    for starts, batch in ((apexes, analytic.run_batch(apexes, rule, records="all")),
                          (gaits, analytic.run_batch(rows, rule, records="all"))):
        for i, start in enumerate(starts):
            result = slipmj.simulate(start, rule)
            assert outcomes.name(int(batch.code[i])) == result.outcome
            assert batch.steps[i] == result.n_steps
            _code, rec, _end, drift, _ = analytic.run_raw(
                start, slipmj.ModelParams(), slipmj.RunSettings(), strategy=rule)
            assert batch.records[i].tobytes() == rec.tobytes()
            assert batch.energy_drift[i] == drift
    assert outcomes.name(int(analytic.run_batch(apexes[1:2], rule).code[0])) == "completed"


def test_the_cli_runs_it_with_flags_from_its_fields(capsys, rule_class):
    assert main(["simulate", *RULE, *APEX, "--steps", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["strategy"] == {"name": "apex-height", "attack_deg": 68.0,
                               "gain_deg_per_m": 20.0, "height_ref": 1.0, "ready_deg": 80.0,
                               "swing_time": 0.08}
    assert main(["simulate", *RULE, *APEX, "--steps", "3", "--json", "--engine",
                 "mujoco"]) == 0
    assert json.loads(capsys.readouterr().out)["outcome"] == "completed"
    with pytest.raises(SystemExit):
        main(["simulate", "--strategy-file", str(EXAMPLE), "--help"])
    assert "--gain-deg-per-m FLOAT" in capsys.readouterr().out


def test_a_settings_table_names_the_rule(tmp_path, capsys, rule_class):
    cfg = tmp_path / "gait.toml"
    cfg.write_text('[init]\nheight = 1.0\nspeed = 5.0\n[run]\nsteps = 2\n'
                   '[strategy]\nname = "apex-height"\nattack_deg = 70\nswing_time = 0.05\n')
    assert main(["simulate", "--strategy-file", str(EXAMPLE), "--config", str(cfg),
                 "--json"]) == 0
    strategy = json.loads(capsys.readouterr().out)["strategy"]
    assert (strategy["attack_deg"], strategy["swing_time"]) == (70.0, 0.05)


def test_stability_follows_what_the_rule_declares(rule_class):
    from slipmj.stability import find_periodic

    rule = rule_class(attack_deg=68.0)
    orbit = find_periodic(slipmj.ApexStart(height=1.0, speed=5.0), rule)
    assert orbit.converged and orbit.coordinates == ("y",)
    # The orbit is a fixed point of the rule's own map (not the fixed angle's y = 0.940267).
    r = slipmj.simulate(orbit.state, rule, settings=slipmj.RunSettings(steps=2))
    assert r.steps[0].apex_y == pytest.approx(orbit.apex_y, abs=1e-9)
    assert abs(orbit.apex_y - 0.940267) > 1e-3


def test_a_rule_that_declares_nothing_is_refused_by_stability(rule_class):
    from slipmj.stability import find_periodic

    @dataclass(frozen=True)
    class Undeclared(rule_class):
        carries: ClassVar[tuple[str, ...] | None] = None

    with pytest.raises(slipmj.ParameterError, match="declares carries=None"):
        find_periodic(slipmj.ApexStart(height=1.0, speed=5.0), Undeclared(attack_deg=68.0))


def test_an_installed_package_registers_through_its_entry_point(tmp_path):
    """A distribution on the path whose entry point in ``slipmj.strategies`` names a module
    (here the example, importable as ``own_rule``): the CLI knows its rule with no flag."""
    dist = tmp_path / "my_rules-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: my-rules\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[slipmj.strategies]\nmine = own_rule\n")
    env = {**os.environ,
           "PYTHONPATH": os.pathsep.join((str(ROOT), str(tmp_path), str(EXAMPLE.parent)))}
    out = subprocess.run([sys.executable, "-m", "slipmj", "simulate", "--strategy",
                          "apex-height", "--attack-deg", "68", *APEX, "--steps", "2", "--json"],
                         env=env, cwd=tmp_path, capture_output=True, text=True, timeout=900,
                         check=False)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["strategy"]["name"] == "apex-height"


BAD_RULES = {
    "no rule": ("import slipmj\n", "defines no rule"),
    "two with one name": (EXAMPLE.read_text().replace(
        'if __name__ == "__main__":',
        "@slipmj.register_strategy(start=start, takeoff=takeoff)\n@dataclass(frozen=True)\n"
        "class Twin(slipmj.Strategy):\n    name: ClassVar[str] = 'apex-height'\n"
        "    carries: ClassVar[tuple[str, ...] | None] = ()\n\n\n"
        'if __name__ == "__main__":'), "already defined"),
    "a kernel that does not compile": (
        "import math\nfrom dataclasses import dataclass\nfrom typing import ClassVar\n"
        "from numba import njit\nimport slipmj\n\n"
        "@njit(cache=True)\ndef start(sp, mp, hs, leg, is_front):\n    return 'a string'\n\n"
        "@njit(cache=True)\ndef takeoff(sp, mp, hs, front, hind):\n"
        "    front[:] = undefined_name\n    return math.nan\n\n"
        "@slipmj.register_strategy(start=start, takeoff=takeoff)\n@dataclass(frozen=True)\n"
        "class Broken(slipmj.Strategy):\n    name: ClassVar[str] = 'broken'\n"
        "    carries: ClassVar[tuple[str, ...] | None] = ()\n", "do not compile"),
    "a syntax error": ("def (:\n", "failed to load: SyntaxError"),
    "an undeclared carries": (
        "from dataclasses import dataclass\nimport slipmj\nfrom numba import njit\n"
        "@njit\ndef k(sp, mp, hs, leg, is_front):\n    return 0.0\n"
        "@slipmj.register_strategy(start=k, takeoff=k)\n@dataclass(frozen=True)\n"
        "class R(slipmj.Strategy):\n    name = 'r'\n", "must declare carries"),
}


@pytest.mark.parametrize("case", list(BAD_RULES))
def test_a_bad_rule_file_is_one_message_naming_it(tmp_path, capsys, case):
    text, message = BAD_RULES[case]
    path = tmp_path / f"{case.replace(' ', '_')}.py"
    path.write_text(text)
    assert main(["simulate", "--strategy-file", str(path), *APEX]) == 2
    err = capsys.readouterr().err
    assert message in err and path.name in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_a_missing_rule_file_is_one_message(capsys):
    assert main(["simulate", "--strategy-file", "no_such_rule.py", *APEX]) == 2
    err = capsys.readouterr().err
    assert "strategy file 'no_such_rule.py' does not exist" in err
