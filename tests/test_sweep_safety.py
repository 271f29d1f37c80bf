"""Sweeps: one per directory (a lock naming its holder, stale locks taken over), every bad
argument refused before anything is written, and Ctrl-C stops the sweep quietly."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys

import pytest
from conftest import wait_for_shards

from slipmj.cli import main
from slipmj.sweep.lock import LOCK_NAME, SweepLock, SweepLockedError

GRID = """speed = [1.2, 1.3]\nvy0 = [0.8]\nattack_deg = [82.0]\nphi0 = [0.2]\nlp0 = [0.15]\n"""


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_second_lock_is_refused_naming_the_holder(tmp_path):
    with SweepLock(tmp_path):
        with pytest.raises(SweepLockedError) as err:
            SweepLock(tmp_path).acquire()
        text = str(err.value)
        assert f"process {os.getpid()} on host {socket.gethostname()!r}" in text
    assert not (tmp_path / LOCK_NAME).exists()  # released
    with SweepLock(tmp_path):  # and free again
        pass


@pytest.mark.parametrize("content", [
    "dead", "{not json", json.dumps({"pid": 1, "host": socket.gethostname(), "started": "0"})])
def test_a_stale_lock_is_taken_over(tmp_path, content):
    """A killed sweep's lock (its process gone, or pid 1 that started at another time, i.e.
    a reused pid) and a lock file that cannot be read are stale."""
    if content == "dead":
        content = json.dumps({"pid": _dead_pid(), "host": socket.gethostname()})
    (tmp_path / LOCK_NAME).write_text(content)
    with SweepLock(tmp_path) as lock:
        holder = json.loads((tmp_path / LOCK_NAME).read_text())
        assert holder["pid"] == os.getpid() and lock.held


def test_a_lock_from_another_host_is_not_taken(tmp_path):
    (tmp_path / LOCK_NAME).write_text(json.dumps({"pid": 12, "host": "elsewhere"}))
    with pytest.raises(SweepLockedError, match=r"host 'elsewhere'.*if it no longer runs, delete"):
        SweepLock(tmp_path).acquire()


@pytest.mark.parametrize(("setup", "args", "message"), [
    ("file", [], "exists and is not a folder"),
    (None, ["--out", "/proc/slipmj-sweep"], "cannot create the sweep directory"),
    (None, ["--scheduler", "not a url"], "--scheduler must be a Dask scheduler address"),
    ("num", [], "speed.num in"),
    ("steps", [], "steps must be in the plausible range"),
    ("steps_no_limits", ["--no-limits"], "would need"),
])
def test_bad_sweep_arguments_exit_2_before_anything_is_written(tmp_path, capsys, setup, args,
                                                                message):
    grid = tmp_path / "grid.toml"
    out = tmp_path / "out"
    text = GRID
    if setup == "file":
        out.write_text("not a folder")
    elif setup == "num":
        text = text.replace("speed = [1.2, 1.3]", "speed = {start = 1.0, stop = 2.0, "
                            "num = 1000000000000}")
    elif setup == "steps":
        text += "[run]\nsteps = 1000000000\n"
    elif setup == "steps_no_limits":
        text += "[run]\nsteps = 1000000000\n"
    grid.write_text(text)
    argv = ["sweep", "--grid", str(grid), "--out", str(out), "--no-progress", *args]
    if "--out" in args:
        argv = ["sweep", "--grid", str(grid), "--no-progress", *args]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1
    if setup != "file":
        assert not (out / "manifest.json").exists()


@pytest.mark.slow
def test_two_sweeps_on_one_folder_and_a_quiet_ctrl_c(tmp_path):
    """A sweep holds its folder: a second one is refused naming it; Ctrl-C (to the whole
    process group, as a terminal sends it) stops the first with one line; rerunning finishes
    the sweep with every point exactly once."""
    grid = tmp_path / "grid.toml"
    # running gaits (half complete 100 steps, ~1 ms a point): the sweep outlasts the second
    # command's start on 2 cores (the whole paper box runs at ~60,000 points/s)
    grid.write_text("speed = {low = 1.0, high = 1.4}\nvy0 = {low = 0.7, high = 0.9}\n"
                    "attack_deg = {low = 80.0, high = 84.0}\nphi0 = {low = 0.15, high = 0.25}\n"
                    "lp0 = {low = 0.13, high = 0.17}\n[sample]\ncount = 20000\n")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "slipmj", "sweep", "--grid", str(grid), "--out", str(out),
           "--no-progress", "--workers", "2", "--batch", "200"]
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             start_new_session=True)
    try:
        wait_for_shards(first, out, 1, timeout=180, poll=0.2)
        assert first.poll() is None, first.communicate()
        second = subprocess.run(cmd, capture_output=True, timeout=180)
        assert second.returncode == 2
        assert f"is being swept by process {first.pid}" in second.stderr.decode()
        os.killpg(first.pid, signal.SIGINT)
        _out, err = first.communicate(timeout=120)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
            first.wait()
    assert first.returncode == 130
    assert err.decode().strip().splitlines() == ["slipmj sweep: interrupted"]
    assert not (out / LOCK_NAME).exists()
    assert not list((out / "shards").glob("*.tmp"))
    done = subprocess.run(cmd, capture_output=True, timeout=600)
    assert done.returncode == 0, done.stderr.decode()
    from slipmj.sweep import read_sweep

    points = read_sweep(out, columns=["point"]).column("point").to_pylist()
    assert points == list(range(20000))


@pytest.mark.slow
def test_no_limits_reaches_the_workers(tmp_path):
    """A grid outside the plausible ranges runs with --no-limits: the workers rebuild the
    settings under the same rule (and refuse it without)."""
    grid = tmp_path / "grid.toml"
    grid.write_text(GRID + "[model]\nmass = 0.001\n")
    out = tmp_path / "out"
    assert main(["sweep", "--grid", str(grid), "--out", str(out), "--no-progress",
                 "--workers", "1"]) == 2
    assert not out.exists()
    assert main(["sweep", "--grid", str(grid), "--out", str(out), "--no-progress",
                 "--workers", "1", "--no-limits"]) == 0
    from slipmj.sweep import read_sweep

    assert read_sweep(out).num_rows == 2


def test_an_interrupted_shard_write_leaves_no_temporary_file(tmp_path, monkeypatch):
    """Ctrl-C arriving while the parent writes a shard (a KeyboardInterrupt inside the Parquet
    writer) removes the half-written temporary file and passes the interrupt on."""
    import numpy as np
    import pyarrow.parquet as pq

    from slipmj.sweep.batch import run_batch
    from slipmj.sweep.store import SweepStore

    store = SweepStore(tmp_path, {"model": {}, "run": {"steps": 2}})
    store.shard_dir.mkdir()
    columns = run_batch(np.array([[1.2, 0.8, 82.0, 0.2, 0.15]]), first_point=0, model={},
                        run={"steps": 2})

    def interrupted(table, handle, **kwargs):
        handle.write(b"PAR1 half a shard")
        raise KeyboardInterrupt

    monkeypatch.setattr(pq, "write_table", interrupted)
    with pytest.raises(KeyboardInterrupt):
        store.write_shard(0, columns)
    assert list(store.shard_dir.iterdir()) == []
