"""analysis.lyapunov(result): one signature for every law, the law's own function (issue 19, item 7)."""

import numpy as np
import pytest

import torquelab as tl
from torquelab.analysis import computed_torque_lyapunov, lyapunov, pd_lyapunov
from torquelab.control import PD, ComputedTorque
from torquelab.trajectory import Setpoint


def test_it_picks_the_laws_own_function(robot_cache):
    robot = robot_cache("planar2")
    ref = Setpoint([0.4, 0.2])
    for law, direct in ((PD([100.0, 50.0], [20.0, 8.0]), lambda r: pd_lyapunov(r, robot, [100.0, 50.0])),
                        (ComputedTorque(robot, 100.0, 20.0), lambda r: computed_torque_lyapunov(r, 100.0, 20.0))):
        res = tl.simulate(robot, law, ref, t_final=0.3, q0=np.zeros(2))
        trace, units = lyapunov(res)  # law and plant rebuilt from res.spec
        np.testing.assert_array_equal(trace.V, direct(res).V)
        assert trace.name == direct(res).name and units
        given, _ = lyapunov(res, law=law, plant=robot)
        np.testing.assert_array_equal(given.V, trace.V)


def test_a_run_without_spec_needs_the_law(robot_cache):
    robot = robot_cache("planar2")
    res = tl.simulate(robot, PD(30.0, 5.0), Setpoint([0.4, 0.2]), t_final=0.05, q0=np.zeros(2))
    bare = tl.Result(**{**res.__dict__, "spec": None})
    with pytest.raises(ValueError, match="law: expected the law that ran; this Result has no spec"):
        lyapunov(bare)
    assert lyapunov(bare, law=PD(30.0, 5.0), plant=robot) is not None
