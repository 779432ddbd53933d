"""simulate_batch's memory: the estimate is not below what is measured, and a batch too large is
refused from its shapes before the per-rollout Python work (issue 20)."""

import time
import tracemalloc

import numpy as np
import pytest

import torquelab as tl
from torquelab.sim import batch_memory, simulate_batch

N_MEASURED = 5_000  # rollouts measured: enough that the per-rollout terms dominate (a few seconds)
# the estimate may exceed the measured peak by this factor at most: it stays an estimate, not a guess
MAX_OVERESTIMATE = 2.0

pytest.importorskip("numba")


@pytest.fixture(scope="module")
def setup():
    robot = tl.robots.load("planar2")
    law = tl.control.PD(20.0, 4.0)
    ref = tl.trajectory.Setpoint([0.2, 0.1])
    simulate_batch(robot, law, ref, q0s=np.zeros((2, 2)), t_final=0.01, keep="metrics")  # compile first
    return robot, law, ref


@pytest.mark.parametrize("keep", ["metrics", "decimate", "all"])
def test_the_estimate_is_not_below_the_measured_peak(setup, keep):
    robot, law, ref = setup
    extra = {"decimate": 5} if keep == "decimate" else {}
    q0s = np.zeros((N_MEASURED, 2))
    tracemalloc.start()
    simulate_batch(robot, law, ref, q0s=q0s, t_final=0.01, keep=keep, **extra)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    need = batch_memory(N_MEASURED, 2, 0.01, keep=keep, n_states=0, **extra)
    assert peak <= need <= MAX_OVERESTIMATE * peak, f"estimate {need / 2**20:.2f} MiB, measured {peak / 2**20:.2f} MiB"


def test_threads_count_their_scratch_logs():
    one = batch_memory(4, 2, 1.0, keep="metrics")
    four = batch_memory(4, 2, 1.0, keep="metrics", threads=4)
    assert four - one == 3 * 8 * 1001 * (7 * 2 + 1)


def test_ten_million_rows_are_refused_before_any_per_rollout_work(setup):
    robot, law, ref = setup
    q0s = np.zeros((10**7, 2))
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"keep: 10000000 rollouts of 11 samples would need [\d.]+ GiB \(at most 4 GiB\)"
                                         r"; use fewer rollouts per call"):
        simulate_batch(robot, law, ref, q0s=q0s, t_final=0.01, keep="metrics")
    assert time.perf_counter() - t0 < 10.0  # the Python loop over 10^7 rollouts took minutes before the check
