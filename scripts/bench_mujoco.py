"""Speed of the MuJoCo embodiment: real-time factor and the controller's overhead.

Runs the paper's 1-step gait closed loop (controller, events, energy bookkeeping) for K steps,
and, in the same process on the same model, bare ``mujoco.mj_step`` from the same start state
for the same number of physics steps, both as a Python loop (what the closed loop is made of)
and as one ``mj_step(m, d, nstep)`` call in C. Repeats interleaved, best kept (other processes
on the machine slow single runs down). Reports the closed loop's real-time factor and its ratio
to the bare Python loop (the issue's goal: <= 2, i.e. the controller adds at most 100%).

    .venv/bin/python scripts/bench_mujoco.py                # K = 100, 3 repeats
    .venv/bin/python scripts/bench_mujoco.py --steps 20 --repeats 5 --json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import mujoco

from slipmj.mujoco_engine import run
from slipmj.mujoco_engine.runner import start_data
from slipmj.params import GaitInit, RunSettings

GAIT = GaitInit(speed=1.2, vy0=0.8, attack_deg=82, phi0=0.2, lp0=0.15)


def closed_loop(steps: int) -> tuple[float, float, int]:
    """(wall s, simulated s, physics steps) of one closed-loop run, model build included."""
    t0 = time.perf_counter()
    result = run(GAIT, settings=RunSettings(steps=steps))
    wall = time.perf_counter() - t0
    dt = 1e-4
    return wall, result.end_t, round(result.end_t / dt)


def bare_python(n: int) -> float:
    model, data = start_data(GAIT)
    step = mujoco.mj_step
    t0 = time.perf_counter()
    for _ in range(n):
        step(model, data)
    return time.perf_counter() - t0


def bare_c(n: int) -> float:
    model, data = start_data(GAIT)
    t0 = time.perf_counter()
    mujoco.mj_step(model, data, n)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100, help="K of the closed-loop run")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args()

    closed_loop(1)  # load the compiled numba functions (cached on disk) and warm up
    best = {"closed": float("inf"), "python": float("inf"), "c": float("inf")}
    sim_t = n = 0
    for _ in range(args.repeats):
        wall, sim_t, n = closed_loop(args.steps)
        best["closed"] = min(best["closed"], wall)
        best["python"] = min(best["python"], bare_python(n))
        best["c"] = min(best["c"], bare_c(n))
    figures = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
                   f"mujoco {mujoco.__version__}",
        "gait": GAIT.to_dict(), "steps": args.steps, "physics_steps": n,
        "timestep_s": 1e-4, "simulated_s": sim_t,
        "closed_loop_s": best["closed"], "bare_python_loop_s": best["python"],
        "bare_c_nstep_s": best["c"],
        "real_time_factor": sim_t / best["closed"],
        "us_per_step_closed": 1e6 * best["closed"] / n,
        "us_per_step_bare_python": 1e6 * best["python"] / n,
        "us_per_step_bare_c": 1e6 * best["c"] / n,
        "ratio_to_bare_python_loop": best["closed"] / best["python"],
        "ratio_to_bare_c": best["closed"] / best["c"],
    }
    if args.json:
        print(json.dumps(figures, indent=2))
        return
    print(f"MuJoCo closed loop, 1-step gait, K = {args.steps} ({n} physics steps of 0.1 ms, "
          f"{sim_t:.2f} s simulated), best of {args.repeats}; {figures['machine']}")
    print(f"  closed loop      {best['closed']:7.3f} s  {figures['us_per_step_closed']:6.2f} "
          f"us/step  real-time factor {figures['real_time_factor']:.1f}")
    print(f"  bare mj_step     {best['python']:7.3f} s  "
          f"{figures['us_per_step_bare_python']:6.2f} us/step  (Python loop, same model)")
    print(f"  bare mj_step x n {best['c']:7.3f} s  {figures['us_per_step_bare_c']:6.2f} "
          f"us/step  (one call, loop in C)")
    ratio = figures["ratio_to_bare_python_loop"]
    print(f"  ratio closed / bare Python loop = {ratio:.2f} (goal <= 2: "
          f"{'met' if ratio <= 2 else 'NOT met'}); closed / bare C = "
          f"{figures['ratio_to_bare_c']:.2f}")


if __name__ == "__main__":
    main()
