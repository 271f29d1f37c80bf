"""``slipmj simulate --engine mujoco``: the same JSON as the analytic engine's."""

from __future__ import annotations

import json

from slipmj.cli import main

GAIT = ["--speed", "1.2", "--vy0", "0.8", "--attack", "82", "--phi0", "0.2", "--lp0", "0.15"]


def test_simulate_mujoco_json(capsys):
    assert main(["simulate", *GAIT, "--steps", "3", "--engine", "mujoco", "--json"]) == 0
    mj = json.loads(capsys.readouterr().out)
    assert main(["simulate", *GAIT, "--steps", "3", "--json"]) == 0
    an = json.loads(capsys.readouterr().out)
    assert mj["engine"] == "mujoco" and an["engine"] == "analytic"
    assert mj.keys() == an.keys() and mj["steps"][0].keys() == an["steps"][0].keys()
    assert mj["outcome"] == an["outcome"] == "completed" and mj["steps_completed"] == 3
    for a, m in zip(an["steps"], mj["steps"], strict=True):
        assert abs(a["apex_y"] - m["apex_y"]) < 1e-3


def test_simulate_mujoco_table(capsys):
    assert main(["simulate", *GAIT, "--steps", "2", "--engine", "mujoco"]) == 0
    assert "slipmj mujoco run" in capsys.readouterr().out
