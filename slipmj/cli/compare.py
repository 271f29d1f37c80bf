"""``slipmj compare``: the pendulum with and without eq. 5, the fixed angle and retraction on
matched orbits under footfalls, blocks and pushes: COMPARISON.md and comparison/."""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path

from slipmj.cli.common import add_limits_option
from slipmj.params import ParameterError


def add_parser(sub) -> argparse.ArgumentParser:
    from slipmj import comparison as cmp

    p = sub.add_parser(
        "compare", help="eq. 5 against l_p constant (and the fixed angle and retraction) on "
                        "matched orbits under standard perturbations: COMPARISON.md",
        description="Find every rule's 1-step orbits at the same energy and speed (1..6 m/s), "
                    "choose each rule's most robust stable one, measure survival on footfall "
                    "and block terrain with 95 % intervals and the largest pushes on the "
                    "analytic engine, the same seeds in MuJoCo at three heights, and write "
                    "DOC, OUT/comparison.json and OUT/figures.")
    p.add_argument("--speeds", default=",".join(f"{s:g}" for s in cmp.HEADLINE_SPEEDS),
                   metavar="LIST", help="headline speeds measured in full, m/s (default "
                                        "%(default)s)")
    p.add_argument("--matched-speeds", default=",".join(f"{s:g}" for s in cmp.MATCHED_SPEEDS),
                   metavar="LIST", help="speeds of the matched-orbit table, m/s (default 1 to "
                                        "6 by 0.5)")
    p.add_argument("--seeds", type=int, default=cmp.SEEDS,
                   help="terrains per point, analytic engine (default %(default)s)")
    p.add_argument("--mujoco-seeds", type=int, default=cmp.MUJOCO_SEEDS,
                   help="terrains per point in MuJoCo, at three heights per speed (default "
                        "%(default)s; 0: none)")
    p.add_argument("--quick", action="store_true",
                   help="a small configuration (CI): 2 matched speeds, 5 m/s headline, 20 "
                        "analytic and 2 MuJoCo seeds")
    p.add_argument("--out", metavar="DIR", default="comparison",
                   help="comparison.json and figures/ (default %(default)s)")
    p.add_argument("--doc", metavar="FILE.md", default="COMPARISON.md",
                   help="the report (default %(default)s)")
    p.add_argument("--no-mujoco", action="store_true", help="analytic engine only")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on this Dask scheduler (tcp://host:port) instead of locally")
    p.add_argument("--note", default=None,
                   help="one line on what was run, for the report's last section")
    p.add_argument("--report-only", action="store_true",
                   help="no runs: rewrite DOC and the figures from OUT/comparison.json (its "
                        "eq5_vs_frozen section kept)")
    p.add_argument("--force", action="store_true", help="overwrite an existing DOC")
    add_limits_option(p)
    return p


def report_from(numbers, *, figures: Path, doc: Path, machine: str) -> str:
    """DOC's text from ``numbers`` (checked: a comparison.json of another shape or version is
    a ParameterError saying so, never a KeyError from deep in the report)."""
    from slipmj import comparison_report as report

    rel = Path(os.path.relpath(figures.resolve(), doc.resolve().parent))
    try:
        if not isinstance(numbers, dict):
            raise TypeError(f"a JSON {type(numbers).__name__}, not an object")
        return report.comparison_markdown(numbers, figures=rel.as_posix(), machine=machine,
                                          leading=_leading(numbers))
    except (KeyError, TypeError, IndexError, ValueError, AttributeError) as err:
        what = f"no key {err}" if isinstance(err, KeyError) else str(err)
        raise ParameterError(
            f"{str(figures.parent / 'comparison.json')!r} is not a comparison that this "
            f"slipmj compare wrote ({what}); rerun slipmj compare without --report-only") \
            from None


def _speeds(flag: str, text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(s) for s in text.split(",") if s.strip())
    except ValueError:
        raise ParameterError(f"{flag} must be comma-separated speeds (m/s), got {text!r}") \
            from None
    if not values or any(not (0.5 <= v <= 10.0) for v in values):
        raise ParameterError(f"{flag} must be speeds in [0.5, 10] m/s, got {text!r}")
    return values


def _leading(numbers: dict) -> str | None:
    """The eq. 5 against frozen section (slipmj.stability.eq5_section), where both exist."""
    data = numbers.get("eq5_vs_frozen")
    if data is None:
        return None
    try:
        from slipmj.stability.eq5 import eq5_section
    except ImportError:
        return None
    return eq5_section(data)


def run(args: argparse.Namespace) -> int:
    import dataclasses

    from slipmj import comparison as cmp
    from slipmj import comparison_report as report
    from slipmj.outputs import atomic_output, check_output_path

    out = Path(args.out)
    figures = out / "figures"
    old_path = out / "comparison.json"
    doc = Path(args.doc)
    check_output_path(doc, force=args.force)  # before the runs, which take minutes
    if not args.report_only:  # --out is the command's own folder: made now, not after the runs
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise ParameterError(f"--out {out}: cannot make the folder ({err.strerror})") from None
    machine = f"{platform.machine()}, {os.cpu_count()} cores"
    if args.report_only:
        from slipmj.inputs import read_json

        try:
            numbers = read_json(old_path, what="comparison")
        except ParameterError as err:
            raise ParameterError(f"--report-only needs {old_path} from an earlier slipmj "
                                 f"compare: {err}") from None
        report_from(numbers, figures=figures, doc=doc, machine=machine)  # before any write
    else:
        if args.quick:
            size = cmp.QUICK
        else:
            size = cmp.Size(headline_speeds=_speeds("--speeds", args.speeds),
                            matched_speeds=_speeds("--matched-speeds", args.matched_speeds),
                            seeds=args.seeds, mujoco_seeds=args.mujoco_seeds)
        if args.workers is not None and args.workers < 1:
            raise ParameterError(f"--workers must be an integer >= 1, got {args.workers}")
        numbers = cmp.compare(size=size, mujoco=not args.no_mujoco, workers=args.workers,
                              scheduler=args.scheduler,
                              log=lambda m: print(m, file=sys.stderr, flush=True))
        numbers["size"] = dataclasses.asdict(size)
        numbers["run_note"] = args.note
        try:  # keep the eq. 5 against frozen section another command wrote
            previous = json.loads(old_path.read_text())
            if "eq5_vs_frozen" in previous:
                numbers["eq5_vs_frozen"] = previous["eq5_vs_frozen"]
        except (OSError, ValueError):
            pass
    if not args.report_only:  # the numbers first: a failing figure loses nothing
        with atomic_output(old_path, force=True) as tmp:
            Path(tmp).write_text(json.dumps(numbers, indent=1, default=float) + "\n")
    try:
        report.draw_figures(numbers, figures)
    except (KeyError, TypeError, IndexError, ValueError, AttributeError) as err:
        raise ParameterError(f"cannot draw the figures of {old_path}: {err!r}; rerun slipmj "
                             f"compare without --report-only") from None
    text = report_from(numbers, figures=figures, doc=doc, machine=machine)
    with atomic_output(doc, force=args.force) as tmp:
        Path(tmp).write_text(text)
    print(f"wrote {doc}, {old_path}, {figures}/")
    return 0
