"""Every invalid parameter raises ParameterError naming the parameter, the value and the range."""

from __future__ import annotations

import math

import pytest

from slipmj import GaitInit, ModelParams, ParameterError, RunSettings
from slipmj.params import load_toml

GOOD_INIT = dict(speed=1.2, vy0=0.8, attack_deg=82.0, phi0=0.2, lp0=0.15)

BAD_VALUES = [
    (ModelParams, "mass", 0.0, "> 0 kg"),
    (ModelParams, "mass", -80.0, "> 0 kg"),
    (ModelParams, "gravity", math.nan, "finite"),
    (ModelParams, "stiffness", -5.0, "> 0 N/m"),
    (ModelParams, "stiffness", math.inf, "finite"),
    (ModelParams, "rest_length", 0.0, "> 0 m"),
    (GaitInit, "speed", 0.0, "> 0 m/s"),
    (GaitInit, "speed", math.nan, "finite"),
    (GaitInit, "vy0", 0.0, "> 0 m/s"),
    (GaitInit, "vy0", -0.8, "> 0 m/s"),
    (GaitInit, "attack_deg", 0.0, "in (0, 90) deg"),
    (GaitInit, "attack_deg", 90.0, "in (0, 90) deg"),
    (GaitInit, "attack_deg", 120.0, "in (0, 90) deg"),
    (GaitInit, "phi0", 4.0, "in (-3.14159, 3.14159] rad"),
    (GaitInit, "phi0", -math.inf, "finite"),
    (GaitInit, "lp0", 0.0, "> 0 m"),
    (GaitInit, "lp0", "0.15", "a number"),
    (RunSettings, "steps", 0, ">= 1"),
    (RunSettings, "steps", 2.5, "an integer"),
    (RunSettings, "steps", True, "an integer"),
    (RunSettings, "max_period", 0, ">= 1"),
    (RunSettings, "window", 0, ">= 1"),
    (RunSettings, "eps_v", 0.0, "> 0 m/s"),
    (RunSettings, "eps_y", -1e-3, "> 0 m"),
    (RunSettings, "stance_timeout", 0.0, "> 0 s"),
    (RunSettings, "rtol", 1e-20, "in [1e-15, 0.001]"),
    (RunSettings, "atol", 0.1, "in [1e-15, 0.001]"),
]


def _make(cls, name, value):
    base = GOOD_INIT if cls is GaitInit else {}
    return cls(**{**base, name: value})


@pytest.mark.parametrize(("cls", "name", "value", "range_text"), BAD_VALUES)
def test_invalid_value_names_parameter_value_and_range(cls, name, value, range_text):
    with pytest.raises(ParameterError) as err:
        _make(cls, name, value)
    message = str(err.value)
    assert message.startswith(f"{name} must be")
    assert repr(value) in message
    assert range_text in message


def test_defaults_are_table_one():
    p = ModelParams()
    assert (p.mass, p.gravity, p.stiffness, p.rest_length) == (80.0, 9.81, 20_000.0, 1.0)
    s = RunSettings()
    assert (s.steps, s.max_period, s.window_size) == (100, 10, 20)
    assert RunSettings(max_period=4).window_size == 8
    assert RunSettings(window=5).window_size == 5


def test_integers_given_as_floats_are_accepted_and_values_normalised():
    s = RunSettings(steps=10.0)
    assert s.steps == 10 and isinstance(s.steps, int)
    p = ModelParams(mass=80)
    assert isinstance(p.mass, float)


def test_unknown_key_in_mapping_is_an_error():
    with pytest.raises(ParameterError, match=r"unknown key\(s\) 'masss'.*valid keys are"):
        ModelParams.from_mapping({"masss": 80})


def test_toml_round_trip(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text("[model]\nstiffness = 15000.0\n[init]\nspeed = 1.3\n[run]\nsteps = 7\n")
    tables = load_toml(path)
    assert tables == {"model": {"stiffness": 15000.0}, "init": {"speed": 1.3},
                      "run": {"steps": 7}}


@pytest.mark.parametrize(("text", "match"), [
    ("[model]\nstifness = 1.0\n", r"unknown key\(s\) 'stifness' in \[model\]"),
    ("[modle]\nmass = 1.0\n", r"unknown table\(s\) 'modle'"),
    ("[model\nmass = 1.0\n", "is not valid TOML"),
    ("model = 3\n", "must be a table"),
])
def test_bad_toml_is_an_error(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ParameterError, match=match):
        load_toml(path)


def test_missing_toml_is_an_error(tmp_path):
    with pytest.raises(ParameterError, match="does not exist"):
        load_toml(tmp_path / "nope.toml")
