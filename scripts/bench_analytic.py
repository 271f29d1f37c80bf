"""Benchmark: the analytic engine against the straightforward SciPy ``solve_ivp`` baseline.

Both run the paper's 1-step gait (1.2 m/s, 0.8 m/s, 82 deg, 0.2 rad, 0.15 m) for 100 steps at the
same tolerance (rtol = atol = 1e-12, DOP853 in both), in this one process, on one core. Reports
steps per second for both and their ratio, the one-off numba compilation cost (measured in a fresh
process with an empty cache), and the apex-height agreement with tighter runs.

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

from slipmj import GaitInit, ModelParams, RunSettings, analytic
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20, help="timed runs of the engine")
    parser.add_argument("--baseline-repeats", type=int, default=5, help="timed SciPy runs")
    parser.add_argument("--json", help="also write the figures to this JSON file")
    args = parser.parse_args()

    params = ModelParams()
    settings = RunSettings(steps=STEPS, rtol=1e-12, atol=1e-12)
    analytic.run(GAIT, params, settings)  # compile (or load the cache) before timing

    best = best_times(
        {"engine": lambda: analytic.run_raw(GAIT, params, settings),
         "result": lambda: analytic.run(GAIT, params, settings),
         "scipy": lambda: run_reference(GAIT, params, settings)},
        {"engine": args.repeats, "result": args.repeats, "scipy": args.baseline_repeats})
    t_engine, t_result, t_scipy = best["engine"], best["result"], best["scipy"]

    ours = analytic.run(GAIT, params, settings).column("apex_y")
    outcome, ref_steps = run_reference(GAIT, params, settings)
    scipy_apex = apex_heights(ref_steps)
    tight = analytic.run(GAIT, params, RunSettings(steps=STEPS, rtol=1e-14, atol=1e-14))
    figures = {
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}",
        "steps": STEPS,
        "engine_s_per_run": t_engine,
        "engine_with_result_s_per_run": t_result,
        "scipy_s_per_run": t_scipy,
        "engine_steps_per_s": STEPS / t_engine,
        "scipy_steps_per_s": STEPS / t_scipy,
        "speedup": t_scipy / t_engine,
        "speedup_with_result_objects": t_scipy / t_result,
        "compile_s_fresh_cache": compile_cost(),
        "max_apex_diff_vs_scipy_1e-12_m": float(np.max(np.abs(ours - scipy_apex))),
        "max_apex_diff_vs_engine_1e-14_m": float(np.max(np.abs(ours - tight.column("apex_y")))),
        "scipy_outcome": outcome,
    }
    print(f"analytic engine : {figures['engine_steps_per_s']:>10.0f} steps/s "
          f"({t_engine * 1e3:.2f} ms per 100-step run; {t_result * 1e3:.2f} ms with the typed "
          f"result)")
    print(f"scipy solve_ivp : {figures['scipy_steps_per_s']:>10.0f} steps/s "
          f"({t_scipy * 1e3:.0f} ms per run, DOP853, same tolerance)")
    print(f"speed-up        : {figures['speedup']:.0f}x (goal >= 100x)")
    print(f"one-off compile : {figures['compile_s_fresh_cache']:.1f} s (fresh process, empty "
          f"numba cache; later imports load the on-disk cache)")
    print(f"apex heights    : max |diff| {figures['max_apex_diff_vs_scipy_1e-12_m']:.1e} m vs "
          f"SciPy at 1e-12, {figures['max_apex_diff_vs_engine_1e-14_m']:.1e} m vs the engine at "
          f"1e-14 (goal <= 1e-9 m)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(figures, fh, indent=2)


if __name__ == "__main__":
    main()
