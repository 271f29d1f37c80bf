"""Is the DOP853 step bound by its instructions or by its chain of dependent operations?

The engine's stance step (:func:`slipmj.analytic.dop853_unrolled.dop853_step4`) is timed in a
loop where each step starts from the last one's result, against two variants of the same
arithmetic, in this one process:

- **pairs**: the same step with the position (x, y) and the velocity (vx, vy) each held in one
  two-wide vector (LLVM IR written here, through numba's ``intrinsic``): every sum of the
  tableau is one vector instruction for two components, about half the instructions, and the
  results are the engine's to the bit (checked on random steps first);
- **two chains**: two independent states stepped one after the other in one loop.

If the step were bound by its instructions, halving them would make it faster; if it is bound
by the latency of its dependent chain (each stage's square root and division wait for the one
before), the pairs take as long as the step and two chains cost less than two steps.

    .venv/bin/python scripts/bench_step_floor.py [--steps 200000] [--repeats 7]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core.extending import intrinsic

from slipmj.analytic.dop853_tableau import E3, E5, N_STAGES, A, B
from slipmj.analytic.dop853_unrolled import dop853_step4

DOUBLE = ir.DoubleType()
PAIR = ir.VectorType(DOUBLE, 2)
MODEL = (0.0, 0.0, 250.0, 1.0, 9.81)  # foot (x, y), k / M, l0, g
START = (0.01, 0.97, 1.0, -0.3, 1.0, -0.3, 0.5, -2.0)  # state and its derivative


@intrinsic
def step4_pairs(typingctx, s0, s1, s2, s3, f0, f1, f2, f3, h, fx, fy, kom, rest, g, rtol,
                atol):
    """dop853_step4's arithmetic, operation for operation, on (x, y) and (vx, vy) pairs."""
    sig = types.UniTuple(types.float64, 9)(*([types.float64] * 16))

    def codegen(context, builder, signature, args):
        s0, s1, s2, s3, f0, f1, f2, f3, h, fx, fy, kom, rest, g, rtol, atol = args
        module = builder.module
        sqrt = module.declare_intrinsic("llvm.sqrt", [DOUBLE])
        fabs = module.declare_intrinsic("llvm.fabs", [DOUBLE])
        fabs2 = module.globals.get("llvm.fabs.v2f64") or ir.Function(
            module, ir.FunctionType(PAIR, [PAIR]), name="llvm.fabs.v2f64")

        def pair(a, b):
            v = builder.insert_element(ir.Constant(PAIR, ir.Undefined), a, ir.Constant(ir.IntType(32), 0))
            return builder.insert_element(v, b, ir.Constant(ir.IntType(32), 1))

        def lane(v, i):
            return builder.extract_element(v, ir.Constant(ir.IntType(32), i))

        def tableau_sum(coefficients, ks):  # 0.0 + c0 k0 + ..., zero coefficients left out
            acc = ir.Constant(PAIR, [0.0, 0.0])
            for c, k in zip(coefficients, ks, strict=False):
                if c != 0.0:
                    acc = builder.fadd(acc, builder.fmul(ir.Constant(PAIR, [float(c)] * 2), k))
            return acc

        foot, gravity = pair(fx, fy), pair(ir.Constant(DOUBLE, 0.0), g)

        def acceleration(pos):  # dynamics.flow: a = k/M (l0 - l) / l; (a xr, a yr - g)
            r = builder.fsub(pos, foot)
            xr, yr = lane(r, 0), lane(r, 1)
            length = builder.call(sqrt, [builder.fadd(builder.fmul(xr, xr), builder.fmul(yr, yr))])
            a = builder.fdiv(builder.fmul(kom, builder.fsub(rest, length)), length)
            return builder.fsub(builder.fmul(pair(a, a), r), gravity)  # a xr - 0.0 is a xr

        sp, sv, hh = pair(s0, s1), pair(s2, s3), pair(h, h)
        kp, kv = [pair(f0, f1)], [pair(f2, f3)]
        for stage in range(1, N_STAGES):
            pos = builder.fadd(sp, builder.fmul(hh, tableau_sum(A[stage, :stage], kp)))
            kp.append(builder.fadd(sv, builder.fmul(hh, tableau_sum(A[stage, :stage], kv))))
            kv.append(acceleration(pos))
        new_p = builder.fadd(sp, builder.fmul(hh, tableau_sum(B, kp)))
        new_v = builder.fadd(sv, builder.fmul(hh, tableau_sum(B, kv)))
        kp.append(new_v)
        kv.append(acceleration(new_p))
        zero = ir.Constant(DOUBLE, 0.0)
        err5 = err3 = zero
        for old, new, ks in ((sp, new_p, kp), (sv, new_v, kv)):
            a_old, a_new = builder.call(fabs2, [old]), builder.call(fabs2, [new])
            biggest = builder.select(builder.fcmp_ordered(">", a_new, a_old), a_new, a_old)
            scale = builder.fadd(pair(atol, atol), builder.fmul(biggest, pair(rtol, rtol)))
            q5 = builder.fdiv(tableau_sum(E5, ks), scale)
            q3 = builder.fdiv(tableau_sum(E3, ks), scale)
            q5, q3 = builder.fmul(q5, q5), builder.fmul(q3, q3)
            for j in range(2):
                err5, err3 = builder.fadd(err5, lane(q5, j)), builder.fadd(err3, lane(q3, j))
        both_zero = builder.and_(builder.fcmp_ordered("==", err5, zero),
                                 builder.fcmp_ordered("==", err3, zero))
        mixed = builder.fadd(err5, builder.fmul(ir.Constant(DOUBLE, 0.01), err3))
        norm = builder.fdiv(builder.fmul(builder.call(fabs, [h]), err5),
                            builder.call(sqrt, [builder.fmul(mixed, ir.Constant(DOUBLE, 4.0))]))
        out = [builder.select(both_zero, zero, norm), lane(new_p, 0), lane(new_p, 1),
               lane(new_v, 0), lane(new_v, 1), *(lane(kp[-1], j) for j in range(2)),
               *(lane(kv[-1], j) for j in range(2))]
        return context.make_tuple(builder, signature.return_type, out)

    return sig, codegen


@njit
def _both(x):
    a = dop853_step4(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10], x[11],
                     x[12], x[13], x[14], x[15])
    b = step4_pairs(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10], x[11],
                    x[12], x[13], x[14], x[15])
    return np.array(a), np.array(b)


def mismatches(count: int, seed: int = 1) -> int:
    """Random steps (states, step lengths 1e-8..3e-2 s, tolerances 1e-13..1) on which the
    pairs' results differ from the engine's step in any bit."""
    rng = np.random.default_rng(seed)
    bad = 0
    for _ in range(count):
        x = np.array([*rng.normal(0, 1, 1), rng.uniform(0.5, 1.2), *rng.normal(0, 3, 4),
                      *rng.normal(0, 50, 2), 10 ** rng.uniform(-8, -1.5), rng.normal(0, 1),
                      rng.uniform(-0.1, 0.1), rng.uniform(100, 500), 1.0, 9.81,
                      10 ** rng.uniform(-13, -3), 10 ** rng.uniform(-13, 0)])
        a, b = _both(x)
        bad += a.tobytes() != b.tobytes()
    return bad


def _chain(step):
    @njit
    def run(n, h):
        s0, s1, s2, s3, f0, f1, f2, f3 = START
        total = 0.0
        for _ in range(n):
            err, s0, s1, s2, s3, f0, f1, f2, f3 = step(s0, s1, s2, s3, f0, f1, f2, f3, h,
                                                       *MODEL, 1e-12, 1e-12)
            total += err
        return total + s0
    return run


@njit
def _two_chains(n, h):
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


def ns_per_step(fn, steps: int, repeats: int, per_call: int = 1) -> float:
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
    parser.add_argument("--checks", type=int, default=20_000, help="random steps compared")
    args = parser.parse_args()
    bad = mismatches(args.checks)
    print(f"machine {platform.machine()}; pairs vs the engine's step on {args.checks} random "
          f"steps: {bad} differ in any bit")
    step = ns_per_step(_chain(dop853_step4), args.steps, args.repeats)
    pairs = ns_per_step(_chain(step4_pairs), args.steps, args.repeats)
    two = ns_per_step(_two_chains, args.steps, args.repeats, per_call=2)
    print(f"one chain: the engine's step {step:.1f} ns, the pairs {pairs:.1f} ns "
          f"({step / pairs:.2f}x with about half the instructions)")
    print(f"two independent chains in one loop: {two:.1f} ns a step ({step / two:.2f}x)")


if __name__ == "__main__":
    main()
