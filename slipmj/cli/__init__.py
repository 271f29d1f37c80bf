"""The ``slipmj`` command line: one module per subcommand, each with ``add_parser``.

Exit codes: 0 when the command ran (any simulated outcome counts), 2 for invalid input (the
message on stderr, no traceback), 130 when stopped by Ctrl-C (SIGINT) and 143 by SIGTERM (one
line "interrupted"; outputs written so far are kept: a log stays readable as NAME.partial), 1
for an operating-system error (disk full, say: one line), and what a subcommand documents
otherwise (``validate`` exits 1 when the agreement targets are missed).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import sys

from slipmj.interrupts import (
    exit_code,
    quiet_after_stop,
    stop_dropped,
    stop_error,
    stop_received,
    stop_signals_handled,
)
from slipmj.params import ParameterError, no_limits

# Subcommand modules under slipmj.cli; each defines add_parser(subparsers) and run(args) -> int.
COMMANDS = ("simulate", "sweep", "query", "plot", "figures", "inspect", "recover", "demo",
            "reproduce", "validate", "robustness", "compare", "stability")


# The work-size options of each command, checked against slipmj.params.WORK_SIZES (valid and
# plausible ranges; --no-limits lifts the plausible ones) before the command runs: the one
# place where every command's work is bounded. {command: {argparse dest: WORK_SIZES key}}.
WORK_OPTIONS: dict[str, dict[str, str]] = {
    "sweep": {"workers": "workers", "batch": "batch"},
    "reproduce": {"workers": "workers"},
    "compare": {"workers": "workers"},
    "robustness": {"seeds": "seeds", "settle": "settle", "recover": "recover",
                   "orbit_steps": "orbit_steps", "tol": "tol", "max_height": "max_height"},
    "stability": {"n": "period", "settle": "settle"},
    "validate": {"period": "period", "compare_steps": "compare_steps"},
    "simulate": {"fps": "fps", "slowmo": "slowmo", "video_duration": "video_duration"},
}


def check_work_options(args: argparse.Namespace) -> None:
    """ParameterError for a work-size option of ``args.command`` outside its range."""
    from slipmj.params import check_work_size

    for dest, key in WORK_OPTIONS.get(args.command, {}).items():
        value = getattr(args, dest, None)
        if value is not None:
            check_work_size(key, value, flag="--" + dest.replace("_", "-"))


class UsageError(Exception):
    """A bad command line or file argument, reported as a message with exit code 2."""


def build_parser() -> argparse.ArgumentParser:
    from slipmj import __version__

    parser = argparse.ArgumentParser(
        prog="slipmj", description="Spring-mass running with pendulum swing legs.")
    parser.add_argument("--version", action="version", version=f"slipmj {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        module = importlib.import_module(f"slipmj.cli.{name}")
        module.add_parser(sub).set_defaults(_run=module.run)
    return parser


def load_rules(argv: list[str]) -> None:
    """Register the rules of installed packages (entry points ``slipmj.strategies``) and of
    every ``--strategy-file`` before the parser is built: their names and flags are in it."""
    from slipmj.strategies import load_entry_points, load_file

    load_entry_points()
    for i, arg in enumerate(argv):
        if arg == "--":
            break
        if arg == "--strategy-file" and i + 1 < len(argv):
            load_file(argv[i + 1])
        elif arg.startswith("--strategy-file="):
            load_file(arg.split("=", 1)[1])


def main(argv: list[str] | None = None) -> int:
    # SIGTERM (kill, a batch system's time limit) stops a run the way Ctrl-C does.
    with stop_signals_handled():
        code = _main(argv)
    quiet_after_stop()
    return code


def _main(argv: list[str] | None) -> int:
    command = "slipmj"
    try:
        try:
            load_rules(sys.argv[1:] if argv is None else argv)
            parser = build_parser()
            args = parser.parse_args(argv)
            command = f"slipmj {args.command}"
            limits = no_limits() if getattr(args, "no_limits", False) \
                else contextlib.nullcontext()
            with limits:
                check_work_options(args)
                code = int(args._run(args) or 0)
            if stop_dropped() is not None:  # came at the very end, and Python dropped it
                raise stop_error(stop_dropped())
            return code
        except Exception as err:
            # a library that an interrupt stopped half-way (an import, a compiler) can fail
            # in its own way afterwards: the run was interrupted all the same
            if stop_received() is not None:
                raise stop_error(stop_received()) from err
            raise
    except (ParameterError, UsageError) as err:
        print(f"{command}: error: {err}", file=sys.stderr)
        return 2
    except ArithmeticError as err:  # only reachable far outside the plausible ranges
        print(f"{command}: error: the run failed in its arithmetic ({type(err).__name__}: "
              f"{err}); the parameters are too far outside their plausible ranges "
              f"(--no-limits) to be computed", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        print(f"{command}: interrupted", file=sys.stderr)
        return exit_code(err)
    except MemoryError:
        print(f"{command}: error: out of memory; the run needs more memory than this machine "
              f"gives it (use fewer steps, points or samples)", file=sys.stderr)
        return 1
    except OSError as err:  # the system refused (disk full, permissions): say so, no traceback
        where = f": {err.filename!r}" if err.filename else ""
        print(f"{command}: error: {err.strerror or err}{where}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
