"""Ctrl-C and SIGTERM stop `slipmj simulate`: exit 130/143, one line, the log kept; and the
signal is never acted on where an exception would corrupt state, nor lost."""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from slipmj.interrupts import (
    Terminated,
    children_ignore_ctrl_c,
    exit_code,
    signals_held,
    stop_signals_handled,
)

GAIT = ["--speed", "1.2", "--vy0", "0.8", "--attack", "82", "--phi0", "0.2", "--lp0", "0.15"]


def test_sigterm_becomes_terminated_with_exit_code_143():
    previous = signal.getsignal(signal.SIGTERM)
    with stop_signals_handled(), pytest.raises(Terminated) as err:
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(1.0)  # the handler runs here
    assert exit_code(err.value) == 143
    assert isinstance(err.value, KeyboardInterrupt)  # every Ctrl-C cleanup applies
    assert signal.getsignal(signal.SIGTERM) is previous
    assert exit_code(KeyboardInterrupt()) == 130


def _wait_for_handler() -> None:
    for _ in range(100):  # Python bytecode: the handler runs between two of these
        time.sleep(0.01)


def test_a_signal_in_a_hold_is_raised_when_the_hold_ends():
    reached = False
    with stop_signals_handled(), pytest.raises(Terminated):
        with signals_held():
            os.kill(os.getpid(), signal.SIGTERM)
            _wait_for_handler()
            reached = True
    assert reached


def test_a_hold_without_the_command_lines_handler_blocks_ctrl_c():
    # slipmj as a library: Python's own handler raises KeyboardInterrupt when the hold ends
    # (a signal to this thread: one the kernel gives another thread only the CLI's holds)
    reached = False
    with pytest.raises(KeyboardInterrupt):
        with signals_held():
            signal.raise_signal(signal.SIGINT)
            _wait_for_handler()
            reached = True
    assert reached


def test_a_signal_that_another_thread_takes_is_still_held():
    # The kernel gives a process's signal to any thread not blocking it (a BLAS thread, say);
    # the hold's mask is the main thread's only, so the handler itself must hold it back.
    ready, go = threading.Event(), threading.Event()
    thread = threading.Thread(target=lambda: (ready.set(), go.wait(10)))
    thread.start()
    ready.wait(10)
    reached = False
    try:
        with stop_signals_handled(), pytest.raises(KeyboardInterrupt):
            with signals_held():
                signal.pthread_kill(thread.ident, signal.SIGINT)
                _wait_for_handler()
                reached = True
    finally:
        go.set()
        thread.join()
    assert reached


def test_a_signal_during_compilation_acts_at_once_even_in_a_hold():
    from numba.core.compiler_lock import global_compiler_lock

    reached = False
    with stop_signals_handled(), pytest.raises(Terminated):
        with signals_held(), global_compiler_lock:  # numba compiling a compiled call's code
            os.kill(os.getpid(), signal.SIGTERM)
            _wait_for_handler()
            reached = True
    assert not reached and not global_compiler_lock.is_locked()
    # and the hold is whole again after the compilation
    with stop_signals_handled(), pytest.raises(Terminated):
        with signals_held():
            with global_compiler_lock:
                pass
            os.kill(os.getpid(), signal.SIGTERM)
            _wait_for_handler()
            reached = True
    assert reached


def test_a_stop_dropped_by_a_c_callback_is_raised_again():
    def callback() -> None:
        raise Terminated(signal.SIGTERM)  # as a handler run inside the callback would

    from_c = ctypes.CFUNCTYPE(None)(callback)
    with stop_signals_handled(), pytest.raises(Terminated):
        from_c()  # ctypes prints and drops an exception raised in its callback
        _wait_for_handler()


def test_a_process_started_in_the_block_ignores_ctrl_c_from_its_start():
    shows = "import signal; print(signal.getsignal(signal.SIGINT) is signal.SIG_IGN)"
    with stop_signals_handled():
        with children_ignore_ctrl_c():
            child = subprocess.run([sys.executable, "-c", shows], capture_output=True,
                                   text=True, timeout=60)  # exec'd: its mask starts cleared
        after = subprocess.run([sys.executable, "-c", shows], capture_output=True, text=True,
                               timeout=60)
    assert child.stdout.strip() == "True"
    assert after.stdout.strip() == "False"


def test_a_dropped_stop_raised_by_another_path_is_not_raised_twice():
    from slipmj.interrupts import stop_error, stop_received

    def callback() -> None:
        raise Terminated(signal.SIGTERM)

    from_c = ctypes.CFUNCTYPE(None)(callback)
    with stop_signals_handled():
        with pytest.raises(Terminated):
            from_c()
            raise stop_error(stop_received() or signal.SIGTERM)  # (the command line's path)
        _wait_for_handler()  # the pending raise-again must not come now


def test_a_command_whose_stop_was_dropped_ends_interrupted(monkeypatch, capsys):
    from slipmj import cli

    def callback() -> None:
        raise Terminated(signal.SIGTERM)

    from_c = ctypes.CFUNCTYPE(None)(callback)
    monkeypatch.setattr(cli, "check_work_options", lambda _args: from_c())
    assert cli.main(["simulate", *GAIT, "--steps", "2"]) == 143
    assert capsys.readouterr().err.strip() == "slipmj simulate: interrupted"


def test_a_library_error_after_a_signal_is_reported_as_the_interrupt(monkeypatch, capsys):
    from slipmj import cli

    def stopped_half_way(_args) -> None:
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            _wait_for_handler()
        except Terminated:  # a library that swallowed it, then fails in its own way
            pass
        raise ImportError("initialization failed")

    monkeypatch.setattr(cli, "check_work_options", stopped_half_way)
    assert cli.main(["simulate", *GAIT, "--steps", "2"]) == 143
    assert capsys.readouterr().err.strip() == "slipmj simulate: interrupted"


def test_a_signal_the_process_ignores_stays_ignored():
    previous = signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        with stop_signals_handled():
            assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN
            os.kill(os.getpid(), signal.SIGTERM)
            _wait_for_handler()
    finally:
        signal.signal(signal.SIGTERM, previous)


def _start(tmp_path, *extra):
    log = tmp_path / "run.mcap"
    # 1e6 steps take far longer than the test waits; samples every 10 s keep the log small
    proc = subprocess.Popen(
        [sys.executable, "-m", "slipmj", "simulate", *GAIT, "--steps", "1000000",
         "--log-dt", "10", "--log", str(log), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)
    partial = tmp_path / "run.mcap.partial"
    deadline = time.monotonic() + 120
    # the log's metadata is flushed just before the run starts
    while not (partial.exists() and partial.stat().st_size > 100) and proc.poll() is None \
            and time.monotonic() < deadline:
        time.sleep(0.05)
    assert partial.exists(), proc.communicate()
    time.sleep(0.3)  # inside the compiled engine now
    return proc, log, partial


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_stops_an_analytic_run_with_one_line_and_a_readable_partial_log(
        tmp_path, signum, code):
    from slipmj.recording import read_log

    proc, log, partial = _start(tmp_path)
    assert proc.poll() is None, "the run ended before the signal"
    sent = time.monotonic()
    proc.send_signal(signum)
    _out, err = proc.communicate(timeout=60)
    waited = time.monotonic() - sent
    assert proc.returncode == code, err.decode()
    assert err.decode().strip().splitlines() == ["slipmj simulate: interrupted"]
    assert waited < 30  # bounded (a chunk of the engine is ~10 ms; the margin is for load)
    assert not log.exists()
    contents = read_log(partial)  # the killed run's log: its metadata is there
    assert "slipmj.run" in contents.metadata
    assert not list(tmp_path.glob("MUJOCO_LOG.TXT"))
