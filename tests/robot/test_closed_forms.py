"""Robot dynamics against closed forms and another engine.

planar2: Spong, Hutchinson & Vidyasagar, "Robot Modeling and Control", the
two-link planar elbow manipulator (ch. 6/7 in the 1st/2nd editions):

    d11 = m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos q2) + I1 + I2
    d12 = m2 (lc2^2 + l1 lc2 cos q2) + I2,   d22 = m2 lc2^2 + I2
    h = -m2 l1 lc2 sin q2
    C = [[h qd2, h (qd1 + qd2)], [-h qd1, 0]]
    g1 = (m1 lc1 + m2 l1) g cos q1 + m2 lc2 g cos(q1 + q2),  g2 = m2 lc2 g cos(q1 + q2)

puma560: Corke's Robotics Toolbox for Python 1.5.0 on the same parameters
(tests/data/corke_puma560.json, made by tests/data/make_corke_puma560.py).
"""

import json
import pathlib

import numpy as np
import pytest

import torquelab as tl

# Pinocchio and the closed forms are both exact; the difference is round-off
# on O(10) numbers.
EXACT = 1e-10
DATA = pathlib.Path(__file__).parent.parent / "data" / "corke_puma560.json"

M1 = M2 = 1.0
L1 = 1.0
LC1 = LC2 = 0.5
I1 = I2 = 1.0 / 12.0
G = 9.81


def planar2_closed_form(q, qd):
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    d11 = M1 * LC1**2 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2) + I1 + I2
    d12 = M2 * (LC2**2 + L1 * LC2 * c2) + I2
    d22 = M2 * LC2**2 + I2
    h = -M2 * L1 * LC2 * s2
    C = np.array([[h * qd[1], h * (qd[0] + qd[1])], [-h * qd[0], 0.0]])
    g12 = M2 * LC2 * G * np.cos(q[0] + q[1])
    g = np.array([(M1 * LC1 + M2 * L1) * G * np.cos(q[0]) + g12, g12])
    return np.array([[d11, d12], [d12, d22]]), C, g


def test_planar2_matches_spong_closed_form():
    robot = tl.robots.load("planar2")
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, qd = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3, 3, 2)
        M, C, g = planar2_closed_form(q, qd)
        np.testing.assert_allclose(robot.mass_matrix(q), M, atol=EXACT)
        np.testing.assert_allclose(robot.coriolis_matrix(q, qd), C, atol=EXACT)
        np.testing.assert_allclose(robot.gravity_torque(q), g, atol=EXACT)


def test_planar2_tool_pose_is_forward_kinematics():
    robot = tl.robots.load("planar2")
    q = np.array([0.4, -1.1])
    T = robot.frame_pose(q)
    x = np.cos(q[0]) + np.cos(q[0] + q[1])
    y = np.sin(q[0]) + np.sin(q[0] + q[1])
    np.testing.assert_allclose(T[:3, 3], [x, y, 0.0], atol=EXACT)
    np.testing.assert_allclose(T[:2, 0], [np.cos(q.sum()), np.sin(q.sum())], atol=EXACT)
    np.testing.assert_allclose(robot.frame_pose(q, "link1")[:2, 3], [np.cos(q[0]), np.sin(q[0])], atol=EXACT)


@pytest.mark.parametrize("pose", ["qz", "qr", "qs", "qn"])
def test_puma560_matches_corke_toolbox(pose):
    data = json.loads(DATA.read_text())
    ref = data["poses"][pose]
    robot = tl.robots.load("puma560")
    q = robot.poses[pose]
    np.testing.assert_allclose(q, ref["q"], atol=1e-15)
    np.testing.assert_allclose(robot.mass_matrix(q), ref["M"], atol=EXACT)
    np.testing.assert_allclose(robot.coriolis_matrix(q, data["qd"]), ref["C"], atol=EXACT)
    np.testing.assert_allclose(robot.gravity_torque(q), ref["g"], atol=EXACT)


def test_puma560_bare_arm_lacks_exactly_the_rotor_inertias():
    data = json.loads(DATA.read_text())
    with_motors = tl.robots.load("puma560")
    bare = tl.robots.load("puma560", actuators=False)
    # Corke's Jm and G, as published in the toolbox's Puma560.py
    jm = np.array([200e-6, 200e-6, 200e-6, 33e-6, 33e-6, 33e-6])
    gear = np.array([-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686])
    q = with_motors.poses["qn"]
    np.testing.assert_allclose(bare.mass_matrix(q), np.array(data["poses"]["qn"]["M"]) - np.diag(gear**2 * jm), atol=EXACT)
    np.testing.assert_allclose(bare.damping, 0.0)
    assert bare.actuators is None
    np.testing.assert_allclose(with_motors.rotor_inertia, np.diag(gear**2 * jm), rtol=1e-12)


def test_modified_dh_builds_the_same_arm_as_standard_dh():
    """planar2 written in Craig's convention: frames sit on the joints, so the
    centres of mass are +lc along x; one extra row-less tool offset a2."""
    std = tl.robots.load("planar2")
    rod = np.diag([0.0, I2, I2])
    mod = tl.robot.from_dh(
        [
            tl.DHLink(a=0.0, mass=M1, com=(LC1, 0, 0), inertia=rod),
            tl.DHLink(a=L1, mass=M2, com=(LC2, 0, 0), inertia=rod),
        ],
        convention="modified",
        gravity=(0, -G, 0),
        tool=np.array([[1, 0, 0, 1.0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
    )
    rng = np.random.default_rng(2)
    for _ in range(5):
        q, qd = rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2)
        np.testing.assert_allclose(mod.mass_matrix(q), std.mass_matrix(q), atol=EXACT)
        np.testing.assert_allclose(mod.coriolis_matrix(q, qd), std.coriolis_matrix(q, qd), atol=EXACT)
        np.testing.assert_allclose(mod.gravity_torque(q), std.gravity_torque(q), atol=EXACT)
        np.testing.assert_allclose(mod.frame_pose(q), std.frame_pose(q), atol=EXACT)


def test_prismatic_joint_carries_its_mass():
    """A vertical prismatic joint lifting m: g = m g0, M = m (standard DH, alpha = 0)."""
    robot = tl.robot.from_dh([tl.DHLink(joint="prismatic", mass=2.5)])
    np.testing.assert_allclose(robot.mass_matrix([0.3]), [[2.5]], atol=EXACT)
    np.testing.assert_allclose(robot.gravity_torque([0.3]), [2.5 * 9.81], atol=EXACT)
    np.testing.assert_allclose(robot.frame_pose([0.3])[:3, 3], [0, 0, 0.3], atol=EXACT)
