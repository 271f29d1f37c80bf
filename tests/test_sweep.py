"""Sweeps: rows equal direct simulate() runs; resume after SIGKILL; refusal; a real cluster."""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
from conftest import KILL_GRID, wait_for_shards

from slipmj import GaitInit, ModelParams, RunSettings, simulate
from slipmj.cli import main
from slipmj.sweep import AXES, SweepMismatchError, parse_grid, read_sweep, run_sweep
from slipmj.sweep.batch import run_batch

SMALL = {"speed": [1.1, 1.2, 1.3], "vy0": [0.7, 0.8], "attack_deg": [80.0, 82.0],
         "phi0": [0.2], "lp0": [0.13, 0.15]}
# Around the reference gait: a few thousand points, many of them completed 100-step runs.


def rows_by_point(table) -> dict[int, dict]:
    return {r["point"]: r for r in table.to_pylist()}


def same(a: float, b: float | None) -> bool:
    return (b is None and math.isnan(a)) or a == b


def test_batch_rows_equal_direct_simulate_results():
    grid = parse_grid(SMALL)
    points = grid.points()
    cols = run_batch(points, first_point=7, model=ModelParams().to_dict(),
                     run=RunSettings().to_dict())
    assert list(cols["point"]) == list(range(7, 7 + len(points)))
    periodic = 0
    for j, values in enumerate(points):
        result = simulate(GaitInit(**dict(zip(AXES, values, strict=True))))
        p = result.periodicity
        assert cols["outcome"][j] == result.outcome
        assert cols["steps"][j] == result.n_steps
        assert cols["n"][j] == p.n
        assert cols["kind"][j] == p.kind
        for name in ("vx_mean", "ya_mean", "lp_mean", "energy", "corr_vx_lp"):
            assert same(cols[name][j], getattr(p, name)), (j, name)
        assert cols["energy_drift"][j] == result.energy_drift
        periodic += p.n > 0
    assert periodic > 0 and periodic < len(points)  # the grid holds both kinds of run
    assert "completed" in cols["outcome"] and set(cols["outcome"]) != {"completed"}


def test_local_sweep_writes_every_point_once_with_metadata(tmp_path):
    grid = parse_grid({**SMALL, "run": {"steps": 60}})
    report = run_sweep(grid, tmp_path / "out", workers=2, batch=5, progress=False)
    assert (report.points, report.shards, report.skipped, report.computed) == (24, 5, 0, 5)
    table = read_sweep(tmp_path / "out")
    assert table.column("point").to_pylist() == list(range(24))
    np.testing.assert_array_equal(
        np.column_stack([table.column(a).to_numpy() for a in AXES]), grid.points())
    direct = run_batch(grid.points(), first_point=0, model=grid.params.to_dict(),
                       run=grid.settings.to_dict())
    assert table.column("outcome").to_pylist() == list(direct["outcome"])
    np.testing.assert_array_equal(table.column("n").to_numpy(), direct["n"])
    meta = json.loads(table.schema.metadata[b"slipmj.sweep"])
    assert meta["run"]["steps"] == 60 and meta["engine"] == "analytic"
    assert meta["slipmj_version"]
    # a rerun finds everything done and computes nothing
    again = run_sweep(grid, tmp_path / "out", workers=2, progress=False)
    assert (again.skipped, again.computed) == (5, 0)


def test_a_different_grid_or_batch_in_the_same_directory_is_refused(tmp_path, monkeypatch):
    out = tmp_path / "out"
    run_sweep(parse_grid(SMALL), out, workers=1, batch=8, progress=False)
    before = sorted(p.name for p in (out / "shards").iterdir())
    with pytest.raises(SweepMismatchError, match=r"holds a different sweep .*differs in: grid"):
        run_sweep(parse_grid({**SMALL, "lp0": [0.13, 0.16]}), out, workers=1, progress=False)
    with pytest.raises(SweepMismatchError, match="differs in: run"):
        run_sweep(parse_grid({**SMALL, "run": {"eps_v": 1e-4}}), out, workers=1,
                  progress=False)
    with pytest.raises(SweepMismatchError, match="started with --batch 8"):
        run_sweep(parse_grid(SMALL), out, workers=1, batch=4, progress=False)
    # an edited engine makes a different sweep: its rows must not join the old engine's
    monkeypatch.setattr("slipmj.sweep.runner.code_digest", lambda engine: "edited")
    with pytest.raises(SweepMismatchError, match="differs in: engine source code"):
        run_sweep(parse_grid(SMALL), out, workers=1, progress=False)
    assert sorted(p.name for p in (out / "shards").iterdir()) == before
    assert read_sweep(out).num_rows == 24


def test_cli_refuses_bad_grid_and_foreign_directory(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('speed = [1.2]\nvy0 = [0.8]\nattack_deg = [95.0]\nphi0 = [0.2]\nlp0 = [0.1]\n')
    assert main(["sweep", "--grid", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "attack_deg must be in (0, 90) deg, got 95.0" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()  # refused before anything was made
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    good = tmp_path / "good.toml"
    good.write_text('speed = [1.2]\nvy0 = [0.8]\nattack_deg = [82.0]\nphi0 = [0.2]\nlp0 = [0.15]\n')
    assert main(["sweep", "--grid", str(good), "--out", str(foreign), "--workers", "1",
                 "--no-progress"]) == 2
    assert "holds no sweep" in capsys.readouterr().err


def _shard_stats(shards: Path) -> dict[str, tuple[int, int]]:
    return {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in shards.glob("*.parquet")}


@pytest.mark.slow  # default suite under 3 min on 2 cores; CI runs -m slow
def test_sweep_killed_mid_way_resumes_without_loss_or_repeats(tmp_path):
    grid_file = tmp_path / "grid.toml"
    grid_file.write_text(KILL_GRID)
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", "import sys; from slipmj.cli import main; sys.exit(main())",
           "sweep", "--grid", str(grid_file), "--out",
           str(out), "--workers", "2", "--batch", "40", "--no-progress"]
    # Its own session, so SIGKILL reaches the sweep and the Dask workers it started.
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    shards = out / "shards"
    try:
        wait_for_shards(proc, out, 3)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    killed = _shard_stats(shards)
    grid = parse_grid(tomllib.loads(KILL_GRID))
    total = math.ceil(grid.size / 40)
    assert 3 <= len(killed) < total, "the sweep was not killed mid-way"

    result = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert f"{len(killed)} shards already finished, {total - len(killed)} computed now" \
        in result.stdout
    after = _shard_stats(shards)
    assert all(after[name] == stat for name, stat in killed.items())  # not rewritten
    assert len(after) == total and not list(shards.glob("*.tmp"))
    table = read_sweep(out)
    assert table.column("point").to_pylist() == list(range(grid.size))  # none lost/repeated
    # and the resumed rows are those of an uninterrupted computation
    some = np.arange(0, grid.size, 97)
    direct = run_batch(grid.points()[some], first_point=0, model=grid.params.to_dict(),
                       run=grid.settings.to_dict())
    assert [table.column("outcome")[int(i)].as_py() for i in some] == list(direct["outcome"])
    np.testing.assert_array_equal(table.column("n").to_numpy()[some], direct["n"])


@pytest.fixture
def loopback_cluster(tmp_path):
    """A real Dask scheduler and two single-thread workers, each its own process."""
    scheduler_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
         "--port", "0", "--no-dashboard", "--scheduler-file", str(scheduler_file)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)]
    try:
        deadline = time.monotonic() + 60
        address = None
        while address is None and time.monotonic() < deadline:
            try:  # the scheduler may be half-way through writing the file
                address = json.loads(scheduler_file.read_text())["address"]
            except (FileNotFoundError, ValueError, KeyError):
                time.sleep(0.1)
        assert address is not None, "the Dask scheduler did not start within 60 s"
        for _ in range(2):
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                 "--nworkers", "1", "--no-dashboard", "--host", "127.0.0.1"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True))
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for proc in reversed(procs):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def test_sweep_through_an_existing_scheduler_with_two_workers(tmp_path, loopback_cluster):
    from distributed import Client

    out = tmp_path / "out"
    grid = tmp_path / "grid.toml"
    grid.write_text('speed = [1.1, 1.2, 1.3]\nvy0 = [0.7, 0.8]\nattack_deg = [80.0, 82.0]\n'
                    'phi0 = [0.2]\nlp0 = [0.13, 0.15]\n')
    assert main(["sweep", "--grid", str(grid), "--out", str(out), "--scheduler",
                 loopback_cluster, "--batch", "3", "--no-progress"]) == 0
    table = read_sweep(out)
    assert table.column("point").to_pylist() == list(range(24))
    direct = run_batch(parse_grid(SMALL).points(), first_point=0,
                       model=ModelParams().to_dict(), run=RunSettings().to_dict())
    assert table.column("outcome").to_pylist() == list(direct["outcome"])
    np.testing.assert_array_equal(table.column("vx_mean").to_numpy(), direct["vx_mean"])
    with Client(loopback_cluster) as client:
        ran = client.run(lambda dask_worker: dask_worker.state.executed_count)
    assert len(ran) == 2 and all(n > 0 for n in ran.values())  # both workers ran sweep tasks


@pytest.mark.slow  # default suite under 3 min on 2 cores; CI runs -m slow
def test_a_worker_killed_mid_sweep_costs_nothing(tmp_path, loopback_cluster):
    from distributed import Client

    grid_file = tmp_path / "grid.toml"
    grid_file.write_text(KILL_GRID)
    out = tmp_path / "out"
    with Client(loopback_cluster) as client:
        pids = client.run(os.getpid)  # worker address -> pid
    proc = subprocess.Popen(
        [sys.executable, "-c", "import sys; from slipmj.cli import main; sys.exit(main())",
         "sweep", "--grid", str(grid_file), "--out", str(out), "--scheduler", loopback_cluster,
         "--batch", "40", "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    wait_for_shards(proc, out, 2)
    assert proc.poll() is None, "the sweep ended before a worker could be killed"
    os.kill(next(iter(pids.values())), signal.SIGKILL)  # one worker dies with its task
    _stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    grid = parse_grid(tomllib.loads(KILL_GRID))
    assert read_sweep(out).column("point").to_pylist() == list(range(grid.size))


@pytest.mark.slow  # default suite under 3 min on 2 cores; CI runs -m slow
def test_ctrl_c_stops_cleanly_and_the_rerun_completes(tmp_path):
    grid_file = tmp_path / "grid.toml"
    grid_file.write_text(KILL_GRID)
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", "import sys; from slipmj.cli import main; sys.exit(main())",
           "sweep", "--grid", str(grid_file), "--out", str(out), "--workers", "2", "--batch",
           "40", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    wait_for_shards(proc, out, 2)
    assert proc.poll() is None, "the sweep ended before it could be interrupted"
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C sends to the terminal's process group
    _stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "interrupted" in stderr
    done = _shard_stats(out / "shards")
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert f"{len(done)} shards already finished" in result.stdout
    grid = parse_grid(tomllib.loads(KILL_GRID))
    assert read_sweep(out).column("point").to_pylist() == list(range(grid.size))


def test_mujoco_engine_rows_equal_its_simulate_results():
    pytest.importorskip("mujoco")
    points = np.array([[1.2, 0.8, 82.0, 0.2, 0.15], [1.0, 0.6, 80.0, 0.2, 0.12]])
    cols = run_batch(points, first_point=0, model={}, run={"steps": 4}, engine="mujoco")
    for j, values in enumerate(points):
        result = simulate(GaitInit(**dict(zip(AXES, values, strict=True))), engine="mujoco",
                          steps=4)
        assert cols["outcome"][j] == result.outcome
        assert cols["steps"][j] == result.n_steps
        assert cols["energy_drift"][j] == result.energy_drift
