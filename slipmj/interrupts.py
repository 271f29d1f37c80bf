"""Stopping by signal: SIGINT and SIGTERM raised as exceptions at safe points, and the shell's
exit codes.

The command line handles both signals with :func:`stop_signals_handled`: Ctrl-C raises
KeyboardInterrupt and ``kill`` (or a batch system's time limit) :class:`Terminated`, a
KeyboardInterrupt too, so every cleanup that handles Ctrl-C (a log kept as ``NAME.partial``, a
sweep's tasks cancelled) handles both, and the command exits 128 + the signal number (130 for
SIGINT, 143 for SIGTERM) with one line.

A compiled call must not be interrupted by an exception (numba returns a result with an
exception set, or crashes): there the signal is held back (:class:`signals_held`) and raised
when the call returns. Numba's compilation is interruptible (it takes seconds), even inside a
hold; a library left half done by an interrupt (numba's code generator, an import) may fail
in its own way afterwards, and the command line reports that as the interrupt. An exception
raised inside a C library's callback is printed and dropped by Python; it is raised again at
the next chance instead of the run going on.
"""

from __future__ import annotations

import _thread
import contextlib
import ctypes
import functools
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


_STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}


class Terminated(KeyboardInterrupt):
    """The process was asked to stop by a signal other than SIGINT (SIGTERM)."""

    def __init__(self, signum: int = signal.SIGTERM) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def stop_error(signum: int) -> KeyboardInterrupt:
    """The exception a stop signal raises: KeyboardInterrupt for SIGINT, else Terminated. To
    be raised: a stop held or dropped before (:func:`stop_dropped`) counts as raised now."""
    _Hold.dropped = _Hold.held = None
    return KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)


def exit_code(err: KeyboardInterrupt) -> int:
    """The shell's exit code for a run stopped by ``err``: 128 + the signal number."""
    return 128 + int(getattr(err, "signum", signal.SIGINT))


class _Compiling(threading.local):
    depth = 0  # this thread's nested acquisitions of numba's compiler lock


class _Hold:
    """The main thread's state of held-back stop signals."""

    depth = 0  # nested holds open
    held: int | None = None  # a stop signal that came during a hold
    received: int | None = None  # the first stop signal since stop_signals_handled began
    active = False  # stop_signals_handled in force
    compiling = _Compiling()
    dropped: int | None = None  # a stop that Python dropped, not raised again yet
    again: list[threading.Timer] = []  # noqa: RUF012  (the timers raising it again)
    again_due = False  # the handler's next call is a timer's, not a signal


def on_stop_signal(signum: int, _frame) -> None:
    """The handler of SIGINT and SIGTERM: raises :func:`stop_error`, or during a hold notes the
    signal for the hold's end to raise."""
    if _Hold.again_due:
        _Hold.again_due = False
        if _Hold.dropped is None:  # raised meanwhile by other means
            return
    _Hold.received = _Hold.received or signum
    if not _held(signum):
        raise stop_error(signum)


def _held(signum: int) -> bool:
    """Note ``signum`` for the open hold's end to raise, if a hold is open and numba is not
    compiling (a compilation stays interruptible); whether it was noted."""
    if _Hold.depth and not _Hold.compiling.depth:
        _Hold.held = _Hold.held or signum
        return True
    return False


def stop_received() -> int | None:
    """The stop signal that came while :func:`stop_signals_handled` was in force, if any."""
    return _Hold.received


def quiet_after_stop() -> None:
    """For a process about to exit after a stop: errors that the garbage collector meets in
    what a library left half done (numba's code generator) are not printed."""
    if _Hold.received is not None:
        sys.unraisablehook = lambda _unraisable: None


def stop_dropped() -> int | None:
    """A stop signal whose exception Python dropped and that was not raised since, if any."""
    return _Hold.dropped


class signals_held:
    """Hold SIGINT and SIGTERM back for a block of code that must not be interrupted by an
    exception (main thread only) and raise them when it ends; numba's compilation inside the
    block stays interruptible (:func:`stop_signals_handled`). Blocks held are short (a compiled
    chunk), so a signal waits milliseconds.

    The signals are blocked in this thread: no system call of a C library here is cut short
    by one (Python's handlers do not restart them), Python's own Ctrl-C handler waits too
    (slipmj used as a library), and a process started in the block inherits the mask (it
    ignores Ctrl-C before it could print a traceback of its own, if it unblocks them only
    once it ignores it). The kernel may give a signal to another thread instead; then the
    handler of :func:`stop_signals_handled` holds it (Python's own does not)."""

    __slots__ = ("main", "old")

    # The order below matters: the handler may run between any two calls, and must not raise
    # while this block has the mask blocked (it would stay blocked), so the depth counts the
    # hold before the mask is blocked and after it is restored.
    def __enter__(self) -> None:
        self.old = None
        self.main = threading.current_thread() is threading.main_thread()
        if self.main:
            _Hold.depth += 1
            self.old = signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)

    def __exit__(self, exc_type, _exc, _tb) -> None:
        if not self.main:
            return
        try:  # (a signal blocked meanwhile runs the handler now: held, or Python's raises)
            signal.pthread_sigmask(signal.SIG_SETMASK, self.old)
        finally:
            _Hold.depth -= 1
        if _Hold.depth:
            return
        held, _Hold.held = _Hold.held, None
        # (a block already left by Ctrl-C raises no second one)
        if held is not None and (exc_type is None or not issubclass(exc_type, KeyboardInterrupt)):
            raise stop_error(held)


@contextlib.contextmanager
def children_ignore_ctrl_c() -> Iterator[None]:
    """A :class:`signals_held` block in which SIGINT is ignored, so that a process started in
    it, forked or exec'd (an exec'd one's signal mask starts cleared: a hold does not reach
    it), ignores Ctrl-C from its first instruction: a terminal's Ctrl-C reaches the whole
    process group, and a child still starting up would print a KeyboardInterrupt traceback of
    its own. The cost: a Ctrl-C that the kernel hands to another thread of this process during
    the block is lost, so keep it to starting a process (milliseconds). Main thread only;
    elsewhere a plain hold."""
    with signals_held():
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, previous)


def _compile_listener():
    from numba.core import event

    class CompileInterruptible(event.Listener):
        """Counts the acquisitions of numba's compiler lock (compiling, or loading a compiled
        function from its on-disk cache): a hold does not cover them, since a first
        compilation takes many seconds, too long for Ctrl-C to wait, and an interrupt there
        costs only that compilation (the command line reports a failure that follows one as
        the interrupt). (Counted first thing: the handler may run at any call.)"""

        def on_start(self, _event) -> None:
            _Hold.compiling.depth += 1

        def on_end(self, _event) -> None:
            _Hold.compiling.depth -= 1

    return event, CompileInterruptible()


def _raise_again_later(previous: Callable, unraisable) -> None:
    """sys.unraisablehook: a stop exception that Python dropped (raised inside a C library's
    callback) is raised again at the next chance; anything else is printed as before, unless
    it follows a stop."""
    err = unraisable.exc_value
    if not isinstance(err, KeyboardInterrupt):
        if _Hold.received is None:  # (after a stop: what a library left half done, unread)
            previous(unraisable)
        return
    signum = int(getattr(err, "signum", signal.SIGINT))
    if _held(signum):
        return
    _Hold.dropped = signum
    # Not from here: the handler would run at once, inside this hook, and be dropped again. A
    # moment later the callback has returned (were the main thread in the next one, this
    # hook comes again).
    again = threading.Timer(0.01, _raise_dropped, (signum,))
    again.daemon = True
    _Hold.again.append(again)
    again.start()


def _raise_dropped(signum: int) -> None:
    if _Hold.active and _Hold.dropped == signum:
        _Hold.again_due = True
        _thread.interrupt_main(signum)  # on_stop_signal runs in the main thread


def _handle_pending() -> None:
    """(A Python call: the main thread runs the handlers of signals that came meanwhile.)"""


@contextlib.contextmanager
def stop_signals_handled() -> Iterator[None]:
    """SIGINT and SIGTERM raise KeyboardInterrupt and :class:`Terminated` in this block, held
    back during compiled calls (not numba's compilation), never dropped by a callback. A signal
    this process was started ignoring (``nohup``, a shell's background job) stays ignored.
    Main thread only; elsewhere (a signal handler cannot be set) the block runs as it is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    handlers = {}
    for signum in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(signum) is not signal.SIG_IGN:
            handlers[signum] = signal.signal(signum, on_stop_signal)
    hook = sys.unraisablehook
    sys.unraisablehook = functools.partial(_raise_again_later, hook)
    event, listener = _compile_listener()
    event.register("numba:compiler_lock", listener)
    _Hold.received, _Hold.dropped, _Hold.active = None, None, True
    try:
        yield
    finally:
        _Hold.active = False
        for again in _Hold.again:  # no stop raised again once the handlers are put back
            again.cancel()
            again.join()
        _Hold.again.clear()
        with contextlib.suppress(KeyboardInterrupt):  # the command has its exit code already
            _handle_pending()
        _Hold.dropped, _Hold.again_due = None, False
        event.unregister("numba:compiler_lock", listener)
        sys.unraisablehook = hook
        for signum, previous in handlers.items():
            signal.signal(signum, previous)


# ---- layers that start processes or block in other threads ---------------------------------
#
# Ctrl-C and SIGTERM act in the main thread only. Work that blocks for long inside a library
# (starting a Dask cluster, a network handshake) runs in a helper thread by
# :func:`run_interruptibly`, so the main thread stays free to act on a signal at once; worker
# processes ignore SIGINT (a Ctrl-C in a terminal reaches the whole process group; only the
# parent should act on it, and it stops them).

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
    # a forked worker inherits the command's SIGTERM handler and hooks; terminate() must end it
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)
    _Hold.depth, _Hold.held, _Hold.active = 0, None, False
    sys.unraisablehook = sys.__unraisablehook__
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
