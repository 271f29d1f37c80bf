"""The local sweep's worker processes (slipmj.sweep.executors.LocalWorkers): a worker that
dies costs only its shards, a pool that keeps dying stops with an error, and workers do not
outlive a parent killed by SIGKILL."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tomllib

import numpy as np
import psutil  # (a dependency of distributed)
import pytest
from conftest import KILL_GRID as GRID
from conftest import wait_for_shards

from slipmj.sweep import parse_grid, read_sweep
from slipmj.sweep.executors import WORKER_DEATHS, LocalWorkers


def _square(x: int) -> int:
    return x * x


def _die(x: int) -> int:
    os._exit(3)


def test_local_workers_return_every_shard_once():
    pool = LocalWorkers(2)
    with pool.results(_square, list(range(30)), lambda i: {"x": i}, name="t") as results:
        got = dict(results)
    assert got == {i: i * i for i in range(30)}


def test_local_map_keeps_the_items_order():
    assert LocalWorkers(2).map(_square, range(25)) == [i * i for i in range(25)]
    assert LocalWorkers(2).map(_square, []) == []


def test_workers_that_keep_dying_stop_the_sweep_with_an_error():
    pool = LocalWorkers(2)
    with pytest.raises(ChildProcessError, match=f"died {WORKER_DEATHS + 1} times.*shards.*"
                       "kept: rerun the same command to continue"):
        with pool.results(_die, [0, 1, 2], lambda i: {"x": i}, name="t") as results:
            list(results)


def test_a_map_whose_workers_keep_dying_says_nothing_is_kept():
    """A map (comparisons, validation) keeps no shards: its error does not promise that a
    rerun continues where it stopped."""
    with pytest.raises(ChildProcessError, match=f"died {WORKER_DEATHS + 1} times.*tasks.*"
                       "nothing of this run is kept: rerun the command") as err:
        LocalWorkers(2).map(_die, [0, 1, 2])
    assert "continue" not in str(err.value)


def _start(tmp_path):
    grid_file = tmp_path / "grid.toml"
    grid_file.write_text(GRID)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "slipmj", "sweep", "--grid", str(grid_file), "--out", str(out),
         "--workers", "2", "--batch", "40", "--no-progress"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    wait_for_shards(proc, out, 2)
    assert proc.poll() is None, "the sweep ended before it could be disturbed"
    workers = psutil.Process(proc.pid).children()
    assert len(workers) == 2, workers
    return proc, out, workers


@pytest.mark.slow
@pytest.mark.skipif(sys.platform != "linux", reason="process tables and prctl are Linux's")
def test_a_local_worker_killed_mid_sweep_costs_nothing(tmp_path):
    proc, out, workers = _start(tmp_path)
    try:
        workers[0].send_signal(signal.SIGKILL)  # one worker dies with its task
        _stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 0, stderr
    grid = parse_grid(tomllib.loads(GRID))
    table = read_sweep(out)
    assert table.column("point").to_pylist() == list(range(grid.size))
    assert np.count_nonzero(table.column("n").to_numpy() > 0) > 0


@pytest.mark.slow
@pytest.mark.skipif(sys.platform != "linux", reason="process tables and prctl are Linux's")
def test_workers_die_with_a_parent_killed_by_sigkill(tmp_path):
    proc, _out, workers = _start(tmp_path)
    try:
        proc.send_signal(signal.SIGKILL)  # the parent only, not its process group
        proc.wait(timeout=30)
        _gone, alive = psutil.wait_procs(workers, timeout=10)
        assert not alive, f"workers outlived their parent: {alive}"
    finally:
        for worker in workers:
            if worker.is_running():
                worker.kill()
