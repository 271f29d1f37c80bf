"""The stance steps of several runs at once (slipmj.analytic.lanes) are each run's own step."""

import numpy as np
from numba import njit

from slipmj.analytic.dynamics import N_PARAM, set_stance_params
from slipmj.analytic.integrator import WORK_ROWS, dop853_step
from slipmj.analytic.lanes import LANES, step_lanes
from slipmj.analytic.stance import IO_ERR, IO_H, N_IO, N_W, W_F, W_F1, W_S, W_S1


@njit
def _lanes_and_one_by_one(vecs, params, io, rtol, atol, skip=-1):
    """(the scalar step of each lane but ``skip``, the lanes' step) as (LANES, 9) arrays of the
    error norm, the new state and its derivative."""
    k = np.empty((WORK_ROWS, 4))
    alone = np.full((LANES, 9), np.nan)
    s1, f1 = np.empty(4), np.empty(4)
    for r in range(LANES):
        if r == skip:
            continue
        alone[r, 0] = dop853_step(vecs[r, W_S], vecs[r, W_F], io[r, IO_H], params[r], k, s1, f1,
                                  rtol, atol)
        alone[r, 1:5] = s1
        alone[r, 5:9] = f1
    step_lanes(vecs, params, io, rtol, atol)
    together = np.empty((LANES, 9))
    for r in range(LANES):
        together[r, 0] = io[r, IO_ERR]
        together[r, 1:5] = vecs[r, W_S1]
        together[r, 5:9] = vecs[r, W_F1]
    return alone, together


def _random_lanes(rng):
    vecs, params, io = np.zeros((LANES, N_W, 4)), np.zeros((LANES, N_PARAM)), np.zeros((LANES,
                                                                                       N_IO))
    for r in range(LANES):  # every lane its own state, step, spring, mass and foot
        vecs[r, W_S] = rng.uniform([-0.6, 0.5, -4.0, -4.0], [0.6, 1.2, 4.0, 4.0])
        vecs[r, W_F] = rng.uniform([-4.0, -4.0, -80.0, -80.0], [4.0, 4.0, 80.0, 80.0])
        io[r, IO_H] = 10.0 ** rng.uniform(-8.0, -1.5)
        set_stance_params(params[r], rng.uniform(40.0, 120.0), rng.uniform(1.0, 20.0),
                          rng.uniform(5e3, 4e4), rng.uniform(0.8, 1.2), rng.normal(0.0, 0.5),
                          rng.uniform(-0.1, 0.1))
    return vecs, params, io


def test_each_lane_is_its_own_scalar_step_to_the_bit():
    """Random states, step lengths, models and tolerances in every lane: the lanes' step
    gives each lane the error norm, state and derivative of the engine's scalar step."""
    rng = np.random.default_rng(8)
    for _ in range(600):
        vecs, params, io = _random_lanes(rng)
        rtol, atol = 10.0 ** rng.uniform(-13.0, -3.0), 10.0 ** rng.uniform(-13.0, 0.0)
        alone, together = _lanes_and_one_by_one(vecs, params, io, rtol, atol)
        assert alone.tobytes() == together.tobytes()


def test_a_lane_that_overflows_leaves_the_others_alone():
    """A lane whose run has overflowed (an infinite velocity: inf - inf in its sums) gives
    NaN, and the other lanes' steps are as they are."""
    rng = np.random.default_rng(9)
    vecs, params, io = _random_lanes(rng)
    vecs[3, W_S, 2] = np.inf
    alone, together = _lanes_and_one_by_one(vecs, params, io, 1e-12, 1e-12, skip=3)
    assert np.isnan(together[3]).any()
    others = [r for r in range(LANES) if r != 3]
    assert alone[others].tobytes() == together[others].tobytes()
    assert np.isfinite(together[others]).all()
