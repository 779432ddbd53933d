"""The electromechanical model: motors and gears folded into M, B and u.

Hand derivation for one joint (armature inductance neglected, theta_m = r q):

    motor:  J_m thetaddot_m + B_m thetadot_m = K_m i - tau / r,   i = (V - K_b thetadot_m) / R
    link:   I_o qddot + m g lc cos q = tau

Eliminating tau and writing thetadot_m = r qdot:

    (I_o + r^2 J_m) qddot + r^2 (B_m + K_b K_m / R) qdot + m g lc cos q = r K_m / R V
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import torquelab as tl

EXACT = 1e-12

MOTOR = dict(J_m=3e-5, B_m=2e-5, K_m=0.06, K_b=0.06, R=1.5, r=-40.0, V_max=12.0)
I_O = 1.0 / 12.0 + 0.25  # rod about its end: I_cm + m lc^2
MGL = 1.0 * 9.81 * 0.5


def one_joint(**motor):
    act = tl.Actuator(**{**MOTOR, **motor})
    rod = np.diag([0.0, 1 / 12, 1 / 12])
    robot = tl.robot.from_dh([tl.DHLink(a=1.0, mass=1.0, com=(-0.5, 0, 0), inertia=rod)], gravity=(0, -9.81, 0), actuators=[act])
    return robot, act


def test_fold_in_matches_hand_derivation():
    robot, a = one_joint()
    r = a.r
    np.testing.assert_allclose(robot.mass_matrix([0.3]), [[I_O + r**2 * a.J_m]], rtol=EXACT)
    np.testing.assert_allclose(robot.damping, [[r**2 * (a.B_m + a.K_b * a.K_m / a.R)]], rtol=EXACT)
    np.testing.assert_allclose(robot.voltage_to_torque([2.0]), [r * a.K_m / a.R * 2.0], rtol=EXACT)
    np.testing.assert_allclose(robot.torque_to_voltage(robot.voltage_to_torque([2.0])), [2.0], rtol=EXACT)
    # stall torque bound from the voltage limit
    np.testing.assert_allclose(robot.torque_limits, [abs(r) * a.K_m / a.R * a.V_max], rtol=EXACT)


def test_folded_model_moves_like_the_motor_and_link_integrated_separately():
    """Simulate motor shaft and link as two bodies coupled through the gear
    torque, from the raw motor equations, and compare with the folded model."""
    robot, a = one_joint()
    V = 3.0

    def raw(t, y):
        q, qdot = y
        thetadot = a.r * qdot
        i = (V - a.K_b * thetadot) / a.R
        # unknowns qddot and tau: motor  J_m r qddot + tau / r = K_m i - B_m thetadot
        #                          link   I_O qddot - tau = -MGL cos q
        A = np.array([[a.J_m * a.r, 1.0 / a.r], [I_O, -1.0]])
        b = np.array([a.K_m * i - a.B_m * thetadot, -MGL * np.cos(q)])
        qddot, _tau = np.linalg.solve(A, b)
        return [qdot, qddot]

    t_eval = np.linspace(0, 0.5, 51)
    sol = solve_ivp(raw, (0, 0.5), [-0.2, 0.0], t_eval=t_eval, rtol=1e-11, atol=1e-12)

    def folded(t, y):
        return robot.state_derivative(t, y, robot.voltage_to_torque([V]))

    sol2 = solve_ivp(folded, (0, 0.5), [-0.2, 0.0], t_eval=t_eval, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(sol2.y, sol.y, atol=1e-8)
    assert np.ptp(sol.y[0]) > 0.05  # it really moved


@pytest.mark.parametrize(
    "field, value, match",
    [("R", 0.0, "R"), ("R", -1.0, "R"), ("r", 0.0, "r"), ("K_m", 0.0, "K_m"), ("J_m", -1e-5, "J_m"), ("V_max", -3.0, "V_max"), ("B_m", float("nan"), "B_m")],
)
def test_actuator_rejects_unphysical_values(field, value, match):
    with pytest.raises(ValueError, match=match):
        tl.Actuator(**{**MOTOR, field: value})


def test_robot_without_actuators_has_no_voltage_map():
    robot = tl.robots.load("planar2")
    assert robot.actuators is None
    with pytest.raises(ValueError, match="no actuators"):
        robot.voltage_to_torque([1.0, 1.0])


def test_actuators_must_match_the_joints():
    with pytest.raises(ValueError, match="actuators: expected 2"):
        tl.robot.from_dh([tl.DHLink(a=1.0), tl.DHLink(a=1.0)], actuators=[tl.Actuator(**MOTOR)])
