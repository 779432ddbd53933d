"""One control period for both sampled loops: the general loop is the compiled loop's own function, run by Python.

The general loop runs ``_compiled_loop._sampled_loop`` as Python, with
Pinocchio's plant step and a Python law and reference in place of the
compiled step and evaluator (``_compiled_loop.general_loop``); numba compiles
the same function for the fast path (``loop_for``). These tests pin that
construction and what comes with it on the general loop: a reference that
raises ends the run with its samples, and a watched run stops at the same
sample on both loops.
"""

import numpy as np
import pytest

import torquelab as tl
from torquelab.control import PD
from torquelab.experiment._wrappers import Monitor, StopRequest
from torquelab.sim import _compiled_loop

from shared_helpers import as_user_law as general


def test_the_general_loop_is_the_compiled_loops_function():
    """Same code object: the order of the period's operations cannot differ between the loops."""
    assert _compiled_loop.general_loop().__code__ is _compiled_loop._sampled_loop.__code__
    robot = tl.robots.load("planar2")
    res = tl.simulate(robot, PD(kp=30.0, kd=5.0), tl.trajectory.Setpoint([0.2, 0.1]), t_final=0.01, q0=[0, 0])
    assert res.path == "fast"
    loops = list(_compiled_loop._LOOPS.values())
    assert loops and all(loop.py_func is _compiled_loop._sampled_loop for loop in loops)
    # the general loop's plant step is Pinocchio's (the independent engine), the compiled one ours
    space = _compiled_loop.general_loop().__globals__
    assert space["rk4_hold"] is _compiled_loop._pinocchio_step
    assert _compiled_loop.rk4_hold is not _compiled_loop._pinocchio_step
    for shared in ("log_sample", "apply_command", "advance_state"):  # the same compiled operations on both loops
        assert space[shared] is getattr(_compiled_loop, shared)


class _Boom:
    """A user's reference that raises after t = 2 ms."""

    kind, n = "joint", 2

    def __call__(self, t):
        if t > 0.0025:
            raise RuntimeError("table lookup out of range")
        return tl.trajectory.Reference(np.full(2, 0.1), np.zeros(2), np.zeros(2))


def test_a_reference_that_raises_ends_the_run_with_its_samples():
    robot = tl.robots.load("planar2")
    res = tl.simulate(robot, PD(kp=30.0, kd=5.0), _Boom(), t_final=0.01, q0=[0.0, 0.0])
    assert res.path == "general" and res.status == 6 and not res.success
    assert len(res.t) == 4 and res.t[-1] == pytest.approx(0.003)
    assert res.message.startswith("reference _Boom raised RuntimeError at t = 0.003 s: table lookup out of range")
    assert np.isnan(res.u[-1]).all() and np.isfinite(res.u[:-1]).all() and np.isfinite(res.q).all()
    # the samples before it are the run's: the same as a run that ends just before
    short = tl.simulate(robot, PD(kp=30.0, kd=5.0), _Boom(), t_final=0.002, q0=[0.0, 0.0])
    np.testing.assert_array_equal(res.q[:3], short.q)
    # the continuous mode raises it as it was, saying when and whose
    with pytest.raises(RuntimeError, match="table lookup") as info:
        tl.simulate(robot, PD(kp=30.0, kd=5.0), _Boom(), t_final=0.01, q0=[0.0, 0.0], control_period=None)
    assert any("by its reference" in note for note in info.value.__notes__)


@pytest.mark.parametrize("stop_at", [0.0, 0.0371, 0.25])
def test_a_watched_run_stops_at_the_same_sample_on_both_loops(stop_at):
    """A stop asked for in a progress report (at the first report at or after stop_at) ends both loops at the same
    sample with the same samples: both run the watched law in the same pieces."""
    robot = tl.robots.load("planar2")
    ref = tl.trajectory.Setpoint([0.2, 0.1])
    runs = []
    for law in (PD(kp=30.0, kd=5.0), general(PD(kp=30.0, kd=5.0))):
        stop = StopRequest()
        seen = []

        def progress(t, stop=stop, seen=seen):
            seen.append(t)
            if t >= stop_at:
                stop.request()

        runs.append((tl.simulate(robot, Monitor(law, stop, progress=progress, step=0.01), ref, t_final=0.5,
                                 q0=[0.0, 0.0]), seen, stop.at))
    (fast, seen_f, at_f), (slow, seen_s, at_s) = runs
    assert fast.path == "fast" and slow.path == "general"
    assert seen_f == seen_s and at_f == at_s and len(fast.t) == len(slow.t) < 501
    assert np.isnan(fast.u[-1]).all() and np.isnan(slow.u[-1]).all()
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-12)  # round-off of the two engines (test_fast_path)
