"""``slipmj sweep``: the paper's 5-D search over a grid file, on all cores or a Dask cluster."""

from __future__ import annotations

import argparse

from slipmj.cli import UsageError
from slipmj.cli.common import add_limits_option


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "sweep", help="run a grid of start states and classify every gait (Parquet results)",
        description="Run every point of GRID.toml for K steps on the analytic engine and write "
        "one Parquet row per point to DIR/shards. Parallel on all local cores by default "
        "(one worker process per core); --scheduler uses an existing Dask cluster. "
        "Rerunning the same command continues an interrupted sweep; a different grid or "
        "settings in the same DIR is refused.")
    p.add_argument("--grid", required=True, metavar="GRID.toml",
                   help="grid file: speed, vy0, attack_deg, phi0, lp0 as lists, "
                   "{start, stop, num} or {low, high} with [sample]; optional [model], [run]")
    p.add_argument("--out", required=True, metavar="DIR", help="sweep directory")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="existing Dask scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local worker processes (default: all cores)")
    p.add_argument("--batch", type=int, metavar="POINTS",
                   help="grid points per task (default: up to 5000; a resumed sweep keeps its own)")
    p.add_argument("--engine", choices=("analytic", "mujoco"), default="analytic",
                   help="analytic (default, fast) or mujoco (slow: small sweeps only)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_limits_option(p)
    return p


def run(args: argparse.Namespace) -> int:
    from slipmj.sweep import run_sweep

    grid, grid_text = read_grid(args.grid)
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    report = run_sweep(grid, args.out, scheduler=args.scheduler, workers=args.workers,
                       batch=args.batch, engine=args.engine, grid_text=grid_text,
                       progress=not args.no_progress)
    print(report_text(report))
    return 0


def read_grid(path: str):
    """The grid file read once (a FIFO or device is refused, see slipmj.inputs) and parsed:
    (Grid, its text for the sweep's record)."""
    from slipmj.inputs import parse_toml, read_text
    from slipmj.sweep import parse_grid

    text = read_text(path, what="grid file")
    return parse_grid(parse_toml(text, what=f"grid file {path!r}"), source=path), text


def report_text(report) -> str:
    """A short account of a sweep call: what was skipped, computed, and how fast."""
    plural = "s" if report.workers != 1 else ""
    where = f" on {report.workers} worker{plural}" if report.computed else ""
    lines = [f"sweep {report.directory}: {report.points} points in {report.shards} shards of "
             f"<= {report.batch}; {report.skipped} shards already finished, "
             f"{report.computed} computed now{where}"]
    if report.damaged:
        first, why = next(iter(report.damaged.items()))
        lines.append(f"  {len(report.damaged)} shard file(s) were damaged or foreign and were "
                     f"recomputed (shard {first}: {why})")
    if report.computed:
        lines.append(f"  {report.computed_points} points in {report.seconds:.1f} s "
                     f"({report.points_per_second:.0f} points/s)")
        outcomes = ", ".join(f"{k} {v}" for k, v in sorted(report.outcomes.items(),
                                                           key=lambda kv: -kv[1]))
        lines.append(f"  outcomes: {outcomes}")
        periods = ", ".join(f"n={k}: {v}" for k, v in report.periods.items()) or "none"
        lines.append(f"  periodic gaits: {periods}")
    return "\n".join(lines)
