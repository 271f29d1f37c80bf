"""Shared fixtures: the paper's reference gait and its analytic run; one small demo run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from slipmj import GaitInit, simulate

# A shell without job control starts background jobs (`pytest ... &`) with SIGINT ignored, and
# Python and every child then keep ignoring it: the Ctrl-C tests would test nothing. They run as
# from a terminal.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

REFERENCE_GAIT = dict(speed=1.2, vy0=0.8, attack_deg=82.0, phi0=0.2, lp0=0.15)


@pytest.fixture(scope="session")
def reference_init() -> GaitInit:
    return GaitInit(**REFERENCE_GAIT)


@pytest.fixture(scope="session")
def reference_run(reference_init):
    """The 1-step gait, 100 steps, sampled every ms (shared by several tests)."""
    return simulate(reference_init, sample_dt=1e-3)


# 3,600 running gaits (~1 ms a point): sweeps long enough to kill or interrupt mid-way
KILL_GRID = """\
speed = {start = 1.0, stop = 1.4, num = 15}
vy0 = {start = 0.7, stop = 0.9, num = 10}
attack_deg = {start = 80.0, stop = 84.0, num = 4}
phi0 = [0.15, 0.2, 0.25]
lp0 = {start = 0.13, stop = 0.17, num = 2}
"""

def wait_for_shards(proc: subprocess.Popen, out: Path, count: int, *,
                    timeout: float = 120.0, poll: float = 0.02) -> None:
    """Wait until the sweep ``proc`` writing into ``out`` has written ``count`` shards, or it
    ended, or ``timeout`` s passed (the caller asserts which)."""
    shards = Path(out) / "shards"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if shards.is_dir() and len(list(shards.glob("*.parquet"))) >= count:
            return
        time.sleep(poll)


# One small `slipmj demo` (3 steps, 160x120 video, the first second filmed) serves every test
# of its files: test_demo.py (contents) and test_file_readers.py (readers slipmj did not write).
DEMO_FPS = 30
DEMO_STEPS = 3
DEMO_VIDEO_SECONDS = 1.0  # of the ~1.3 s run: tests --video-duration


def slipmj_cli(*args, env=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "slipmj", *args], capture_output=True,
                          text=True, timeout=timeout, env={**os.environ, **(env or {})})


@pytest.fixture(scope="session")
def demo_run(tmp_path_factory):
    """(output folder, stdout) of a small demo; skips, saying so, without an OpenGL context."""
    probe = subprocess.run(
        [sys.executable, "-c", "from slipmj.video import import_mujoco\nm = import_mujoco()\n"
         "m.Renderer(m.MjModel.from_xml_string('<mujoco/>'), 16, 16).render()"],
        capture_output=True, text=True, timeout=120, env={**os.environ, "MUJOCO_GL": "egl"})
    if probe.returncode != 0:
        pytest.skip("no OpenGL context can be made with MUJOCO_GL=egl here: "
                    + probe.stderr.strip().splitlines()[-1])
    out = tmp_path_factory.mktemp("demo") / "out"  # does not exist yet: demo creates it
    done = slipmj_cli("demo", "--out", str(out), "--steps", str(DEMO_STEPS), "--size",
                      "160x120", "--fps", str(DEMO_FPS), "--video-duration",
                      str(DEMO_VIDEO_SECONDS), env={"MUJOCO_GL": "egl"})
    assert done.returncode == 0, done.stderr
    return out, done.stdout


# pytest-xdist (`-n auto --dist loadgroup`, pyproject.toml) runs tests on several workers. A
# module-scoped or session-scoped fixture (a sweep, a demo run, a compiled rule) is built once
# per worker that needs it: the tests sharing one are kept on one worker, each other test goes
# wherever a worker is free.
CHEAP_SHARED = {"reference_init", "reference_run"}  # built in milliseconds once compiled


def pytest_collection_modifyitems(config, items):
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        if info is None:
            continue
        # ours only: pytest's and plugins' own fixtures (tmp_path_factory, ...) have no baseid
        shared = sorted(name for name, defs in info.name2fixturedefs.items()
                        if defs[-1].baseid and name not in CHEAP_SHARED
                        and defs[-1].scope in ("module", "session"))
        session = [n for n in shared if info.name2fixturedefs[n][-1].scope == "session"]
        if session:
            item.add_marker(pytest.mark.xdist_group(session[0]))
        elif shared:
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))
