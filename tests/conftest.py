"""Shared fixtures and tolerances for the torquelab tests."""

import numpy as np
import pytest
from hypothesis import settings

import torquelab as tl

# Property tests draw the same examples on every run (a CI failure is then
# reproducible, not luck), with no per-example deadline on a loaded 2-core machine.
settings.register_profile("torquelab", derandomize=True, deadline=None)
settings.load_profile("torquelab")

ROBOT_NAMES = tuple(tl.robots.names())


@pytest.fixture(scope="session")
def robot_cache():
    cache = {}

    def get(name, **options):
        key = (name, tuple(sorted(options.items())))
        if key not in cache:
            cache[key] = tl.robots.load(name, **options)
        return cache[key]

    return get


def random_state(robot, rng, scale=1.0):
    """A random (q, qd, qdd) inside the joint limits where the robot has them."""
    lo, hi = robot.position_limits
    lo = np.where(np.isfinite(lo), lo, -np.pi)
    hi = np.where(np.isfinite(hi), hi, np.pi)
    q = rng.uniform(lo, hi)
    return q, scale * rng.uniform(-1, 1, robot.n), scale * rng.uniform(-1, 1, robot.n)
