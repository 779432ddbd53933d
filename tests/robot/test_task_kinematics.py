"""Jacobians in the book's words, Euler angles, manipulability and IK, against independent paths.

Independent paths: central finite differences of frame_pose (position, and the
rotation through the SO(3) log), of rotation_to_euler along a motion, and of
J(q(t)) qd(t); the Euler-angle rotation from three elementary rotations built
here; IK checked by the pose it reaches, not by its own residual.
"""

import numpy as np
import pinocchio as pin
import pytest

import torquelab as tl
from torquelab.robot import (
    EULER_CONVENTIONS,
    euler_motion,
    euler_rate_matrix,
    euler_to_rotation,
    rotation_angle,
    rotation_exp,
    rotation_log,
    rotation_to_euler,
)

ARMS = ("puma560", "ur5", "panda")
H = 1e-6  # central-difference step: truncation ~h^2 |f'''| ~ 1e-12, round-off ~1e-16/h ~ 1e-10
FD_TOL = 1e-6  # on Jacobian entries of size ~1: four orders above both error sources
H_DOT = 1e-5  # for the second-derivative quantities (Jdot qd, phi''): round-off ~1e-16/h^2 scale of J ~ 1e-11
FD_DOT_TOL = 1e-5
ROUND_TRIP = 1e-12  # euler -> R -> euler -> R: a few ulps of trigonometric functions


def _rot(axis, a):
    c, s = np.cos(a), np.sin(a)
    return {"X": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "Y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "Z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def _random_q(robot, rng):
    lo, hi = robot.position_limits
    return rng.uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi))


def _wrap(x):
    return np.mod(x + np.pi, 2 * np.pi) - np.pi


def _nonsingular_q(robot, rng, convention, margin=0.2):
    """A random q whose tool orientation is at least ``margin`` (|det T|) from the Euler singularity."""
    for _ in range(100):
        q = _random_q(robot, rng)
        angles = rotation_to_euler(robot.frame_pose(q)[:3, :3], convention)
        if abs(np.linalg.det(euler_rate_matrix(angles, convention))) > margin:
            return q
    raise AssertionError("no non-singular configuration found")


# ------------------------------------------------------------------ rotations
@pytest.mark.parametrize("convention", EULER_CONVENTIONS)
def test_euler_angles_are_rotations_about_the_moving_axes(convention):
    rng = np.random.default_rng(1)
    for _ in range(50):
        a = rng.uniform(-3, 3, 3)
        R = _rot(convention[0], a[0]) @ _rot(convention[1], a[1]) @ _rot(convention[2], a[2])
        assert np.allclose(euler_to_rotation(a, convention), R, atol=ROUND_TRIP)
        back = rotation_to_euler(R, convention)
        assert np.allclose(euler_to_rotation(back, convention), R, atol=ROUND_TRIP)


@pytest.mark.parametrize("convention", EULER_CONVENTIONS)
def test_euler_conversion_at_gimbal_lock_returns_a_valid_decomposition(convention):
    middle = 0.0 if convention == "ZYZ" else np.pi / 2
    for first, last in [(0.3, 0.0), (0.3, 0.5), (-2.0, 1.0)]:
        R = euler_to_rotation([first, middle, last], convention)
        back = rotation_to_euler(R, convention)
        assert back[2] == 0.0
        assert np.allclose(euler_to_rotation(back, convention), R, atol=1e-9)


@pytest.mark.parametrize("convention", EULER_CONVENTIONS)
def test_euler_rates_and_accelerations_match_finite_differences(convention):
    """omega = T phi' and phi'' = T^-1 (omega' - Tdot phi') along phi(t) = a + b t + c t^2 / 2."""
    rng = np.random.default_rng(2)
    middle = (0.2, 2.9) if convention == "ZYZ" else (-1.3, 1.3)  # rotation_to_euler's range, off the singularity
    for _ in range(10):
        a, b, c = rng.uniform(-3, 3, 3), rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        a[1] = rng.uniform(*middle)

        def R(t):
            return euler_to_rotation(a + b * t + 0.5 * c * t * t, convention)

        def omega(t, h=1e-5):  # world angular velocity by the SO(3) log of R(t+h) R(t-h)'
            return rotation_log(R(t + h) @ R(t - h).T) / (2 * h)

        w = omega(0.0)
        assert np.allclose(euler_rate_matrix(a, convention) @ b, w, atol=FD_TOL)
        # nested differences: the outer step 1e-3 keeps round-off (1e-11 / 1e-3) and truncation (1e-6) small
        wd = (omega(1e-3) - omega(-1e-3)) / 2e-3
        angles, rates, acc = euler_motion(R(0.0), w, wd, convention)
        assert np.allclose(rates, b, atol=FD_DOT_TOL)
        assert np.allclose(acc, c, atol=FD_DOT_TOL)


def test_log_exp_and_angle():
    rng = np.random.default_rng(3)
    for _ in range(20):
        w = rng.uniform(-1, 1, 3)
        w *= rng.uniform(0, np.pi - 1e-3) / np.linalg.norm(w)
        R = rotation_exp(w)
        assert np.allclose(rotation_log(R), w, atol=1e-10)
        assert rotation_angle(np.eye(3), R) == pytest.approx(np.linalg.norm(w), abs=1e-12)
    # near the identity and near a half turn the angle stays accurate (no acos of the trace)
    assert rotation_angle(np.eye(3), rotation_exp([1e-9, 0, 0])) == pytest.approx(1e-9, rel=1e-6)
    assert rotation_angle(np.eye(3), rotation_exp([np.pi - 1e-7, 0, 0])) == pytest.approx(np.pi - 1e-7, abs=1e-9)


# ------------------------------------------------------------------ Jacobians
def _fd_geometric(robot, q):
    n = robot.n
    J = np.empty((6, n))
    for i in range(n):
        dq = np.zeros(n)
        dq[i] = H
        Tp, Tm = robot.frame_pose(q + dq), robot.frame_pose(q - dq)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * H)
        J[3:, i] = pin.log3(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * H)
    return J


@pytest.mark.parametrize("name", ARMS)
def test_geometric_jacobian_is_the_derivative_of_frame_pose(robot_cache, name):
    robot = robot_cache(name)
    rng = np.random.default_rng(4)
    for _ in range(3):
        q = _random_q(robot, rng)
        J = robot.jacobian(q, kind="geometric")
        assert np.allclose(J, _fd_geometric(robot, q), atol=FD_TOL)
        assert np.array_equal(J, robot.jacobian(q, kind="local_world_aligned"))


@pytest.mark.parametrize("convention", EULER_CONVENTIONS)
@pytest.mark.parametrize("name", ARMS)
def test_analytic_jacobian_is_the_derivative_of_the_euler_angles(robot_cache, name, convention):
    robot = robot_cache(name)
    rng = np.random.default_rng(5)
    for _ in range(2):
        q = _nonsingular_q(robot, rng, convention)
        Ja = robot.jacobian(q, kind="analytic", euler=convention)
        n = robot.n
        fd = np.empty((6, n))
        for i in range(n):
            dq = np.zeros(n)
            dq[i] = H
            Tp, Tm = robot.frame_pose(q + dq), robot.frame_pose(q - dq)
            fd[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * H)
            fd[3:, i] = _wrap(rotation_to_euler(Tp[:3, :3], convention) - rotation_to_euler(Tm[:3, :3], convention)) / (2 * H)
        assert np.allclose(Ja, fd, atol=FD_TOL)
        if convention == "ZYX":  # the default
            assert np.array_equal(Ja, robot.jacobian(q, kind="analytic"))


@pytest.mark.parametrize("name", ARMS)
def test_jacobian_dot_qd_is_the_derivative_of_J_qd_along_the_motion(robot_cache, name):
    """d/dt (J(q(t)) qd(t)) at t = 0 along q(t) = q + qd t (qdd = 0), both kinds, every convention."""
    robot = robot_cache(name)
    rng = np.random.default_rng(6)
    for convention in (None,) + EULER_CONVENTIONS:
        q = _random_q(robot, rng) if convention is None else _nonsingular_q(robot, rng, convention)
        qd = rng.uniform(-1, 1, robot.n)
        kind = "geometric" if convention is None else "analytic"
        options = {} if convention is None else {"euler": convention}

        def Jqd(t):
            return robot.jacobian(q + qd * t, kind=kind, **options) @ qd

        fd = (Jqd(H_DOT) - Jqd(-H_DOT)) / (2 * H_DOT)
        assert np.allclose(robot.jacobian_dot_qd(q, qd, kind=kind, **options), fd, atol=FD_DOT_TOL), convention


def test_analytic_jacobian_refuses_the_representation_singularity(robot_cache):
    """ur5 with its tool pointing straight up: R = I is ZYZ's theta = 0, where T(phi) is singular."""
    robot = robot_cache("ur5")
    q_guess = np.array([0.0, -1.3, 1.2, -1.5, -1.5, 0.0])
    target = robot.frame_pose(q_guess)
    target[:3, :3] = np.eye(3)
    ik = robot.inverse_kinematics(target, q_guess)
    assert ik.converged, ik.message
    with pytest.raises(ValueError, match="singularity.*ZYZ|ZYZ.*singularity"):
        robot.jacobian(ik.q, kind="analytic", euler="ZYZ")
    with pytest.raises(ValueError, match="singularity"):
        robot.jacobian_dot_qd(ik.q, np.ones(6), kind="analytic", euler="ZYZ")
    assert np.all(np.isfinite(robot.jacobian(ik.q, kind="analytic", euler="ZYX")))  # another convention is fine


def test_manipulability_and_smallest_singular_value(robot_cache):
    robot = robot_cache("puma560")
    q = np.array([0.1, 0.6, -2.8, 0.3, 0.5, 0.2])
    J = robot.jacobian(q, kind="geometric")
    s = np.linalg.svd(J, compute_uv=False)
    assert robot.manipulability(q) == pytest.approx(np.sqrt(np.linalg.det(J @ J.T)), rel=1e-10)
    assert robot.smallest_singular_value(q) == pytest.approx(s[-1], rel=1e-12)
    assert robot.smallest_singular_value(q, position_only=True) == pytest.approx(
        np.linalg.svd(J[:3], compute_uv=False)[-1], rel=1e-12)
    wrist = q.copy()
    wrist[4] = 0.0  # axes 4 and 6 line up: the wrist singularity
    assert robot.smallest_singular_value(wrist) < 1e-12
    assert robot.manipulability(wrist) < 1e-12
    planar = robot_cache("planar2")
    assert planar.smallest_singular_value(planar.poses["up"]) == 0.0  # 2 joints, 6 rows


def test_reach_bounds_every_position(robot_cache):
    rng = np.random.default_rng(7)
    for name in ARMS:
        robot = robot_cache(name)
        center, radius = robot.reach()
        dist = max(np.linalg.norm(robot.frame_pose(_random_q(robot, rng))[:3, 3] - center) for _ in range(200))
        assert dist <= radius
        assert dist > 0.5 * radius  # not a vacuous bound


# ------------------------------------------------------------------ IK
IK_TOL = 1e-9  # m and rad: the solver's default tolerance


@pytest.mark.parametrize("name", ARMS)
def test_ik_reaches_random_reachable_poses_from_nearby_guesses(robot_cache, name):
    robot = robot_cache(name)
    lo, hi = robot.position_limits
    rng = np.random.default_rng(8)
    for _ in range(10):
        q_true = _random_q(robot, rng)
        target = robot.frame_pose(q_true)
        sol = robot.inverse_kinematics(target, np.clip(q_true + rng.uniform(-0.3, 0.3, robot.n), lo, hi))
        assert sol.converged, sol.message
        reached = robot.frame_pose(sol.q)  # checked independently of the solver's residual
        assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < IK_TOL
        assert rotation_angle(reached[:3, :3], target[:3, :3]) < IK_TOL
        assert np.all(sol.q >= lo) and np.all(sol.q <= hi)
        pos = robot.inverse_kinematics(target, q_true + 0.2, position_only=True)
        assert pos.converged and np.linalg.norm(robot.frame_pose(pos.q)[:3, 3] - target[:3, 3]) < IK_TOL


@pytest.mark.parametrize("name", ARMS)
def test_ik_reports_an_unreachable_pose(robot_cache, name):
    robot = robot_cache(name)
    q = robot.poses[next(iter(robot.poses))]
    far = robot.frame_pose(q)
    far[:3, 3] += [3.0, 0.0, 0.0]
    sol = robot.inverse_kinematics(far, q, max_iterations=100)
    assert not sol.converged and sol.iterations == 0 and sol.message.startswith("out of reach")
    assert sol.position_error > 1.0 and np.all(np.isfinite(sol.q))
    # inside the reach ball (a bound) but beyond the arm: the iteration itself finds no way
    center, radius = robot.reach()
    near = robot.frame_pose(q)
    away = near[:3, 3] - center
    near[:3, 3] = center + 0.97 * radius * away / np.linalg.norm(away)
    sol = robot.inverse_kinematics(near, q, max_iterations=100)
    assert not sol.converged and sol.position_error > 0.1 and sol.message.startswith("stalled")
    huge = robot.frame_pose(q)
    huge[0, 3] = 1e300  # no overflow on the way to the answer
    with np.errstate(all="raise"):
        assert not robot.inverse_kinematics(huge, q).converged


def test_ik_respects_joint_limits(robot_cache):
    """panda's joint 4 must stay below -0.0698 rad: a target that needs it positive is not reached."""
    robot = robot_cache("panda")
    q = np.array(robot.poses["ready"], dtype=float)
    lo, hi = robot.position_limits
    outside = q.copy()
    outside[3] = 0.5  # beyond the upper limit -0.0698
    target = robot.frame_pose(outside)
    sol = robot.inverse_kinematics(target, q, position_only=False, max_iterations=100)
    assert np.all(sol.q >= lo) and np.all(sol.q <= hi)


# ------------------------------------------------------------------ bad input
def test_bad_input_names_the_argument(robot_cache):
    robot = robot_cache("ur5")
    q = np.zeros(6)
    with pytest.raises(ValueError, match=r"frame: expected one of the robot's frames \[.*tool0"):
        robot.jacobian(q, "no_such_frame", kind="geometric")
    with pytest.raises(ValueError, match="euler: expected one of"):
        robot.jacobian(q, kind="analytic", euler="ZZZ")
    with pytest.raises(ValueError, match="euler: only for kind='analytic'"):
        robot.jacobian(q, kind="geometric", euler="ZYX")
    with pytest.raises(ValueError, match="kind: expected one of"):
        robot.jacobian_dot_qd(q, q, kind="spatial")
    with pytest.raises(ValueError, match="convention: expected one of"):
        euler_to_rotation([0, 0, 0], "xyz")
    bent = np.eye(4)
    bent[0, 1] = 0.1
    for pose, pattern in [(bent, r"target_pose\[:3, :3\]: expected a rotation matrix"),
                          (np.eye(3), r"target_pose: expected shape \(4, 4\)"),
                          (np.diag([1.0, 1.0, -1.0, 1.0]), "det R = -1"),
                          (np.full((4, 4), np.nan), "finite"),
                          ("pose", "target_pose")]:
        with pytest.raises(ValueError, match=pattern):
            robot.inverse_kinematics(pose, q)
    last = np.eye(4)
    last[3, 0] = 1.0
    with pytest.raises(ValueError, match=r"last row \[0, 0, 0, 1\]"):
        robot.inverse_kinematics(last, q)
    with pytest.raises(ValueError, match="q_guess"):
        robot.inverse_kinematics(np.eye(4), np.zeros(5))
    for option, value in [("tolerance", 0.0), ("max_iterations", 1.5), ("damping", -1.0), ("position_only", 1)]:
        with pytest.raises(ValueError, match=option):
            robot.inverse_kinematics(np.eye(4), q, **{option: value})
    with pytest.raises(ValueError, match="unknown keyword"):
        robot.inverse_kinematics(np.eye(4), q, tol=1e-3)
    with pytest.raises(ValueError, match="position_only"):
        robot.manipulability(q, position_only="yes")
    with pytest.raises(ValueError, match="angles"):
        euler_rate_matrix([0.0, np.inf, 0.0])
    with pytest.raises(ValueError, match="rotation: expected a rotation matrix"):
        rotation_log(np.ones((3, 3)))
    with pytest.raises(ValueError, match="qd: Jdot qd overflows"):
        robot.jacobian_dot_qd(q, np.full(6, 1e200), kind="analytic")
