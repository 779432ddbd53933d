"""Shared fixtures and tolerances for the torquelab tests."""

import numpy as np
import pytest
from hypothesis import settings

import torquelab as tl
from shared_helpers import ROBOT_NAMES, random_state  # noqa: F401 - re-exported for older imports

# Property tests draw the same examples on every run (a CI failure is then
# reproducible, not luck), with no per-example deadline on a loaded 2-core machine.
settings.register_profile("torquelab", derandomize=True, deadline=None)
settings.load_profile("torquelab")

@pytest.fixture(scope="session")
def robot_cache():
    cache = {}

    def get(name, **options):
        key = (name, tuple(sorted(options.items())))
        if key not in cache:
            cache[key] = tl.robots.load(name, **options)
        return cache[key]

    return get
