"""simulate validates everything before the run starts."""

import numpy as np
import pytest

import torquelab as tl
from torquelab.control import Controller


@pytest.fixture(scope="module")
def planar2():
    return tl.robots.load("planar2")


class WrongShape(Controller):
    n_states = 0

    def controller(self, t, q, qd, ref, z):
        return np.zeros(3), np.zeros(0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(q0=[0.0]), r"q0: expected shape \(2,\)"),
        (dict(qd0=[0.0, np.nan]), "qd0: expected finite"),
        (dict(t_final=0.0), "t_final: expected a number > 0"),
        (dict(control_period=-1e-3), "control_period: expected a number > 0"),
        (dict(substeps=0), "substeps: expected an int >= 1"),
        (dict(output_period=0.1), "output_period: only for the continuous-time mode"),
        (dict(dt=0.1), r"unknown keyword argument\(s\) \['dt'\]"),
    ],
)
def test_bad_options(planar2, kwargs, match):
    args = {"t_final": 0.1, "q0": [0.0, 0.0], **kwargs}
    with pytest.raises(ValueError, match=match):
        tl.simulate(planar2, tl.control.PD(1.0, 1.0), tl.trajectory.Setpoint([0.0, 0.0]), **args)


def test_controller_for_another_robot_is_refused_before_the_run(planar2):
    puma = tl.robots.load("puma560")
    with pytest.raises(ValueError, match="controller: built for 6 joints, but the plant 'planar2' has 2"):
        tl.simulate(planar2, tl.control.PDGravity(puma, 1.0, 1.0), tl.trajectory.Setpoint([0.0, 0.0]), t_final=0.1, q0=[0, 0])
    with pytest.raises(ValueError, match="reference: has 6 joints"):
        tl.simulate(planar2, tl.control.PD(1.0, 1.0), tl.trajectory.Setpoint(np.zeros(6)), t_final=0.1, q0=[0, 0])


def test_wrong_controller_output_is_named(planar2):
    with pytest.raises(ValueError, match=r"controller: at t = 0 s WrongShape.controller\(...\) returned a bad output: u has shape \(3,\), expected \(2,\)"):
        tl.simulate(planar2, WrongShape(), tl.trajectory.Setpoint([0.0, 0.0]), t_final=0.1, q0=[0, 0])
    with pytest.raises(ValueError, match="controller: expected an object with n_states"):
        tl.simulate(planar2, object(), tl.trajectory.Setpoint([0.0, 0.0]), t_final=0.1, q0=[0, 0])
    with pytest.raises(ValueError, match="plant: expected a torquelab Robot"):
        tl.simulate("planar2", tl.control.PD(1.0, 1.0), tl.trajectory.Setpoint([0.0, 0.0]), t_final=0.1, q0=[0, 0])
