"""The public fast layer (Robot.kernel), one Robot check, consistent with_parameters, pickling and specs."""

import pickle

import numpy as np
import pytest

import torquelab as tl
from shared_helpers import ROBOT_NAMES, random_state

# The kernel calls the same Pinocchio algorithms as the checked methods, on the
# same numbers: results must agree to the last bit.
EXACT = 0.0
# Finite differences of size h have a truncation error O(h^2) relative to the
# scale of the quantity; h = 1e-6 gives ~1e-7 once round-off is counted.
FD_RTOL = 1e-6


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_kernel_equals_the_checked_methods(robot_cache, name):
    robot = robot_cache(name)
    k = robot.kernel()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, qd, qdd = random_state(robot, rng)
        u = robot.inverse_dynamics(q, qd, qdd)
        np.testing.assert_array_equal(k.mass(q), robot.mass_matrix(q))
        np.testing.assert_array_equal(k.coriolis(q, qd), robot.coriolis_matrix(q, qd))
        np.testing.assert_array_equal(k.gravity(q), robot.gravity_torque(q))
        np.testing.assert_array_equal(k.inverse(q, qd, qdd), u)
        np.testing.assert_array_equal(k.forward(q, qd, u), robot.forward_dynamics(q, qd, u))
        np.testing.assert_array_equal(k.regressor(q, qd, qdd), robot.regressor(q, qd, qdd))
        np.testing.assert_array_equal(k.bias(q, qd), robot.inverse_dynamics(q, qd, np.zeros(robot.n)))
        assert k.potential(q) == robot.potential_energy(q)
        pose, J, a = k.kinematics(q, qd, robot.frame_id())
        np.testing.assert_array_equal(pose, robot.frame_pose(q))
        np.testing.assert_allclose(J, robot.jacobian(q), rtol=0, atol=1e-15)
        np.testing.assert_allclose(a, robot.jacobian_dot_qd(q, qd), rtol=0, atol=1e-12 * max(1, np.abs(a).max()))


def test_mass_matrix_from_the_kernel_is_exactly_symmetric(robot_cache):
    """Pinocchio 4's crba fills both triangles; the kernel relies on it (no symmetrisation)."""
    for name in ROBOT_NAMES:
        robot = robot_cache(name)
        rng = np.random.default_rng(0)
        for _ in range(5):
            M = robot.kernel().mass(random_state(robot, rng)[0])
            np.testing.assert_array_equal(M, M.T)


def test_kinematics_is_one_consistent_pass_checked_by_finite_differences(robot_cache):
    robot = robot_cache("panda")
    k = robot.kernel()
    fid = robot.frame_id("panda_hand")
    rng = np.random.default_rng(1)
    q, qd, _ = random_state(robot, rng)
    pose, J, a = k.kinematics(q, qd, fid)
    h = 1e-6
    pose_p, J_p, _ = k.kinematics(q + h * qd, qd, fid)
    pose_m, J_m, _ = k.kinematics(q - h * qd, qd, fid)
    v = J @ qd  # linear velocity of the origin = d/dt of its position
    np.testing.assert_allclose((pose_p[:3, 3] - pose_m[:3, 3]) / (2 * h), v[:3], rtol=FD_RTOL, atol=1e-9)
    # Jdot qd = d/dt (J qd) at qdd = 0
    np.testing.assert_allclose((J_p @ qd - J_m @ qd) / (2 * h), a, rtol=FD_RTOL, atol=1e-8)


def test_kernel_results_do_not_change_when_the_next_call_runs(robot_cache):
    robot = robot_cache("puma560")
    k = robot.kernel()
    q1, q2 = robot.poses["qn"], robot.poses["qr"]
    M1, g1 = k.mass(q1), k.gravity(q1)
    pose1, J1, _ = k.kinematics(q1, np.ones(6), robot.frame_id())
    M1c, g1c, pose1c, J1c = M1.copy(), g1.copy(), pose1.copy(), J1.copy()
    k.mass(q2), k.gravity(q2), k.kinematics(q2, np.zeros(6), robot.frame_id())
    for a, b in ((M1, M1c), (g1, g1c), (pose1, pose1c), (J1, J1c)):
        np.testing.assert_array_equal(a, b)


def test_each_kernel_has_its_own_scratch(robot_cache):
    robot = robot_cache("planar2")
    a, b = robot.kernel(), robot.kernel()
    assert a._data is not b._data


def test_friction_and_damping_are_in_the_kernel():
    base = tl.robots.load("planar2")
    robot = tl.Robot(base.pinocchio_model(), joint_viscous=[0.3, 0.1], joint_coulomb=[0.5, 0.0])
    k = robot.kernel()
    q, qd, qdd = np.array([0.1, 0.2]), np.array([0.4, -0.3]), np.array([1.0, 2.0])
    rigid = base.inverse_dynamics(q, qd, qdd)
    np.testing.assert_allclose(k.inverse(q, qd, qdd), rigid + [0.3 * 0.4 + 0.5, 0.1 * -0.3], rtol=1e-14)
    np.testing.assert_allclose(k.forward(q, qd, k.inverse(q, qd, qdd)), qdd, rtol=1e-12)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_robot_pickles_and_comes_back_the_same(robot_cache, name):
    robot = robot_cache(name)
    back = pickle.loads(pickle.dumps(robot))
    assert back.name == robot.name and back.joint_names == robot.joint_names and dict(back.poses).keys() == robot.poses.keys()
    np.testing.assert_array_equal(back.parameters, robot.parameters)
    np.testing.assert_array_equal(back.torque_limits, robot.torque_limits)
    assert back.spec() == robot.spec()
    q = random_state(robot, np.random.default_rng(0))[0]
    np.testing.assert_array_equal(back.mass_matrix(q), robot.mass_matrix(q))


def test_controllers_and_kernels_pickle():
    robot = tl.robots.load("puma560")
    law = tl.control.ComputedTorque.from_bandwidth(robot, 10.0)
    back = pickle.loads(pickle.dumps(law))
    q = robot.poses["qn"]
    ref = tl.trajectory.Setpoint(robot.poses["qr"])(0.0)
    np.testing.assert_array_equal(back.controller(0.0, q, q, ref, np.zeros(0))[0], law.controller(0.0, q, q, ref, np.zeros(0))[0])
    k = pickle.loads(pickle.dumps(robot.kernel()))
    np.testing.assert_array_equal(k.gravity(q), robot.gravity_torque(q))


def test_with_parameters_moves_the_motors_with_the_armature():
    """Issue 7: doubling the first rotor inertia must change the actuator too (was M11 = 1.568, J_m unchanged)."""
    robot = tl.robots.load("puma560")
    theta = robot.parameters.copy()
    i = 10 * robot.n  # first armature entry
    theta[i] *= 2.0
    heavy = robot.with_parameters(theta)
    a0, a1 = robot.actuators[0], heavy.actuators[0]
    assert a1.reflected_inertia == pytest.approx(2 * a0.reflected_inertia, rel=1e-14)
    assert heavy.mass_matrix(robot.poses["qz"])[0, 0] - robot.mass_matrix(robot.poses["qz"])[0, 0] == \
        pytest.approx(a0.reflected_inertia, rel=1e-12)
    assert a1.voltage_gain == a0.voltage_gain and a1.V_max == a0.V_max
    np.testing.assert_allclose(heavy.parameters, theta, rtol=1e-14, atol=0)


@pytest.mark.parametrize("factor", [2.0, 0.5, 0.0])
def test_with_parameters_keeps_one_motor_description_for_damping(factor):
    """B up or down, even below the back-emf damping: the actuators plus the joint side equal the new B."""
    robot = tl.robots.load("planar2", actuators=True)
    theta = robot.parameters.copy()
    n = robot.n
    theta[11 * n : 12 * n] *= factor
    new = robot.with_parameters(theta)
    motors = np.array([a.reflected_damping for a in new.actuators])
    np.testing.assert_allclose(motors + new.joint_viscous, theta[11 * n : 12 * n], rtol=1e-14, atol=1e-18)
    np.testing.assert_allclose(np.diag(new.damping), theta[11 * n : 12 * n], rtol=1e-14, atol=1e-18)
    # and the robot is an ordinary one: with_actuators round-trips it
    again = new.with_actuators(new.actuators)
    np.testing.assert_allclose(again.parameters, new.parameters, rtol=1e-14, atol=1e-18)


def test_torque_driven_robot_keeps_armature_and_damping_on_the_joint_side():
    robot = tl.robots.load("planar2")
    theta = robot.parameters.copy()
    theta[20:22] = [0.1, 0.2]
    theta[22:24] = [0.3, 0.4]
    new = robot.with_parameters(theta)
    np.testing.assert_array_equal(new.joint_armature, [0.1, 0.2])
    np.testing.assert_array_equal(new.joint_viscous, [0.3, 0.4])
    np.testing.assert_array_equal(new.parameters, theta)


def test_check_robot_is_the_one_check():
    with pytest.raises(ValueError, match="plant: expected a torquelab Robot, got str"):
        tl.robot.check_robot("planar2", "plant")
    for call in (lambda: tl.control.PDGravity("x", 1.0, 1.0), lambda: tl.control.ComputedTorque(3, 1.0, 1.0),
                 lambda: tl.analysis.check_properties(None),
                 lambda: tl.analysis.pd_equilibrium(object(), 1.0, [0.0])):
        with pytest.raises(ValueError, match="expected a torquelab Robot"):
            call()


@pytest.mark.parametrize("build", [
    lambda: tl.robots.load("puma560"),
    lambda: tl.robots.load("planar2", actuators=True),
    lambda: tl.robots.load("panda"),
    lambda: tl.robot.from_dh([tl.DHLink(a=1.0, mass=2.0, com=(-0.5, 0, 0), inertia=np.diag([0, 0.1, 0.1]))] * 2,
                             gravity=(0, -9.81, 0), joint_viscous=[0.1, 0.2], name="two"),
    lambda: tl.robots.load("puma560").with_parameters(tl.robots.load("puma560").parameters * 1.1),
    lambda: tl.robots.load("planar2").with_actuators([tl.Actuator(J_m=1e-4, B_m=0, K_m=0.1, K_b=0.1, R=1, r=20)] * 2),
])
def test_spec_rebuilds_the_robot(build):
    import json

    robot = build()
    spec = json.loads(json.dumps(robot.spec()))  # plain JSON
    back = tl.Robot.from_spec(spec)
    np.testing.assert_array_equal(back.parameters, robot.parameters)
    np.testing.assert_array_equal(back.torque_limits, robot.torque_limits)
    assert back.name == robot.name and back.joint_names == robot.joint_names
    assert (back.actuators is None) == (robot.actuators is None)
    q = random_state(robot, np.random.default_rng(2))[0]
    np.testing.assert_array_equal(back.mass_matrix(q), robot.mass_matrix(q))


def test_a_bare_pinocchio_robot_has_no_spec():
    robot = tl.Robot(tl.robots.load("planar2").pinocchio_model())
    assert robot.spec() is None


@pytest.mark.parametrize("spec, match", [
    (None, "spec: expected a mapping"),
    ({"source": {"library": "nope"}}, "name: expected one of"),
    ({"source": {"python": "__import__('os')"}}, "spec.source: expected one of"),
    ({"source": {"library": "planar2"}, "modified": {"rigid": [1.0]}}, "spec.modified.rigid: expected shape"),
])
def test_bad_robot_specs_are_refused(spec, match):
    with pytest.raises(ValueError, match=match):
        tl.Robot.from_spec(spec)


def test_an_unknown_pose_names_the_robot_and_its_poses(robot_cache):
    robot = robot_cache("puma560")
    with pytest.raises(KeyError, match=r"poses: robot 'puma560' has no pose 'Up'; its poses are \['qn', 'qr', 'qs', 'qz'\]"):
        robot.poses["Up"]
    assert sorted(robot.poses) == ["qn", "qr", "qs", "qz"] and "qn" in robot.poses


def test_fast_layer_values_are_read_only(robot_cache):
    robot = robot_cache("puma560")
    for arr in (robot.torque_limits, robot.voltage_gain, robot.velocity_limits):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 1.0
    assert robot.torque_limit_kinds == ("voltage",) * 6


def test_actuator_reports_which_limit_binds():
    a = tl.Actuator(J_m=1e-4, B_m=0, K_m=0.1, K_b=0.1, R=1.0, r=10.0, V_max=24.0, i_max=5.0, tau_max=4.0)
    assert a.binding_limit() == (4.0, "torque")
    b = tl.Actuator(J_m=1e-4, B_m=0, K_m=0.1, K_b=0.1, R=1.0, r=10.0, V_max=24.0, i_max=5.0)
    assert b.binding_limit() == (5.0, "current")  # |r| K_m i_max = 5 < r K_m / R V_max = 24
    assert tl.Actuator(J_m=0, B_m=0, K_m=1, K_b=1, R=1, r=1).binding_limit() == (np.inf, "none")


def test_dh_inertia_by_name_or_tensor_never_six_bare_numbers():
    """Issue 7: DHLink took six numbers in Corke's order while parameters use Pinocchio's: one way only."""
    tensor = np.array([[0.3, 0.01, 0.02], [0.01, 0.4, 0.03], [0.02, 0.03, 0.5]])
    named = tl.DHLink(mass=1.0, inertia={"Ixx": 0.3, "Iyy": 0.4, "Izz": 0.5, "Ixy": 0.01, "Ixz": 0.02, "Iyz": 0.03})
    np.testing.assert_array_equal(named.inertia, tl.DHLink(mass=1.0, inertia=tensor).inertia)
    with pytest.raises(ValueError, match="inertia: six numbers are ambiguous"):
        tl.DHLink(mass=1.0, inertia=[0.3, 0.4, 0.5, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"inertia: unknown entries \['Iyx'\]"):
        tl.DHLink(mass=1.0, inertia={"Iyx": 0.1})


def test_with_parameters_checks_the_mass_matrix_like_the_builders():
    panda = tl.robots.load("panda")
    with pytest.raises(ValueError, match="theta: the mass matrix M at the zero configuration"):
        panda.with_parameters(np.zeros(91))
    with pytest.raises(ValueError, match="theta: the mass matrix M at the zero configuration is not finite"):
        panda.with_parameters(panda.parameters * 1e300)


def test_a_one_joint_robot_keeps_the_documented_shapes():
    """eigenpy turns (6, 1) and (1, 10) matrices into vectors: the fast layer must not."""
    r = tl.robots.load("pendulum")
    k = r.kernel()
    q = np.array([0.3])
    assert r.jacobian(q).shape == (6, 1) and k.frame_jacobian(q, r.frame_id()).shape == (6, 1)
    assert k.kinematics(q, q, r.frame_id())[1].shape == (6, 1)
    assert k.rigid_regressor(q, q, q).shape == (1, 10) and r.regressor(q, q, q).shape == (1, 13)


def test_the_kernel_refuses_a_frame_index_out_of_range():
    r = tl.robots.load("planar2")
    with pytest.raises(ValueError, match="frame_id: expected an index from Robot.frame_id"):
        r.kernel().kinematics(np.zeros(2), np.zeros(2), 10**6)


def test_a_modified_spec_must_be_complete():
    spec = tl.robots.load("panda").with_parameters(tl.robots.load("panda").parameters).spec()
    del spec["modified"]["joint_viscous"]
    with pytest.raises(ValueError, match=r"spec.modified: missing entries \['joint_viscous'\]"):
        tl.Robot.from_spec(spec)
