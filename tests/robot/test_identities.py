"""Identities every built-in robot must satisfy, each checked by an independent path."""

import numpy as np
import pinocchio as pin
import pytest

from shared_helpers import ROBOT_NAMES, random_state

# Central differences have truncation error O(h^2 |M'''|) and round-off
# O(eps |M| / h); h = 1e-5 balances them near 1e-10 for O(1) entries, so 1e-7
# (relative to the largest entry) leaves a wide margin.
FD_STEP = 1e-5
FD_TOL = 1e-7
EXACT = 1e-9


def mass_matrix_dot(robot, q, qd, h=FD_STEP):
    """d/dt M(q(t)) along qd, by central differences."""
    return (robot.mass_matrix(q + h * qd) - robot.mass_matrix(q - h * qd)) / (2 * h)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_mdot_minus_2c_is_skew_symmetric(name, robot_cache):
    robot = robot_cache(name)
    rng = np.random.default_rng(10)
    for _ in range(5):
        q, qd, _ = random_state(robot, rng)
        N = mass_matrix_dot(robot, q, qd) - 2 * robot.coriolis_matrix(q, qd)
        scale = max(1.0, np.abs(N).max())
        np.testing.assert_allclose(N + N.T, 0.0, atol=FD_TOL * scale)
        # and the Christoffel form specifically: Mdot = C + C^T
        C = robot.coriolis_matrix(q, qd)
        np.testing.assert_allclose(mass_matrix_dot(robot, q, qd), C + C.T, atol=FD_TOL * scale)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_coriolis_times_qd_equals_rnea_bias(name, robot_cache):
    """C qd = rnea(q, qd, 0) - rnea(q, 0, 0), computed with Pinocchio's RNEA directly."""
    robot = robot_cache(name)
    model = robot.pinocchio_model()
    data = model.createData()
    rng = np.random.default_rng(11)
    for _ in range(5):
        q, qd, _ = random_state(robot, rng)
        zero = np.zeros(robot.n)
        bias = pin.rnea(model, data, q, qd, zero) - pin.rnea(model, data, q, zero, zero)
        np.testing.assert_allclose(robot.coriolis_matrix(q, qd) @ qd, bias, atol=EXACT * max(1, np.abs(bias).max()))
        np.testing.assert_allclose(robot.gravity_torque(q), pin.rnea(model, data, q, zero, zero), atol=EXACT * 100)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_gravity_is_gradient_of_potential_energy(name, robot_cache):
    """g(q) = dP/dq: the sign convention 'u = g(q) holds the arm' follows from it."""
    robot = robot_cache(name)
    rng = np.random.default_rng(12)
    q, _, _ = random_state(robot, rng)
    h = FD_STEP
    grad = np.array([(robot.potential_energy(q + h * e) - robot.potential_energy(q - h * e)) / (2 * h) for e in np.eye(robot.n)])
    np.testing.assert_allclose(robot.gravity_torque(q), grad, atol=1e-6 * max(1, np.abs(grad).max()))


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_forward_and_inverse_dynamics_are_inverses(name, robot_cache):
    robot = robot_cache(name)
    rng = np.random.default_rng(13)
    for _ in range(3):
        q, qd, qdd = random_state(robot, rng)
        u = robot.inverse_dynamics(q, qd, qdd)
        np.testing.assert_allclose(robot.forward_dynamics(q, qd, u), qdd, atol=1e-8)
        # the equation of motion, term by term
        M, C, g = robot.mass_matrix(q), robot.coriolis_matrix(q, qd), robot.gravity_torque(q)
        expected = M @ qdd + C @ qd + robot.damping @ qd + robot.friction_torque(qd) + g
        np.testing.assert_allclose(u, expected, atol=EXACT * max(1, np.abs(u).max()))
        zdot = robot.state_derivative(0.0, np.concatenate([q, qd]), u)
        np.testing.assert_allclose(zdot, np.concatenate([qd, qdd]), atol=1e-8)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_mass_matrix_is_symmetric_positive_definite(name, robot_cache):
    robot = robot_cache(name)
    rng = np.random.default_rng(14)
    for _ in range(5):
        q, _, _ = random_state(robot, rng)
        M = robot.mass_matrix(q)
        assert M.shape == (robot.n, robot.n) and M.dtype == np.float64
        assert np.linalg.eigvalsh(M).min() > 0
        # column i of M is the torque for a unit acceleration of joint i at rest
        # (RNEA, a second path to CRBA's M), minus gravity; symmetry then is a real check
        zero = np.zeros(robot.n)
        cols = np.column_stack([robot.inverse_dynamics(q, zero, e) - robot.gravity_torque(q) for e in np.eye(robot.n)])
        np.testing.assert_allclose(cols, M, atol=EXACT * max(1, np.abs(M).max()))
        np.testing.assert_allclose(cols, cols.T, atol=EXACT * max(1, np.abs(M).max()))


def test_coulomb_friction_enters_inverse_dynamics_with_the_sign_of_qd():
    import torquelab as tl

    base = tl.robots.load("planar2")
    fc = np.array([0.7, 0.2])
    robot = tl.Robot(base.pinocchio_model(), joint_coulomb=fc, joint_viscous=[0.1, 0.3])
    q, qd, qdd = np.array([0.1, 0.2]), np.array([1.5, -0.4]), np.array([0.3, 0.1])
    np.testing.assert_allclose(robot.friction_torque(qd), [0.7, -0.2])
    np.testing.assert_allclose(robot.damping, np.diag([0.1, 0.3]))
    diff = robot.inverse_dynamics(q, qd, qdd) - base.inverse_dynamics(q, qd, qdd)
    np.testing.assert_allclose(diff, [0.1 * 1.5 + 0.7, 0.3 * -0.4 - 0.2], atol=EXACT)


def test_coulomb_friction_without_damping_is_felt_once():
    """Regression: with B = 0 the friction was subtracted from the caller's u in
    place, once per RK4 stage. Sampled and continuous runs must agree, and u must not change."""
    import torquelab as tl

    robot = tl.Robot(tl.robots.load("pendulum").pinocchio_model(), joint_coulomb=[2.0])
    u = np.array([1.0])
    robot.forward_dynamics([0.0], [1.0], u)
    assert u[0] == 1.0
    ref = tl.trajectory.Setpoint([0.0])
    sampled = tl.simulate(robot, tl.control.ConstantTorque([0.0]), ref, t_final=1.0, q0=[0.0], control_period=1e-3)
    cont = tl.simulate(robot, tl.control.ConstantTorque([0.0]), ref, t_final=1.0, q0=[0.0], control_period=None, rtol=1e-9)
    # sign(qd) is discontinuous, so RK4 and the adaptive solver differ at the stick instants; 1e-3 rad is far below
    # the 2 rad the bug produced
    np.testing.assert_allclose(sampled.q[-1], cont.q[-1], atol=1e-3)
    assert cont.q[-1, 0] < -1.0
