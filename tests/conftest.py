"""Shared fixtures: the paper's reference gait and its analytic run."""

from __future__ import annotations

import pytest

from slipmj import GaitInit, simulate

REFERENCE_GAIT = dict(speed=1.2, vy0=0.8, attack_deg=82.0, phi0=0.2, lp0=0.15)


@pytest.fixture(scope="session")
def reference_init() -> GaitInit:
    return GaitInit(**REFERENCE_GAIT)


@pytest.fixture(scope="session")
def reference_run(reference_init):
    """The 1-step gait, 100 steps, sampled every ms (shared by several tests)."""
    return simulate(reference_init, sample_dt=1e-3)
