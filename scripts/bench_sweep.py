"""Sweep throughput: grid points/s and simulated steps/s on 1 and 2 local workers.

Runs the same Sobol sample of the paper's box (grids/paper.toml, first POINTS points) as a
real ``run_sweep`` into a fresh directory per worker count (interleaved repeats, best kept:
other processes on the machine slow single runs down): on the local worker processes (the
default) and, as the baseline of the same run, through a Dask LocalCluster of as many workers
(``--scheduler``'s path, the cluster started beforehand); and, as the baselines of the same
run, the same points in this process without Dask: the ``slipmj.simulate`` loop against
the compiled sweep batch (the ratio the sweep goal is set on), and the engine point by point.
Reports the speed-up over one worker, the scaling efficiency (speed-up / workers), and the
projected time of the full grid.

    .venv/bin/python scripts/bench_sweep.py                 # 2^17 points, 1 and 2 workers
    .venv/bin/python scripts/bench_sweep.py --baseline-only # the batch vs simulate ratio only
    .venv/bin/python scripts/bench_sweep.py --points 1048576 --workers 2
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from slipmj import analytic
from slipmj.api import simulate
from slipmj.params import GaitInit
from slipmj.sweep import load_grid, read_sweep, run_sweep
from slipmj.sweep.batch import run_batch, summarise_result
from slipmj.sweep.grid import AXES, Sample
from slipmj.sweep.runner import dask_client, local_worker_count, warm_engine_cache

ROOT = Path(__file__).resolve().parents[1]


def in_process_baseline(grid, count: int, repeats: int = 3) -> dict[str, float]:
    """Per-point CPU cost in this process, without Dask, on the same points: the
    ``slipmj.simulate`` loop that makes each row from a SimResult (the baseline), the engine
    run point by point (``analytic.run_raw``, no classification), and the compiled sweep
    batch (``run_batch``: rows); best of ``repeats`` interleaved rounds."""
    points = grid.points()[:count]
    params, settings = grid.params, grid.settings
    inits = [GaitInit(**dict(zip(AXES, map(float, p), strict=True))) for p in points]
    model, run = params.to_dict(), settings.to_dict()

    def simulate_loop():
        return [summarise_result(simulate(i, params=params, settings=settings)) for i in inits]

    def raw_loop():
        return [analytic.run_raw(i, params, settings) for i in inits]

    def batch():
        return run_batch(points, first_point=0, model=model, run=run)

    best = dict.fromkeys(("simulate", "run_raw", "batch"), float("inf"))
    for _ in range(repeats):
        for name, fn in (("simulate", simulate_loop), ("run_raw", raw_loop), ("batch", batch)):
            start = time.process_time()
            fn()
            best[name] = min(best[name], time.process_time() - start)
    steps = int(np.sum(batch()["steps"]))
    return {"points": count, "simulate_s_per_point": best["simulate"] / count,
            "engine_s_per_point": best["run_raw"] / count,
            "batch_s_per_point": best["batch"] / count, "steps_per_point": steps / count,
            "batch_vs_simulate": best["simulate"] / best["batch"],
            "batch_steps_per_s": steps / best["batch"]}


def _plain_batch(args) -> int:
    points, model, run = args
    return len(run_batch(points, first_point=0, model=model, run=run)["point"])


def plain_processes(grid, count: int, workers: int) -> float:
    """Points/s of ``workers`` plain processes (no Dask) splitting ``count`` points: the
    machine's own ceiling for the sweep numbers."""
    import multiprocessing

    points = grid.points()[:count]
    parts = np.array_split(points, 8 * workers)
    jobs = [(p, grid.params.to_dict(), grid.settings.to_dict()) for p in parts]
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        pool.map(_plain_batch, [(points[:10], *jobs[0][1:])] * workers)  # import + cache load
        start = time.perf_counter()
        done = sum(pool.map(_plain_batch, jobs, chunksize=1))
        return done / (time.perf_counter() - start)


def dask_sweep(grid, workers: int) -> dict[str, float]:
    """The same sweep through a Dask LocalCluster of ``workers`` (started before the clock)."""
    with dask_client(scheduler=None, workers=workers) as client:
        client.run(warm_engine_cache)
        return one_sweep(grid, workers, scheduler=client.scheduler.address)


def one_sweep(grid, workers: int, scheduler: str | None = None) -> dict[str, float]:
    """One real sweep into a fresh directory; CPU time of the local worker processes
    included (not a Dask cluster's)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        report = run_sweep(grid, Path(tmp) / "sweep", workers=None if scheduler else workers,
                           scheduler=scheduler, progress=False)
        wall = time.perf_counter() - start
        steps = int(np.sum(read_sweep(Path(tmp) / "sweep", columns=["steps"])
                           .column("steps").to_numpy()))
    after = resource.getrusage(resource.RUSAGE_CHILDREN)  # the workers have exited by now
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"workers": workers, "compute_s": report.seconds, "wall_s": wall,
            "points_per_s": grid.size / report.seconds, "steps_per_s": steps / report.seconds,
            "steps": steps, "batch": report.batch, "shards": report.shards,
            "worker_cpu_s": cpu, "load_before": load_before, "load_after": os.getloadavg()[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", default=str(ROOT / "grids" / "paper.toml"))
    parser.add_argument("--points", type=int, default=2**17, help="points of the grid's sample")
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    parser.add_argument("--baseline-points", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=2, help="runs per worker count (best)")
    parser.add_argument("--json", help="also write the results here")
    parser.add_argument("--baseline-only", action="store_true",
                        help="only the in-process comparison (no sweeps)")
    parser.add_argument("--no-dask", action="store_true",
                        help="leave out the Dask LocalCluster baseline")
    args = parser.parse_args()

    grid = load_grid(args.grid)
    if grid.sample is not None:
        grid = dataclasses.replace(grid, sample=Sample(grid.sample.method, args.points,
                                                       grid.sample.seed))
    full_size = load_grid(args.grid).size
    warm_engine_cache()
    cores = local_worker_count()
    print(f"grid {args.grid}: {grid.size} points (full grid {full_size}); machine "
          f"{platform.machine()}, {cores} cores")
    base = in_process_baseline(grid, min(args.baseline_points, grid.size))
    print(f"in-process, one process, no Dask ({base['points']} points, best of 3 CPU time): "
          f"slipmj.simulate loop {1e6 * base['simulate_s_per_point']:.1f} us/point, "
          f"run_raw loop {1e6 * base['engine_s_per_point']:.1f} us/point, compiled sweep "
          f"batch {1e6 * base['batch_s_per_point']:.1f} us/point "
          f"({base['steps_per_point']:.2f} steps/point, "
          f"{1e6 / base['batch_steps_per_s']:.1f} us/step): batch "
          f"{base['batch_vs_simulate']:.1f}x the simulate loop (goal >= 5x); load average "
          f"{os.getloadavg()[0]:.1f}")
    if args.baseline_only:
        return
    results = {"baseline": base, "cores": cores, "points": grid.size, "runs": []}
    counts = [int(w) for w in args.workers.split(",")]
    plain: dict[int, float] = {}
    best: dict[int, dict] = {}
    dask_best: dict[int, float] = {}
    for repeat in range(args.repeats):  # interleaved, best of each: other load is not ours
        for workers in counts:
            rate = plain_processes(grid, min(4 * args.baseline_points, grid.size), workers)
            plain[workers] = max(plain.get(workers, 0.0), rate)
            print(f"[{repeat + 1}/{args.repeats}] {workers} plain process(es): "
                  f"{rate:.0f} points/s")
            run = one_sweep(grid, workers)
            print(f"[{repeat + 1}/{args.repeats}] {workers} local worker(s): "
                  f"{run['compute_s']:.1f} s computing ({run['wall_s']:.1f} s in all), "
                  f"{run['points_per_s']:.0f} points/s, {run['steps_per_s']:.0f} steps/s; "
                  f"workers got {run['worker_cpu_s'] / run['compute_s']:.2f} CPUs, "
                  f"{1e3 * run['worker_cpu_s'] / grid.size:.3f} CPU-ms/point; load average "
                  f"{run['load_before']:.1f} -> {run['load_after']:.1f}")
            if workers not in best or run["points_per_s"] > best[workers]["points_per_s"]:
                best[workers] = run
            if not args.no_dask:
                dask = dask_sweep(grid, workers)
                dask_best[workers] = max(dask_best.get(workers, 0.0), dask["points_per_s"])
                print(f"[{repeat + 1}/{args.repeats}] {workers} Dask worker(s): "
                      f"{dask['compute_s']:.1f} s computing, {dask['points_per_s']:.0f} "
                      f"points/s")
    results["runs"] = [best[w] for w in counts]
    results["plain_processes_points_per_s"] = plain
    results["dask_points_per_s"] = dask_best
    if 1 in plain:
        print("plain processes, no Dask (the machine's own ceiling), best: " + ", ".join(
            f"{w}: {plain[w]:.0f} points/s ({plain[w] / plain[1]:.2f}x)" for w in counts))
    one = next((r for r in results["runs"] if r["workers"] == 1), None)
    for run in results["runs"]:
        if one and run["workers"] > 1:
            speedup = run["points_per_s"] / one["points_per_s"]
            run["speedup"] = speedup
            run["efficiency"] = speedup / run["workers"]
            # The same per CPU the workers actually got: whether the code scales, apart from
            # what other processes on the machine took
            per_cpu = (run["points_per_s"] * run["compute_s"] / run["worker_cpu_s"]) / \
                (one["points_per_s"] * one["compute_s"] / one["worker_cpu_s"])
            run["cpu_normalised_efficiency"] = per_cpu
            print(f"{run['workers']} workers vs 1: speed-up {speedup:.2f}x, scaling efficiency "
                  f"{100 * run['efficiency']:.0f} % (wall clock); per CPU obtained "
                  f"{100 * per_cpu:.0f} % (workers got {run['worker_cpu_s'] / run['compute_s']:.2f}"
                  f" vs {one['worker_cpu_s'] / one['compute_s']:.2f} CPUs)")
        run["projected_full_grid_s"] = full_size / run["points_per_s"]
        print(f"  projected for the full grid ({full_size} points) on {run['workers']} "
              f"worker(s): {run['projected_full_grid_s']:.0f} s")
    for run in results["runs"]:
        ratio = run["points_per_s"] / plain[run["workers"]]
        run["vs_plain_processes"] = ratio
        print(f"sweep vs plain processes, {run['workers']} worker(s): {100 * ratio:.0f} % "
              "of their rate (includes shard writing and task scheduling)")
        if run["workers"] in dask_best:
            run["vs_dask"] = run["points_per_s"] / dask_best[run["workers"]]
            print(f"local workers vs a Dask LocalCluster, {run['workers']} worker(s): "
                  f"{run['vs_dask']:.2f}x its rate")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
