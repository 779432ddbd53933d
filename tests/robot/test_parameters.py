"""Linearity in the parameters: Y(q, qd, qdd) theta = u, and with_parameters."""

import numpy as np
import pytest

import torquelab as tl
from shared_helpers import ROBOT_NAMES, random_state

EXACT = 1e-9


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_regressor_times_parameters_is_inverse_dynamics(name, robot_cache):
    robot = robot_cache(name)
    theta = robot.parameters
    assert theta.shape == (13 * robot.n,) and len(robot.parameter_names) == theta.size
    rng = np.random.default_rng(20)
    for _ in range(3):
        q, qd, qdd = random_state(robot, rng)
        u = robot.inverse_dynamics(q, qd, qdd)
        np.testing.assert_allclose(robot.regressor(q, qd, qdd) @ theta, u, atol=EXACT * max(1, np.abs(u).max()))


def test_puma_motor_parameters_sit_in_theta():
    robot = tl.robots.load("puma560")
    theta = dict(zip(robot.parameter_names, robot.parameters))
    a = robot.actuators[1]
    assert theta["armature_joint2"] == pytest.approx(a.r**2 * a.J_m)
    assert theta["damping_joint2"] == pytest.approx(a.r**2 * (a.B_m + a.K_b * a.K_m / a.R))
    assert theta["m_joint2"] == pytest.approx(17.4)


def test_with_parameters_round_trips_and_perturbs():
    robot = tl.robots.load("puma560")
    same = robot.with_parameters(robot.parameters)
    rng = np.random.default_rng(21)
    q, qd, qdd = random_state(robot, rng)
    np.testing.assert_allclose(same.inverse_dynamics(q, qd, qdd), robot.inverse_dynamics(q, qd, qdd), atol=1e-10)
    # every parameter scaled by 1.2: the dynamics are linear in theta, so u scales by 1.2
    heavy = robot.with_parameters(1.2 * robot.parameters)
    np.testing.assert_allclose(heavy.inverse_dynamics(q, qd, qdd), 1.2 * robot.inverse_dynamics(q, qd, qdd), rtol=1e-10)
    np.testing.assert_allclose(heavy.damping, 1.2 * robot.damping, rtol=1e-12)
    # the voltage map stays that of the actuators
    np.testing.assert_allclose(heavy.voltage_to_torque(np.ones(6)), robot.voltage_to_torque(np.ones(6)))


def test_with_parameters_refuses_unphysical_theta():
    robot = tl.robots.load("planar2")
    theta = robot.parameters
    bad = theta.copy()
    bad[0] = -1.0
    with pytest.raises(ValueError, match=r"theta\[0\] \(m_joint1\): expected a mass >= 0"):
        robot.with_parameters(bad)
    bad = theta.copy()
    bad[9] = -5.0  # Izz of link 1
    with pytest.raises(ValueError, match="not positive semi-definite"):
        robot.with_parameters(bad)
    bad = theta.copy()
    bad[-1] = -0.1
    with pytest.raises(ValueError, match=r"coulomb_joint2\): expected >= 0"):
        robot.with_parameters(bad)
    with pytest.raises(ValueError, match=r"theta: expected shape \(26,\)"):
        robot.with_parameters(theta[:-1])
