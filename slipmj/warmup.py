"""Compile the analytic engine in a process of its own while this one does other work.

The first run after an install or an edit compiles the analytic engine with numba: about a
minute of one core, single-threaded. A command that needs it only later (``slipmj demo``: the
MuJoCo run and its video first, the analytic reference after) starts :class:`BackgroundCompile`
first: a child process runs a short analytic gait, which writes numba's on-disk cache, while
this process works on the other core; :meth:`BackgroundCompile.wait` before the analytic run
then finds the engine compiled and loads it (milliseconds). With the cache current the child
only loads it and ends within a couple of seconds.

The child ignores Ctrl-C (this process handles it) and is a daemon: it ends with this process
(on Linux even when this one is killed by SIGKILL, as a sweep's workers do).
If it fails, nothing is lost: this process compiles on its own when it gets there.
"""

from __future__ import annotations

import multiprocessing

from slipmj.interrupts import children_ignore_ctrl_c, init_worker


def _compile_analytic() -> None:
    # as a pool's worker (started ignoring Ctrl-C, which is not its own to print): it goes on
    # ignoring it, ends on SIGTERM and dies with its parent
    init_worker()
    from slipmj.api import simulate
    from slipmj.params import GaitInit, RunSettings

    simulate(GaitInit(speed=1.2, vy0=0.8, attack_deg=82.0, phi0=0.2, lp0=0.15),
             settings=RunSettings(steps=2), sample_dt=1e-3)


class BackgroundCompile:
    """``with BackgroundCompile() as warm: ...; warm.wait()`` (see the module doc)."""

    def __init__(self) -> None:
        # spawn: a fresh interpreter (a fork would copy this process's threads and locks)
        self._process = multiprocessing.get_context("spawn").Process(
            target=_compile_analytic, name="slipmj-compile", daemon=True)

    def __enter__(self) -> BackgroundCompile:
        with children_ignore_ctrl_c():
            self._process.start()
        return self

    def wait(self, timeout: float | None = 600.0) -> bool:
        """Wait for the child; True if it compiled (False: this process compiles itself)."""
        self._process.join(timeout)
        return self._process.exitcode == 0

    def __exit__(self, *exc) -> None:
        if self._process.is_alive():
            self._process.terminate()
            self._process.join(1.0)
