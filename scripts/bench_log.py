"""Benchmark: how much MCAP logging slows a run (issue 4's budget: at most 2x at the default rate).

For each engine, in this one process, interleaved rounds of: the plain run (no samples, no log)
and the same run logged at the default rate (1 ms of simulated time; for MuJoCo also every
physics step), i.e. ``run_with_outputs(..., log=...)``, which samples the trajectory and writes
state, events, steps and the 3D scene. Reports best CPU times, the ratio logged / plain, and the
logging throughput in messages per second.

    .venv/bin/python scripts/bench_log.py [--steps 10] [--repeats 3] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

from slipmj import GaitInit, RunSettings, simulate
from slipmj.headless import run_with_outputs
from slipmj.recording import read_log

GAIT = GaitInit(speed=1.2, vy0=0.8, attack_deg=82.0, phi0=0.2, lp0=0.15)


def best_cpu(fns: dict, repeats: int) -> dict:
    """Best process CPU time of each function over interleaved rounds, s."""
    best = dict.fromkeys(fns, float("inf"))
    for _ in range(repeats):
        for name, fn in fns.items():
            t0 = time.process_time()
            fn()
            best[name] = min(best[name], time.process_time() - t0)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10, help="steps per run (default 10)")
    parser.add_argument("--analytic-steps", type=int, default=100,
                        help="steps per analytic run (default 100)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    args = parser.parse_args()

    folder = Path(tempfile.mkdtemp(prefix="bench_log_"))
    report: dict = {"machine": f"{platform.processor() or platform.machine()}, "
                               f"{platform.python_implementation()} "
                               f"{platform.python_version()}", "engines": {}}
    cases = (("mujoco", args.steps, (("1 ms", 1e-3), ("every physics step", "step"))),
             ("analytic", args.analytic_steps, (("1 ms", 1e-3),)))
    for engine, steps, rates in cases:
        settings = RunSettings(steps=steps)
        simulate(GAIT, engine=engine, settings=RunSettings(steps=1))  # warm up (compile)
        fns = {"plain": lambda e=engine, s=settings: simulate(GAIT, engine=e, settings=s)}
        for label, dt in rates:
            path = folder / f"{engine}_{label.replace(' ', '_')}.mcap"
            fns[label] = (lambda e=engine, s=settings, p=path, d=dt: run_with_outputs(
                GAIT, engine=e, settings=s, log=p, log_dt=d, force=True))
        best = best_cpu(fns, args.repeats)
        entry = {"steps": steps, "plain_s": best["plain"], "logged": {}}
        for label, _ in rates:
            path = folder / f"{engine}_{label.replace(' ', '_')}.mcap"
            messages = sum(c.count for c in read_log(path, topics=()).channels.values())
            entry["logged"][label] = {
                "seconds": best[label], "ratio": best[label] / best["plain"],
                "messages": messages,
                "messages_per_s": messages / max(best[label] - best["plain"], 1e-9),
                "file_mb": path.stat().st_size / 1e6}
        report["engines"][engine] = entry
        print(f"{engine}, {steps} steps: plain run {best['plain']:.3f} s CPU")
        for label, e in entry["logged"].items():
            print(f"  logged at {label:<19} {e['seconds']:.3f} s  ratio {e['ratio']:.2f}x  "
                  f"({e['messages']} messages, {e['messages_per_s']:.0f} messages/s of "
                  f"logging, {e['file_mb']:.1f} MB)")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
