"""Stopping by signal: SIGTERM raised like Ctrl-C, and the shell's exit codes.

The command line installs :func:`raise_terminated` for SIGTERM, so ``kill`` (or a batch
system's time limit) raises :class:`Terminated`, a KeyboardInterrupt: every cleanup that handles
Ctrl-C (a log kept as ``NAME.partial``, a sweep's tasks cancelled) handles it too, and the
command exits 128 + the signal number (130 for SIGINT, 143 for SIGTERM) with one line.

Inside compiled code neither signal can act at once; the analytic engine holds them back for
each short compiled call (:mod:`slipmj.analytic`), because a KeyboardInterrupt raised while
numba converts a result back to Python objects makes the process crash (exit -11).
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from typing import TypeVar

T = TypeVar("T")


class Terminated(KeyboardInterrupt):
    """The process was asked to stop by a signal other than SIGINT (SIGTERM)."""

    def __init__(self, signum: int = signal.SIGTERM) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def raise_terminated(signum: int, _frame) -> None:
    """A signal handler that raises :class:`Terminated` (installed for SIGTERM by the CLI)."""
    raise Terminated(signum)


def exit_code(err: KeyboardInterrupt) -> int:
    """The shell's exit code for a run stopped by ``err``: 128 + the signal number."""
    return 128 + int(getattr(err, "signum", signal.SIGINT))


# ---- layers that start processes or block in other threads ---------------------------------
#
# Ctrl-C and SIGTERM act in the main thread only. Work that blocks for long inside a library
# (starting a Dask cluster, a network handshake) runs in a helper thread by
# :func:`run_interruptibly`, so the main thread stays free to act on a signal at once; worker
# processes ignore SIGINT (a Ctrl-C in a terminal reaches the whole process group; only the
# parent should act on it, and it stops them).

_STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}


class _Outcome:
    def __init__(self) -> None:
        self.done = threading.Event()
        self.value: object = None
        self.has_value = False
        self.error: BaseException | None = None
        self.abandoned = False
        self.lock = threading.Lock()


def run_interruptibly(fn: Callable[[], T], *, timeout: float | None = None,
                      on_abandon: Callable[[T], object] | None = None,
                      timeout_error: Callable[[], BaseException] | None = None) -> T:
    """``fn()`` run in a helper thread (with SIGINT and SIGTERM blocked there, so the threads
    and processes it starts inherit that), while this thread waits and acts on a signal at
    once: KeyboardInterrupt/Terminated is raised here at once, and whatever ``fn`` still
    returns later is handed to ``on_abandon`` (to close it). Past ``timeout`` seconds,
    ``timeout_error()`` is raised (the same abandoning). ``fn``'s own exception is re-raised.
    """
    outcome = _Outcome()

    def target() -> None:
        try:
            value = fn()
        except BaseException as err:  # handed to the waiting thread
            outcome.error = err
            outcome.done.set()
            return
        with outcome.lock:
            outcome.value, outcome.has_value = value, True
            abandoned = outcome.abandoned
        outcome.done.set()
        if abandoned and on_abandon is not None:
            with contextlib.suppress(Exception):
                on_abandon(value)

    def blocked_target() -> None:
        signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)
        target()

    thread = threading.Thread(target=blocked_target, daemon=True, name="slipmj-start")
    thread.start()
    deadline = None if timeout is None else time.monotonic() + timeout
    try:
        while not outcome.done.wait(0.05):
            if deadline is not None and time.monotonic() > deadline:
                raise (timeout_error() if timeout_error else TimeoutError(
                    f"no answer within {timeout:g} s"))
    except BaseException:
        with outcome.lock:
            outcome.abandoned = True
            made, value = outcome.has_value, outcome.value
        if made and on_abandon is not None:
            with contextlib.suppress(Exception):
                on_abandon(value)
        raise
    thread.join()
    if outcome.error is not None:
        raise outcome.error
    return outcome.value  # type: ignore[return-value]


def init_worker() -> None:
    """Initializer of worker processes: Ctrl-C is the parent's to act on (it stops them),
    SIGTERM ends a worker at once; and on Linux a worker dies with its parent, so a parent
    killed by SIGKILL leaves no worker running on."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # a forked worker inherits the command's SIGTERM handler; terminate() must end it
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        # (the signal comes when the thread that started the worker ends: process_pool's
        # callers submit from the main thread)
        with contextlib.suppress(Exception):  # prctl(PR_SET_PDEATHSIG, SIGKILL)
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)
        parent = multiprocessing.parent_process()
        if parent is not None and parent.pid != os.getppid():
            os._exit(1)  # the parent died before the line above: nobody to work for


def pool_context() -> multiprocessing.context.BaseContext:
    """Fork where it is safe (Linux, and this process runs one thread): the workers then start
    at once with everything already imported and compiled here; else spawn (macOS's system
    libraries do not survive a fork)."""
    if sys.platform.startswith("linux") and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


@contextlib.contextmanager
def process_pool(workers: int, *, context: multiprocessing.context.BaseContext | None = None
                 ) -> Iterator[ProcessPoolExecutor]:
    """A ProcessPoolExecutor whose workers ignore SIGINT and are terminated at once when the
    block is left by an exception (Ctrl-C, SIGTERM), instead of being waited for until their
    jobs end (minutes for MuJoCo jobs). context: the start method (default Python's)."""
    pool = ProcessPoolExecutor(max_workers=workers, initializer=init_worker,
                               mp_context=context)
    try:
        yield pool
    except BaseException:
        # the executor has no public way to stop running jobs: terminate its processes
        processes = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            with contextlib.suppress(Exception):
                process.terminate()
        deadline = time.monotonic() + 1.0
        for process in processes:
            with contextlib.suppress(Exception):
                process.join(timeout=max(0.0, deadline - time.monotonic()))
        # a worker still starting up (or stopped under heavy load) when SIGTERM came: SIGKILL
        for process in processes:
            with contextlib.suppress(Exception):
                if process.is_alive():
                    process.kill()
                    process.join(timeout=1.0)
        raise
    pool.shutdown(wait=True)
