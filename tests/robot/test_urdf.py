"""URDF robots: locking joints, per-joint actuators, and the panda/ur5 library entries."""

import numpy as np
import pytest

import torquelab as tl

MOTOR = tl.Actuator(J_m=1e-5, B_m=1e-5, K_m=0.05, K_b=0.05, R=1.0, r=50.0)


@pytest.fixture(scope="module")
def panda_path():
    import os

    return os.path.join(tl.robots.example_robot_data_dir(), "panda_description", "urdf", "panda.urdf")


def test_panda_has_seven_arm_joints_with_fingers_locked():
    robot = tl.robots.load("panda")
    assert robot.n == 7
    assert all("finger" not in j for j in robot.joint_names)
    assert robot.tool_frame == "panda_hand"


def test_locking_joints_at_a_value_moves_their_mass(panda_path):
    closed = tl.robot.from_urdf(panda_path, locked_joints=["panda_finger_joint1", "panda_finger_joint2"])
    opened = tl.robot.from_urdf(panda_path, locked_joints={"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04})
    q = np.array([0.1, -0.3, 0.2, -1.5, 0.1, 1.2, 0.3])
    # same total mass, so gravity about the base barely changes, but the
    # fingers' inertia about joint 7 does (they sit further from its axis)
    assert opened.mass_matrix(q)[6, 6] > closed.mass_matrix(q)[6, 6]


def test_actuators_by_joint_name(panda_path):
    names = tl.robots.load("panda").joint_names
    robot = tl.robot.from_urdf(panda_path, locked_joints=["panda_finger_joint1", "panda_finger_joint2"], actuators={j: MOTOR for j in names})
    bare = tl.robots.load("panda")
    q = np.zeros(7)
    np.testing.assert_allclose(robot.mass_matrix(q) - bare.mass_matrix(q), np.diag([MOTOR.reflected_inertia] * 7), atol=1e-12)
    with pytest.raises(ValueError, match="missing"):
        tl.robot.from_urdf(panda_path, locked_joints=["panda_finger_joint1", "panda_finger_joint2"], actuators={names[0]: MOTOR})


def test_unknown_locked_joint_is_named(panda_path):
    with pytest.raises(ValueError, match=r"locked_joints: unknown joint name\(s\) \['finger'\]"):
        tl.robot.from_urdf(panda_path, locked_joints=["finger"])


def test_per_joint_friction_by_name_replaces_the_urdf_value_of_that_joint(panda_path):
    fingers = ["panda_finger_joint1", "panda_finger_joint2"]
    robot = tl.robot.from_urdf(panda_path, locked_joints=fingers, joint_viscous={"panda_joint2": 0.5})
    # joint 2 replaced, the others keep the file's damping="0.003"
    np.testing.assert_array_equal(np.diag(robot.damping), [0.003, 0.5, 0.003, 0.003, 0.003, 0.003, 0.003])
    bare = tl.robot.from_urdf(panda_path, locked_joints=fingers, joint_viscous={"panda_joint2": 0.5}, friction=False)
    assert bare.damping[1, 1] == 0.5 and bare.damping.sum() == 0.5
    with pytest.raises(ValueError, match="joint_viscous: unknown joint"):
        tl.robot.from_urdf(panda_path, joint_viscous={"nope": 1.0})


def test_ur5_tool_frame_and_jacobian_agree_with_finite_differences():
    robot = tl.robots.load("ur5")
    q = np.array([0.2, -1.0, 1.1, -0.4, 0.5, 0.3])
    J = robot.jacobian(q)
    h = 1e-6
    for i in range(robot.n):
        dq = np.zeros(6)
        dq[i] = h
        dp = (robot.frame_pose(q + dq)[:3, 3] - robot.frame_pose(q - dq)[:3, 3]) / (2 * h)
        np.testing.assert_allclose(J[:3, i], dp, atol=1e-8)


@pytest.mark.parametrize("name", ["ur5", "puma560", "panda"])
def test_jdot_qd_is_the_time_derivative_of_the_tool_velocity(name):
    """Along q(t) = q + t qd (so qdd = 0): d/dt (J(q(t)) qd) = Jdot qd, by central differences."""
    robot = tl.robots.load(name)
    rng = np.random.default_rng(7)
    q, qd = rng.uniform(-1, 1, robot.n), rng.uniform(-1, 1, robot.n)
    h = 1e-6
    for kind in ("local_world_aligned", "local", "world"):
        fd = (robot.jacobian(q + h * qd, kind=kind) @ qd - robot.jacobian(q - h * qd, kind=kind) @ qd) / (2 * h)
        np.testing.assert_allclose(robot.jacobian_dot_qd(q, qd, kind=kind), fd, atol=1e-7)
