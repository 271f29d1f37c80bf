"""The DOP853 stance step of several runs at once, side by side in vector registers.

A step is bound by its chain of dependent operations (each stage's square root and division
wait for the stage before: scripts/bench_step_floor.py), not by its instructions, so one step
leaves most of the core idle. :func:`step_lanes` takes one step in each of ``LANES`` runs with
every operation of the scalar step (:func:`slipmj.analytic.dop853_unrolled.dop853_step4`)
applied to a vector of all the runs' values: the runs' chains overlap, and each run's results
are the scalar step's to the bit (IEEE operations, same order, nothing fused; a test compares
them). The positions (x, y) and the velocities (vx, vy) of the runs are two vectors of
2 LANES values; the spring's length, its force factor and the error norms are vectors of LANES.

The vectors are LLVM's own (numba's ``intrinsic`` writes the IR from the tableau), so the
compiler maps them to whatever the machine has: AVX-512, AVX2 or SSE2 registers.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core.extending import intrinsic

from slipmj.analytic.dop853_tableau import E3, E5, N_STAGES, A, B
from slipmj.analytic.dynamics import (
    N_PARAM,
    P_FOOT_X,
    P_FOOT_Y,
    P_GRAVITY,
    P_K_OVER_M,
    P_REST,
)
from slipmj.analytic.stance import IO_ERR, IO_H, N_IO, N_W, W_F, W_F1, W_S, W_S1

LANES = 8  # runs stepped together: 8 hid the chain best (21 ns a run's step, against 142)
_DOUBLE = ir.DoubleType()
_I32 = ir.IntType(32)
_I64 = ir.IntType(64)


@intrinsic
def step_lanes(typingctx, vecs, params, io, rtol, atol):
    """One DOP853 step in each of LANES runs: lane l steps ``vecs[l, W_S]`` (derivative
    ``vecs[l, W_F]``) by ``io[l, IO_H]`` with the flow's parameters ``params[l]`` into
    ``vecs[l, W_S1]`` (and ``W_F1``), its error norm into ``io[l, IO_ERR]``. The arrays are
    C-contiguous, (LANES, N_W, 4), (LANES, N_PARAM) and (LANES, N_IO)."""
    arrays = (vecs, params, io)
    if not all(isinstance(a, types.Array) and a.dtype == types.float64 and a.layout == "C"
               for a in arrays) or (vecs.ndim, params.ndim, io.ndim) != (3, 2, 2):
        return None
    sig = types.void(vecs, params, io, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        data = [context.make_array(t)(context, builder, v).data
                for t, v in zip(signature.args[:3], args[:3], strict=True)]
        _emit_step(builder, *data, args[3], args[4])
        return context.get_dummy_value()

    return sig, codegen


def _emit_step(builder, vecs, params, io, rtol, atol):
    n = LANES
    wide, narrow = ir.VectorType(_DOUBLE, 2 * n), ir.VectorType(_DOUBLE, n)
    module = builder.module

    def unary(name, ty):
        return module.globals.get(name) or ir.Function(module, ir.FunctionType(ty, [ty]), name)

    sqrt_n = unary(f"llvm.sqrt.v{n}f64", narrow)
    fabs_n, fabs_w = unary(f"llvm.fabs.v{n}f64", narrow), unary(f"llvm.fabs.v{2 * n}f64", wide)

    def at(base, offset):
        return builder.gep(base, [ir.Constant(_I64, offset)])

    def load(base, offset):
        return builder.load(at(base, offset))

    def vector(ty, values):
        v = ir.Constant(ty, ir.Undefined)
        for i, x in enumerate(values):
            v = builder.insert_element(v, x, ir.Constant(_I32, i))
        return v

    def lane(v, i):
        return builder.extract_element(v, ir.Constant(_I32, i))

    def pick(v, indices):
        return builder.shuffle_vector(v, v, ir.Constant(ir.VectorType(_I32, len(indices)),
                                                         indices))

    def splat(ty, c):
        return ir.Constant(ty, [float(c)] * ty.count)

    def row(r, w, j):  # offset of vecs[r, w, j] (r: a lane, a run)
        return (r * N_W + w) * 4 + j

    def param(name):
        return vector(narrow, [load(params, r * N_PARAM + name) for r in range(n)])

    def tableau_sum(coefficients, ks):  # 0.0 + c0 k0 + ..., zero coefficients left out
        acc = splat(wide, 0.0)
        for c, k in zip(coefficients, ks, strict=False):
            if c != 0.0:
                acc = builder.fadd(acc, builder.fmul(splat(wide, c), k))
        return acc

    evens, odds = list(range(0, 2 * n, 2)), list(range(1, 2 * n, 2))
    twice = [i // 2 for i in range(2 * n)]
    foot = vector(wide, [load(params, r * N_PARAM + q) for r in range(n)
                         for q in (P_FOOT_X, P_FOOT_Y)])
    k_over_m, rest = param(P_K_OVER_M), param(P_REST)
    gravity = vector(wide, [x for r in range(n)
                            for x in (ir.Constant(_DOUBLE, 0.0),
                                      load(params, r * N_PARAM + P_GRAVITY))])

    def acceleration(pos):  # dynamics.flow: a = k/M (l0 - r) / r; (a xr, a yr - g)
        r = builder.fsub(pos, foot)
        xr, yr = pick(r, evens), pick(r, odds)
        length = builder.call(sqrt_n, [builder.fadd(builder.fmul(xr, xr), builder.fmul(yr, yr))])
        a = builder.fdiv(builder.fmul(k_over_m, builder.fsub(rest, length)), length)
        return builder.fsub(builder.fmul(pick(a, twice), r), gravity)  # a xr - 0.0 is a xr

    def pairs(w, first):
        return vector(wide, [load(vecs, row(r, w, first + j)) for r in range(n) for j in (0, 1)])

    sp, sv, kp, kv = pairs(W_S, 0), pairs(W_S, 2), [pairs(W_F, 0)], [pairs(W_F, 2)]
    h_n = vector(narrow, [load(io, r * N_IO + IO_H) for r in range(n)])
    h = pick(h_n, twice)
    for stage in range(1, N_STAGES):
        pos = builder.fadd(sp, builder.fmul(h, tableau_sum(A[stage, :stage], kp)))
        kp.append(builder.fadd(sv, builder.fmul(h, tableau_sum(A[stage, :stage], kv))))
        kv.append(acceleration(pos))
    new_p = builder.fadd(sp, builder.fmul(h, tableau_sum(B, kp)))
    new_v = builder.fadd(sv, builder.fmul(h, tableau_sum(B, kv)))
    kp.append(new_v)
    kv.append(acceleration(new_p))
    # the error norm of each lane, its components summed in the order x, y, vx, vy
    zero = splat(narrow, 0.0)
    err5 = err3 = zero
    for old, new, ks in ((sp, new_p, kp), (sv, new_v, kv)):
        a_old, a_new = builder.call(fabs_w, [old]), builder.call(fabs_w, [new])
        biggest = builder.select(builder.fcmp_ordered(">", a_new, a_old), a_new, a_old)
        scale = builder.fadd(vector(wide, [atol] * (2 * n)),
                             builder.fmul(biggest, vector(wide, [rtol] * (2 * n))))
        q5 = builder.fdiv(tableau_sum(E5, ks), scale)
        q3 = builder.fdiv(tableau_sum(E3, ks), scale)
        q5, q3 = builder.fmul(q5, q5), builder.fmul(q3, q3)
        for half in (evens, odds):
            err5 = builder.fadd(err5, pick(q5, half))
            err3 = builder.fadd(err3, pick(q3, half))
    mixed = builder.fadd(err5, builder.fmul(splat(narrow, 0.01), err3))
    norm = builder.fdiv(builder.fmul(builder.call(fabs_n, [h_n]), err5),
                        builder.call(sqrt_n, [builder.fmul(mixed, splat(narrow, 4.0))]))
    both_zero = builder.and_(builder.fcmp_ordered("==", err5, zero),
                             builder.fcmp_ordered("==", err3, zero))
    err = builder.select(both_zero, zero, norm)
    for r in range(n):
        for j in (0, 1):
            builder.store(lane(new_p, 2 * r + j), at(vecs, row(r, W_S1, j)))
            builder.store(lane(new_v, 2 * r + j), at(vecs, row(r, W_S1, 2 + j)))
            builder.store(lane(kp[-1], 2 * r + j), at(vecs, row(r, W_F1, j)))
            builder.store(lane(kv[-1], 2 * r + j), at(vecs, row(r, W_F1, 2 + j)))
        builder.store(lane(err, r), at(io, r * N_IO + IO_ERR))

