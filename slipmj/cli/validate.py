"""``slipmj validate``: both engines on the validation gaits; exit 0 if the targets hold, 1 if
not (2 for invalid input, as every subcommand)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from slipmj.cli import UsageError
from slipmj.cli.common import add_gait_options, settings_from_args

FORMATS = (".json", ".csv")


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "validate", help="compare the MuJoCo embodiment with the analytic engine",
        description="Run both engines on the paper's 1-step gait and four other gaits from the "
        "paper's range (periodic and not) and print, per step, the differences in apex height, "
        "apex speed, stance and flight durations and touchdown leg angle, and the MuJoCo run's "
        "energy drift. Exit code 0 if every target holds, 1 if one does not.")
    add_gait_options(p, gait=False)
    p.add_argument("--out", metavar="FILE",
                   help="also write the report: FILE.json (everything) or FILE.csv (per-step "
                   "table)")
    p.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    p.add_argument("--gait", action="append", metavar="NAME",
                   help="run only this validation gait (repeatable); default all")
    p.add_argument("--quiet", action="store_true", help="print only the verdict line")
    return p


def run(args: argparse.Namespace) -> int:
    from slipmj.outputs import check_output_path, write_text
    from slipmj.validation import DEFAULT_GAITS, Targets, validate

    _, params, settings = settings_from_args(args, gait=False)
    out = None
    if args.out:
        out = Path(args.out)
        if out.suffix.lower() not in FORMATS:
            raise UsageError(f"--out must end in {' or '.join(FORMATS)}, got {args.out!r}")
        check_output_path(out, force=args.force)  # refuse before the minute-long runs
    gaits = DEFAULT_GAITS
    if args.gait:
        names = [g.name for g in DEFAULT_GAITS]
        unknown = [n for n in args.gait if n not in names]
        if unknown:
            raise UsageError(f"unknown gait(s) {', '.join(unknown)}; valid: {', '.join(names)}")
        gaits = tuple(g for g in DEFAULT_GAITS if g.name in args.gait)

    def progress(name: str) -> None:
        if not args.quiet:
            print(f"running {name} on both engines ...", file=sys.stderr, flush=True)

    targets = Targets()
    if getattr(args, "run__steps", None) is not None:  # --steps sets the runs' K
        targets = dataclasses.replace(targets, run_steps=settings.steps)
    report = validate(gaits, params=params, settings=settings, targets=targets,
                      progress=progress)
    text = report.table()
    print(text if not args.quiet else text.splitlines()[-1])
    if out is not None:
        body = report.to_json() if out.suffix.lower() == ".json" else report.to_csv()
        write_text(out, body, force=args.force)
        if not args.quiet:
            print(f"wrote {out}")
    return 0 if report.ok else 1
