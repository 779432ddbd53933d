"""A sampled run that blows up under a PD-type law has a likely cause (issue 14): the sampling-stability check of
torquelab.analysis at the run's control period and q0, asked for by whoever wants it (analysis.likely_cause; the
experiment runner adds it to the message), computed from the Result and its spec (simulate never calls analysis)."""

import numpy as np
import pytest

import torquelab as tl
from torquelab.trajectory import Setpoint


@pytest.fixture(scope="module")
def bare_panda():
    # without the URDF's 12 N m effort limit, which turns joint 7's divergence into chatter
    return tl.robots.load("panda", limits=False)


def test_panda_pd_gravity_at_1_khz_blows_up_and_names_joint_7(bare_panda):
    q0 = bare_panda.poses["ready"]
    law = tl.control.PDGravity(bare_panda, kp=200.0, kd=20.0)
    res = tl.simulate(bare_panda, law, Setpoint(q0 + 0.1), t_final=0.5, q0=q0, control_period=1e-3)
    assert not res.success and res.status == 1
    assert res.t[-1] < 0.05  # it goes within tens of periods (about 10 ms here)
    assert res.message.startswith("blow-up between t = ") and "likely cause" not in res.message
    assert tl.analysis.likely_cause(res) == ("likely cause: joint 7 (panda_joint7): kd T / M_77 = 2.99 exceeds 2: "
                                             "lower kd or the control period")
    told = tl.analysis.with_likely_cause(res)
    assert told.message == res.message + "; " + tl.analysis.likely_cause(res)
    assert tl.analysis.likely_cause(res, controller=law, plant=bare_panda) == tl.analysis.likely_cause(res)
    # the check's verdict is the simulator's: at 2 kHz the same run settles
    fast = tl.simulate(bare_panda, law, Setpoint(q0 + 0.1), t_final=0.5, q0=q0, control_period=5e-4)
    assert fast.success and np.abs(fast.final_error).max() < 1e-2


def test_a_huge_proportional_gain_names_kp():
    robot = tl.robots.load("planar2")
    res = tl.simulate(robot, tl.control.PD(1e9, 1e3), Setpoint([0.3, 0.0]), t_final=0.1, q0=[0, 0])
    assert not res.success and res.status == 1
    assert "likely cause: joint 1 (joint1): kp T / kd = 1e+03 exceeds 2" in tl.analysis.likely_cause(res)


def test_a_law_the_check_does_not_cover_adds_no_cause():
    robot = tl.robots.load("pendulum")
    res = tl.simulate(robot, tl.control.ConstantTorque([1e7]), Setpoint([0.0]), t_final=0.1, q0=[0.0])
    assert not res.success and res.status == 1
    assert "likely cause" not in res.message and tl.analysis.likely_cause(res) == ""
