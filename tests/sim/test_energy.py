"""Energy under the default integrator (sampled-data, RK4, 1 ms).

A free robot conserves E = 1/2 qd' M qd + P(q). RK4's global error is
O(h^4); at h = 1 ms the measured drift of planar2 over 3 s is 1e-8 of the
energy scale (and 9e-5 at h = 10 ms, the h^4 law), so 1e-7 leaves a margin of
10 that a first- or second-order integrator (drift ~1e-3) would not meet.
"""

import numpy as np
import pytest

import torquelab as tl

ENERGY_TOL = 1e-7  # relative to the energy swing scale, see module docstring


def energies(robot, res):
    return np.array([robot.kinetic_energy(q, qd) + robot.potential_energy(q) for q, qd in zip(res.q, res.qd)])


@pytest.mark.parametrize("name, q0, qd0", [("planar2", [0.3, 1.0], [2.0, -3.0]), ("pendulum", [0.0], [1.0])])
def test_free_robot_conserves_energy(name, q0, qd0):
    robot = tl.robots.load(name)
    res = tl.simulate(robot, tl.control.ConstantTorque(np.zeros(robot.n)), tl.trajectory.Setpoint(np.zeros(robot.n)),
                      t_final=3.0, q0=q0, qd0=qd0)
    assert res.success, res.message
    E = energies(robot, res)
    scale = robot.kinetic_energy(q0, qd0) + np.ptp([robot.potential_energy(q) for q in res.q])
    assert np.abs(E - E[0]).max() <= ENERGY_TOL * scale
    assert np.ptp(res.q[:, 0]) > 0.5  # it really swung


def test_free_puma_conserves_energy_without_its_motors():
    robot = tl.robots.load("puma560", actuators=False)
    q0 = robot.poses["qn"]
    qd0 = np.array([0.5, -0.5, 1.0, 2.0, -1.0, 3.0])
    res = tl.simulate(robot, tl.control.ConstantTorque(np.zeros(6)), tl.trajectory.Setpoint(q0), t_final=1.0, q0=q0, qd0=qd0)
    E = energies(robot, res)
    scale = robot.kinetic_energy(q0, qd0) + np.ptp([robot.potential_energy(q) for q in res.q])
    assert np.abs(E - E[0]).max() <= ENERGY_TOL * scale


@pytest.mark.parametrize("name, q0, qd0", [("planar2", [0.3, 1.0], [2.0, -3.0]), ("puma560", [0.0, 0.5, -2.0, 0.0, 0.5, 0.0], [1.0, -1.0, 2.0, 3.0, -2.0, 4.0])])
def test_motor_damping_only_removes_energy(name, q0, qd0):
    """With the actuators' reflected damping B and V = 0, dE/dt = -qd' B qd <= 0."""
    robot = tl.robots.load(name, actuators=True)
    res = tl.simulate(robot, tl.control.ConstantTorque(np.zeros(robot.n)), tl.trajectory.Setpoint(q0), t_final=0.5, q0=q0, qd0=qd0)
    E = energies(robot, res)
    scale = robot.kinetic_energy(q0, qd0)
    assert np.all(np.diff(E) <= ENERGY_TOL * scale)
    assert E[-1] < E[0] - 0.1 * scale  # and it did lose energy
    # the loss is the damping's dissipation, integrated (trapezoid rule, O(h^2))
    power = np.einsum("ti,ij,tj->t", res.qd, robot.damping, res.qd)
    dissipated = np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(res.t))
    np.testing.assert_allclose(E[0] - E[-1], dissipated, rtol=1e-3)
