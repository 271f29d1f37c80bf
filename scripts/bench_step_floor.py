"""The DOP853 stance step is bound by its chain of dependent operations, not its instructions.

Times the engine's scalar step (:func:`slipmj.analytic.dop853_unrolled.dop853_step4`) in a
loop where each step starts from the last one's result, two independent such chains in one
loop, and the batch's step of LANES runs at once (:func:`slipmj.analytic.lanes.step_lanes`,
each run's results the scalar step's to the bit: tests/test_lanes.py), per run's step. If the
step were bound by its instructions, two chains would cost two steps and the lanes' vectors
(the same operations on LANES values at a time) would gain at most the vector width; bound by
the latency of each stage's square root and division, two chains cost about one step (the
core cannot look far enough ahead to overlap them) and the lanes overlap their chains.

    .venv/bin/python scripts/bench_step_floor.py [--steps 200000] [--repeats 7]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
from numba import njit

from slipmj.analytic.dop853_unrolled import dop853_step4
from slipmj.analytic.dynamics import N_PARAM, set_stance_params
from slipmj.analytic.lanes import LANES, step_lanes
from slipmj.analytic.stance import IO_H, N_IO, N_W, W_F, W_F1, W_S, W_S1

START = (0.01, 0.97, 1.0, -0.3, 1.0, -0.3, 0.5, -2.0)  # a stance state and its derivative
MODEL = (0.0, 0.0, 250.0, 1.0, 9.81)  # foot (x, y), k / M, l0, g


@njit
def one_chain(n, h):
    s0, s1, s2, s3, f0, f1, f2, f3 = START
    total = 0.0
    for _ in range(n):
        err, s0, s1, s2, s3, f0, f1, f2, f3 = dop853_step4(s0, s1, s2, s3, f0, f1, f2, f3, h,
                                                           *MODEL, 1e-12, 1e-12)
        total += err
    return total + s0


@njit
def two_chains(n, h):
    a0, a1, a2, a3, b0, b1, b2, b3 = START
    c0, c1, c2, c3, d0, d1, d2, d3 = START
    c1 += 0.01
    total = 0.0
    for _ in range(n):
        e1, a0, a1, a2, a3, b0, b1, b2, b3 = dop853_step4(a0, a1, a2, a3, b0, b1, b2, b3, h,
                                                          *MODEL, 1e-12, 1e-12)
        e2, c0, c1, c2, c3, d0, d1, d2, d3 = dop853_step4(c0, c1, c2, c3, d0, d1, d2, d3, h,
                                                          *MODEL, 1e-12, 1e-12)
        total += e1 + e2
    return total + a0 + c0


@njit
def lanes_chain(n, h):
    vecs, params, io = np.zeros((LANES, N_W, 4)), np.zeros((LANES, N_PARAM)), np.zeros((LANES,
                                                                                       N_IO))
    for r in range(LANES):
        for j in range(8):
            vecs[r, W_S + j // 4, j % 4] = START[j]
        vecs[r, W_S, 1] += 0.01 * r
        set_stance_params(params[r], 80.0, 9.81, 20_000.0, 1.0, 0.0, 0.0)
        io[r, IO_H] = h
    for _ in range(n):
        step_lanes(vecs, params, io, 1e-12, 1e-12)
        for r in range(LANES):  # (each lane on from its own step's end)
            for j in range(4):
                vecs[r, W_S, j] = vecs[r, W_S1, j]
                vecs[r, W_F, j] = vecs[r, W_F1, j]
    return vecs[0, W_S, 0]


def ns_per_step(fn, steps: int, repeats: int, per_call: int) -> float:
    fn(10, 1e-6)  # compile
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn(steps, 1e-6)
        best = min(best, time.perf_counter() - start)
    return best / (steps * per_call) * 1e9


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    one = ns_per_step(one_chain, args.steps, args.repeats, 1)
    two = ns_per_step(two_chains, args.steps, args.repeats, 2)
    lanes = ns_per_step(lanes_chain, args.steps // LANES, args.repeats, LANES)
    print(f"machine {platform.machine()}; one chain of the scalar step: {one:.1f} ns a step")
    print(f"two independent chains in one loop: {two:.1f} ns a step ({one / two:.2f}x)")
    print(f"the lanes' step, {LANES} runs at once: {lanes:.1f} ns a run's step "
          f"({one / lanes:.2f}x)")


if __name__ == "__main__":
    main()
