"""Benchmark: the analytic engine against the straightforward SciPy ``solve_ivp`` baseline.

Both run the paper's 1-step gait (1.2 m/s, 0.8 m/s, 82 deg, 0.2 rad, 0.15 m) for 100 steps at the
same tolerance (rtol = atol = 1e-12, DOP853 in both), in this one process, on one core. Reports
steps per second for both and their ratio, through ``slipmj.simulate`` (the typed result
included) and for the compiled engine alone; where a step's time goes (integrator steps and
right-hand-side evaluations per stance, pendulum evaluations per flight, counted in a
pure-Python run of the same code, and the compiled cost of each, which together are the
floor); the one-off numba compilation cost (measured in a fresh process with an empty cache),
and the apex-height agreement with tighter runs.

    .venv/bin/python scripts/bench_analytic.py [--repeats 20] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

from slipmj import GaitInit, ModelParams, RunSettings, analytic, simulate
from slipmj.analytic.scipy_reference import apex_heights, run_reference

GAIT = GaitInit(speed=1.2, vy0=0.8, attack_deg=82.0, phi0=0.2, lp0=0.15)
STEPS = 100


def best_times(fns: dict, repeats: dict) -> dict:
    """Best CPU time of each function over interleaved rounds, s.

    Process CPU time and interleaving keep the ratio fair on a shared, noisy machine: both
    sides see the same background load, and time spent descheduled is not counted.
    """
    best = dict.fromkeys(fns, float("inf"))
    for round_ in range(max(repeats.values())):
        for name, fn in fns.items():
            if round_ < repeats[name]:
                t0 = time.process_time()
                fn()
                best[name] = min(best[name], time.process_time() - t0)
    return best


def compile_cost() -> float:
    """Seconds to import slipmj and run one gait in a fresh process with an empty numba cache."""
    code = ("import time; t = time.perf_counter(); import slipmj; "
            "slipmj.simulate(slipmj.GaitInit(speed=1.2, vy0=0.8, attack_deg=82, phi0=0.2, "
            "lp0=0.15), steps=1); print(time.perf_counter() - t)")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


COUNT = """
import collections, json, os
os.environ["NUMBA_DISABLE_JIT"] = "1"
from slipmj import GaitInit, ModelParams, RunSettings, analytic, pendulum
from slipmj.analytic import dynamics, engine, integrator, stance
calls = collections.Counter()
def counted(module, name):
    f = getattr(module, name)
    def wrapper(*a, **k):
        calls[name] += 1
        return f(*a, **k)
    setattr(module, name, wrapper)
import slipmj.analytic.dop853_unrolled as unrolled
# every flow evaluation: the unrolled step's own, and rhs's (at a step's start, in events)
for module, name in ((integrator, "dop853_step4"), (dynamics, "flow"), (unrolled, "flow"),
                     (pendulum, "_descend"), (stance, "_locate")):
    counted(module, name)
code, rec, *_ = analytic.run_raw(GaitInit(speed=1.2, vy0=0.8, attack_deg=82.0, phi0=0.2,
                                          lp0=0.15), ModelParams(),
                                 RunSettings(steps=%d, rtol=1e-12, atol=1e-12))
print(json.dumps(dict(calls)))
"""


def work_counts(steps: int) -> dict[str, int]:
    """Integrator steps, flow evaluations, pendulum evaluations and event locations of one run,
    counted in a pure-Python run (NUMBA_DISABLE_JIT) of the same code."""
    out = subprocess.run([sys.executable, "-c", COUNT % steps], capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def unit_costs() -> dict[str, float]:
    """Compiled CPU cost (s) of one DOP853 step and of one pendulum evaluation."""
    from numba import njit

    from slipmj.analytic.dynamics import rhs, stance_params
    from slipmj.analytic.integrator import WORK_ROWS, dop853_step
    from slipmj.pendulum import evaluate, motion

    @njit
    def steps(n):
        p = stance_params(80.0, 9.81, 20_000.0, 1.0, 0.1, 0.0)
        s = np.array([0.0, 0.99, 1.2, -0.5])
        f, s1, f1 = np.empty(4), np.empty(4), np.empty(4)
        rhs(s, p, f)
        k = np.empty((WORK_ROWS, 4))
        acc = 0.0
        for i in range(n):
            acc += dop853_step(s, f, 1e-3 * (1.0 + (i % 7) * 1e-3), p, k, s1, f1, 1e-12, 1e-12)
        return acc

    @njit
    def pendulum_evaluations(mo, n):
        acc = 0.0
        for i in range(n):
            acc += evaluate(mo, 1e-4 * (i % 1000))[0]
        return acc

    mo = motion(0.3, -1.0, 0.15, 9.81, 0.0)
    n = 200_000
    steps(10)
    pendulum_evaluations(mo, 10)
    best = {"dop853_step": float("inf"), "pendulum": float("inf")}
    for _ in range(3):
        t0 = time.process_time()
        steps(n)
        best["dop853_step"] = min(best["dop853_step"], (time.process_time() - t0) / n)
        t0 = time.process_time()
        pendulum_evaluations(mo, n)
        best["pendulum"] = min(best["pendulum"], (time.process_time() - t0) / n)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20, help="timed runs of the engine")
    parser.add_argument("--baseline-repeats", type=int, default=5, help="timed SciPy runs")
    parser.add_argument("--no-compile", action="store_true",
                        help="skip the fresh-process compilation timing (~20-70 s)")
    parser.add_argument("--json", help="also write the figures to this JSON file")
    args = parser.parse_args()

    params = ModelParams()
    settings = RunSettings(steps=STEPS, rtol=1e-12, atol=1e-12)
    simulate(GAIT, params=params, settings=settings)  # compile (or load the cache) first

    best = best_times(
        {"engine": lambda: analytic.run_raw(GAIT, params, settings),
         "simulate": lambda: simulate(GAIT, params=params, settings=settings),
         "scipy": lambda: run_reference(GAIT, params, settings)},
        {"engine": args.repeats, "simulate": args.repeats, "scipy": args.baseline_repeats})
    t_engine, t_sim, t_scipy = best["engine"], best["simulate"], best["scipy"]

    ours = analytic.run(GAIT, params, settings).column("apex_y")
    outcome, ref_steps = run_reference(GAIT, params, settings)
    scipy_apex = apex_heights(ref_steps)
    tight = analytic.run(GAIT, params, RunSettings(steps=STEPS, rtol=1e-14, atol=1e-14))
    counts = work_counts(STEPS)
    unit = unit_costs()
    stances = STEPS  # step i is stance i, then flight i to touchdown i + 1
    floor = counts["dop853_step4"] * unit["dop853_step"] + counts["_descend"] * unit["pendulum"]
    figures = {
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}",
        "load_average": os.getloadavg()[0],
        "steps": STEPS,
        "engine_s_per_run": t_engine,
        "simulate_s_per_run": t_sim,
        "scipy_s_per_run": t_scipy,
        "engine_steps_per_s": STEPS / t_engine,
        "simulate_steps_per_s": STEPS / t_sim,
        "scipy_steps_per_s": STEPS / t_scipy,
        "speedup_simulate": t_scipy / t_sim,
        "speedup_engine": t_scipy / t_engine,
        "integrator_steps_per_stance": counts["dop853_step4"] / stances,
        "rhs_per_stance": counts.get("flow", 0) / stances,
        "event_locations": counts.get("_locate", 0),
        "pendulum_evaluations_per_step": counts["_descend"] / STEPS,
        "dop853_step_s": unit["dop853_step"],
        "pendulum_evaluation_s": unit["pendulum"],
        "floor_s_per_run": floor,
        "compile_s_fresh_cache": None if args.no_compile else compile_cost(),
        "max_apex_diff_vs_scipy_1e-12_m": float(np.max(np.abs(ours - scipy_apex))),
        "max_apex_diff_vs_engine_1e-14_m": float(np.max(np.abs(ours - tight.column("apex_y")))),
        "scipy_outcome": outcome,
    }
    f = figures
    print(f"slipmj.simulate : {f['simulate_steps_per_s']:>10.0f} steps/s "
          f"({t_sim * 1e3:.2f} ms per 100-step run, typed SimResult included)")
    print(f"compiled engine : {f['engine_steps_per_s']:>10.0f} steps/s "
          f"({t_engine * 1e3:.2f} ms per run, plain arrays)")
    print(f"scipy solve_ivp : {f['scipy_steps_per_s']:>10.0f} steps/s "
          f"({t_scipy * 1e3:.0f} ms per run, DOP853, same tolerance)")
    print(f"speed-up        : {f['speedup_simulate']:.0f}x through slipmj.simulate (goal >= 150x),"
          f" {f['speedup_engine']:.0f}x the engine alone; load average "
          f"{f['load_average']:.1f}")
    print(f"work per step   : {f['integrator_steps_per_stance']:.1f} DOP853 steps and "
          f"{f['rhs_per_stance']:.0f} flow evaluations per stance (rtol 1e-12, event location "
          f"included), {f['pendulum_evaluations_per_step']:.0f} pendulum evaluations per "
          f"flight (touchdown scan and root)")
    print(f"floor           : {1e9 * unit['dop853_step']:.0f} ns per DOP853 step, "
          f"{1e9 * unit['pendulum']:.0f} ns per pendulum evaluation: {floor * 1e3:.2f} ms per "
          f"run ({100 * floor / t_engine:.0f} % of the engine's time)")
    if f["compile_s_fresh_cache"] is not None:
        print(f"one-off compile : {f['compile_s_fresh_cache']:.1f} s (fresh process, empty numba "
              f"cache; later imports load the on-disk cache)")
    print(f"apex heights    : max |diff| {f['max_apex_diff_vs_scipy_1e-12_m']:.1e} m vs "
          f"SciPy at 1e-12, {f['max_apex_diff_vs_engine_1e-14_m']:.1e} m vs the engine at "
          f"1e-14 (goal <= 1e-9 m)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(figures, fh, indent=2)


if __name__ == "__main__":
    main()
