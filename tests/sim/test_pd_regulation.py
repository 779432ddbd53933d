"""PD under gravity settles at the offset equilibrium predicts; PD + gravity removes it.

With u = -Kp e - Kd qd on M qdd + C qd + B qd + g = u, rest (qd = qdd = 0)
requires Kp e = -g(q_des + e). (The lecture writes K_P q~ = g(q): the sign is
a slip, since e = q - q_des and u must supply +g to hold the arm.)
"""

import numpy as np
from scipy.optimize import fsolve

import torquelab as tl

Q_DES = np.array([np.pi / 4, np.pi / 6])
KP = np.array([100.0, 50.0])
KD = np.array([20.0, 8.0])
# At t = 8 s the slowest closed-loop mode (about 2.5/s) has decayed by e^-20;
# what is left is RK4 and equilibrium-solver round-off.
SETTLED = 1e-6


def test_pd_settles_at_the_predicted_offset():
    robot = tl.robots.load("planar2")
    res = tl.simulate(robot, tl.control.PD(KP, KD), tl.trajectory.Setpoint(Q_DES), t_final=8.0, q0=[0.0, 0.0])
    offset = fsolve(lambda e: KP * e + robot.gravity_torque(Q_DES + e), np.zeros(2), xtol=1e-13)
    assert np.all(offset < -0.03)  # gravity pulls both links below the setpoint
    np.testing.assert_allclose(res.final_error, offset, atol=SETTLED)
    np.testing.assert_allclose(res.qd[-1], 0.0, atol=SETTLED)


def test_pd_with_gravity_compensation_removes_the_offset():
    robot = tl.robots.load("planar2")
    res = tl.simulate(robot, tl.control.PDGravity(robot, KP, KD), tl.trajectory.Setpoint(Q_DES), t_final=8.0, q0=[0.0, 0.0])
    np.testing.assert_allclose(res.final_error, 0.0, atol=SETTLED)


def test_gravity_compensation_from_a_wrong_model_leaves_the_mismatch_offset():
    """The controller holds its own model: with link masses 20 % low the
    residual is Kp e = g_model(q) - g_plant(q) at the new rest point."""
    plant = tl.robots.load("planar2")
    rod = np.diag([0.0, 1 / 12, 1 / 12])
    light = tl.robot.from_dh([tl.DHLink(a=1.0, mass=0.8, com=(-0.5, 0, 0), inertia=0.8 * rod)] * 2, gravity=(0, -9.81, 0))
    res = tl.simulate(plant, tl.control.PDGravity(light, KP, KD), tl.trajectory.Setpoint(Q_DES), t_final=8.0, q0=[0.0, 0.0])
    offset = fsolve(lambda e: KP * e + plant.gravity_torque(Q_DES + e) - light.gravity_torque(Q_DES + e), np.zeros(2), xtol=1e-13)
    np.testing.assert_allclose(res.final_error, offset, atol=SETTLED)
    assert np.abs(offset).max() > 0.01
