"""Computed torque with an exact model: the error obeys e'' + K1 e' + K0 e = 0.

The analytic solution per joint is x(t) = expm(A t) x0 with A = [[0, 1], [-K0, -K1]],
x = [e, edot] (an independent path: scipy's matrix exponential, no robot model).
"""

import numpy as np
import pytest
from shared_helpers import Wave
from scipy.linalg import expm

import torquelab as tl

# Continuous mode, rtol = 1e-10, atol = 1e-12 on states of size ~1 rad: each
# step's local error is ~1e-10, the error dynamics are stable so errors do not
# grow; 1e-8 rad leaves two orders of margin over the 5e-12 observed.
CONTINUOUS_TOL = 1e-8
# Sampled mode: the bound is computed from the run (see test below); the
# factor covers the curvature of the hold perturbation within one period.
HOLD_SAFETY = 1.25

E0, ED0 = 0.1, -0.2  # initial error and error rate of every joint


def _propagate(A, x0, dt, steps):
    """x(k dt) = expm(A dt)^k x0, k = 0..steps-1 (exact for the linear ODE, up to round-off)."""
    phi = expm(A * dt)
    out = np.empty((steps, 2))
    out[0] = x0
    for k in range(1, steps):
        out[k] = phi @ out[k - 1]
    return out


def _analytic(ct, t):
    """e(t) per joint on the uniform grid t; also the L1 norm of each joint's impulse response."""
    dt = t[1] - t[0]
    assert np.allclose(np.diff(t), dt)
    n = ct.n
    e = np.empty((t.shape[0], n))
    l1 = np.empty(n)
    for i in range(n):
        A = np.array([[0.0, 1.0], [-ct.kp[i], -ct.kd[i]]])
        e[:, i] = _propagate(A, [E0, ED0], dt, t.shape[0])[:, 0]
        h = _propagate(A, [0.0, 1.0], 1e-3, 3001)[:, 0]  # impulse response to t = 3 s (decayed by e^-20)
        l1[i] = np.trapezoid(np.abs(h), dx=1e-3)
    return e, l1


def _setup(robot_cache, name):
    robot = robot_cache(name)
    n = robot.n
    ref = Wave(0.5 * np.ones(n), 2.0 * np.ones(n), 0.3 * np.ones(n))
    # different omega and zeta per joint: under-, critically and over-damped
    ct = tl.control.ComputedTorque.from_bandwidth(robot, np.linspace(8.0, 12.0, n), np.linspace(0.7, 1.3, n))
    r0 = ref(0.0)
    return robot, ref, ct, r0.q + E0, r0.qd + ED0


@pytest.mark.parametrize("name", ["planar2", "puma560"])
def test_error_matches_linear_ode_continuous(robot_cache, name):
    robot, ref, ct, q0, qd0 = _setup(robot_cache, name)
    res = tl.simulate(robot, ct, ref, t_final=1.0, q0=q0, qd0=qd0, control_period=None, rtol=1e-10, atol=1e-12)
    assert res.success, res.message
    e_true, _ = _analytic(ct, res.t)
    assert np.abs(res.error - e_true).max() < CONTINUOUS_TOL


@pytest.mark.parametrize("name", ["planar2", "puma560"])
def test_error_matches_linear_ode_sampled_within_hold_bound(robot_cache, name):
    """With a zero-order hold, e'' + K1 e' + K0 e = w(t), w = qdd(t) - a_q(t).

    w = 0 at each control instant (the model is exact there) and grows within
    the period as the held torque goes stale; its largest value is at the end
    of a period, w(t_k+1-) = FD(q_k+1, qd_k+1, u_k) - a_q,k+1, computed from the
    logged samples. Each joint's error is then off the ODE solution by at most
    ||h_i||_1 sup|w_i|, h_i the joint's impulse response.
    """
    robot, ref, ct, q0, qd0 = _setup(robot_cache, name)
    res = tl.simulate(robot, ct, ref, t_final=1.0, q0=q0, qd0=qd0, control_period=1e-3)
    e_true, l1 = _analytic(ct, res.t)
    a_next = res.qdd_des[1:] - ct.kp * res.error[1:] - ct.kd * res.error_dot[1:]
    stale = np.array([robot.forward_dynamics(res.q[k + 1], res.qd[k + 1], res.u[k]) for k in range(len(res.t) - 1)])
    w_max = np.abs(stale - a_next).max(axis=0)
    deviation = np.abs(res.error - e_true).max(axis=0)
    assert np.all(deviation <= HOLD_SAFETY * l1 * w_max), (deviation, l1 * w_max)
    # and the hold matters: the sampled run is not the continuous one
    assert deviation.max() > 1e3 * CONTINUOUS_TOL


def test_from_bandwidth_is_the_critically_damped_rule(robot_cache):
    robot = robot_cache("planar2")
    ct = tl.control.ComputedTorque.from_bandwidth(robot, [4.0, 5.0])
    np.testing.assert_allclose(ct.kp, [16.0, 25.0])
    np.testing.assert_allclose(ct.kd, [8.0, 10.0])
    np.testing.assert_allclose(ct.zeta, 1.0)
    np.testing.assert_allclose(ct.omega, [4.0, 5.0])


def test_setpoint_response_is_critically_damped(robot_cache):
    """From rest at error e0: e(t) = e0 (1 + w t) exp(-w t) (book's closed form for zeta = 1)."""
    robot = robot_cache("planar2")
    w = 6.0
    ct = tl.control.ComputedTorque.from_bandwidth(robot, w)
    q_des = np.array([0.4, -0.3])
    res = tl.simulate(robot, ct, tl.trajectory.Setpoint(q_des), t_final=1.5, q0=q_des + 0.2,
                      control_period=None, rtol=1e-10, atol=1e-12)
    expected = 0.2 * (1 + w * res.t) * np.exp(-w * res.t)
    assert np.abs(res.error - expected[:, None]).max() < CONTINUOUS_TOL
    assert np.all(res.error >= -CONTINUOUS_TOL)  # no overshoot


def test_inner_loop_cancels_the_models_dynamics(robot_cache):
    """u = model.inverse_dynamics(q, qd, a_q), friction included."""
    robot = robot_cache("puma560")
    ct = tl.control.ComputedTorque(robot, kp=9.0, kd=6.0)
    rng = np.random.default_rng(3)
    q, qd, rq, rqd, rqdd = (rng.uniform(-1, 1, 6) for _ in range(5))
    u, z_dot = ct.controller(0.0, q, qd, tl.trajectory.Reference(rq, rqd, rqdd), np.zeros(0))
    a_q = rqdd - 9.0 * (q - rq) - 6.0 * (qd - rqd)
    np.testing.assert_allclose(u, robot.inverse_dynamics(q, qd, a_q), rtol=1e-12, atol=1e-12)
    assert z_dot.shape == (0,)
    tl.control.check_controller(ct, robot)


def test_wrong_model_breaks_the_linear_error_dynamics(robot_cache):
    """A 20 % heavier model: the error no longer follows the ODE (the test above can fail)."""
    robot, ref, ct, q0, qd0 = _setup(robot_cache, "planar2")
    theta = robot.parameters.copy()
    theta[: 10 * robot.n] *= 1.2
    wrong = tl.control.ComputedTorque(robot.with_parameters(theta), ct.kp, ct.kd)
    res = tl.simulate(robot, wrong, ref, t_final=1.0, q0=q0, qd0=qd0, control_period=None, rtol=1e-10, atol=1e-12)
    e_true, _ = _analytic(ct, res.t)
    assert np.abs(res.error - e_true).max() > 1e3 * CONTINUOUS_TOL


def test_computed_torque_cancels_viscous_and_coulomb_friction():
    """A plant with joint friction and an exact model: the error still obeys
    e'' + 2 w e' + w^2 e = 0, so e(t) = e0 (1 + w t) exp(-w t) from rest."""
    base = tl.robots.load("planar2")
    plant = tl.Robot(base.pinocchio_model(), joint_viscous=[0.8, 0.4], joint_coulomb=[1.5, 0.7])
    w = 6.0
    law = tl.control.ComputedTorque.from_bandwidth(plant, w)
    q_des = np.array([0.4, -0.3])
    res = tl.simulate(plant, law, tl.trajectory.Setpoint(q_des), t_final=1.5, q0=[0.0, 0.0], control_period=None,
                      rtol=1e-10, atol=1e-12)
    e0 = -q_des
    expected = e0[None, :] * ((1 + w * res.t) * np.exp(-w * res.t))[:, None]
    np.testing.assert_allclose(res.error, expected, atol=1e-7)
    # and without the friction in the model, the match is lost
    blind = tl.control.ComputedTorque.from_bandwidth(base, w)
    # (sampled mode: the adaptive solver grinds on the uncancelled Coulomb kink near rest)
    off = tl.simulate(plant, blind, tl.trajectory.Setpoint(q_des), t_final=1.5, q0=[0.0, 0.0])
    expected_off = e0[None, :] * ((1 + w * off.t) * np.exp(-w * off.t))[:, None]
    assert np.abs(off.error - expected_off).max() > 1e-2
