"""Task-space references: velocity and acceleration are the derivatives of the pose; geodesics; specs.

Independent path: central differences of the pose (position directly, the
rotation through the SO(3) log of R(t+h) R(t-h)').
"""

import math

import numpy as np
import pinocchio as pin
import pytest

import torquelab as tl
from torquelab.robot import euler_to_rotation, rotation_angle
from torquelab.trajectory import Trajectory, circle, line, pose_waypoints

H = 1e-5  # s: central differences, truncation ~h^2 |x'''| ~ 1e-9, round-off ~1e-16 / h ~ 1e-11
FD_TOL = 1e-7  # on velocities and accelerations of size ~1


def _pose(angles, p):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = euler_to_rotation(angles, "ZYX"), p
    return T


A = _pose([0.3, -0.2, 0.5], [0.4, 0.1, 0.3])
B = _pose([-1.0, 0.4, 2.0], [0.2, -0.3, 0.6])
C = _pose([0.5, 0.1, -0.4], [0.5, 0.2, 0.4])


def _twist_fd(ref, t):
    Tp, Tm = ref(t + H).pose, ref(t - H).pose
    return np.concatenate([(Tp[:3, 3] - Tm[:3, 3]) / (2 * H), pin.log3(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * H)])


REFERENCES = {
    "circle": circle([0.4, 0.0, 0.5], 0.1, [0.2, -0.3, 1.0], 1.5, rotation=B[:3, :3], start_angle=0.7),
    "line quintic": line(A, B, 2.0),
    "line cubic": line(A, B, 2.0, profile="cubic"),
    "waypoints": pose_waypoints([A, B, C], [0.0, 1.0, 2.5]),
}


@pytest.mark.parametrize("name", REFERENCES)
def test_velocity_and_acceleration_are_derivatives_of_the_pose(name):
    ref = REFERENCES[name]
    assert ref.kind == "task"
    for t in np.linspace(0.05, 2.4, 17):
        r = ref(float(t))
        assert np.allclose(r.velocity, _twist_fd(ref, t), atol=FD_TOL), t
        acc = (ref(t + H).velocity - ref(t - H).velocity) / (2 * H)
        assert np.allclose(r.acceleration, acc, atol=1e-5), t  # one more difference: round-off 1e-16 / h^2 scale
        R = r.pose[:3, :3]
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.allclose(r.pose[3], [0, 0, 0, 1])


def test_circle_geometry():
    center, radius, normal = np.array([0.4, 0.0, 0.5]), 0.1, np.array([0.0, 0.0, 2.0])
    ref = circle(center, radius, normal, 2.0)
    for t in np.linspace(0.0, 2.0, 9):
        p = ref(float(t)).pose[:3, 3]
        assert np.linalg.norm(p - center) == pytest.approx(radius, abs=1e-15)
        assert (p - center) @ normal == pytest.approx(0.0, abs=1e-15)
        assert np.array_equal(ref(float(t)).pose[:3, :3], np.eye(3))
    assert np.allclose(ref(0.0).pose[:3, 3], center + [radius, 0, 0])  # start on the plane's first axis, x
    assert np.allclose(ref(0.5).pose[:3, 3], center + [0, radius, 0])  # counter-clockwise about the normal
    assert np.linalg.norm(ref(0.3).velocity[:3]) == pytest.approx(radius * np.pi, rel=1e-12)


def test_line_is_straight_and_its_rotation_the_geodesic_at_rest_at_both_ends():
    ref = line(A, B, 2.0)
    angle = rotation_angle(A[:3, :3], B[:3, :3])
    axis = pin.log3(A[:3, :3].T @ B[:3, :3]) / angle
    for t in (-1.0, 0.0, 2.0, 3.0):
        r = ref(t)
        assert np.allclose(r.pose, A if t <= 0 else B, atol=1e-14)
        assert np.array_equal(r.velocity, np.zeros(6)) and np.array_equal(r.acceleration, np.zeros(6))
    for t in np.linspace(0.1, 1.9, 7):
        r = ref(float(t))
        s = 10 * (t / 2) ** 3 - 15 * (t / 2) ** 4 + 6 * (t / 2) ** 5
        assert np.allclose(r.pose[:3, 3], A[:3, 3] + s * (B[:3, 3] - A[:3, 3]), atol=1e-14)
        rel = pin.log3(A[:3, :3].T @ r.pose[:3, :3])  # the same axis all along, angle proportional to s
        assert np.allclose(rel, s * angle * axis, atol=1e-12)


def test_waypoints_pass_through_each_pose_at_rest():
    ref = pose_waypoints([A, B, C], [0.0, 1.0, 2.5])
    for pose, t in ((A, 0.0), (B, 1.0), (C, 2.5)):
        r = ref(t)
        assert np.allclose(r.pose, pose, atol=1e-13)
        assert np.allclose(r.velocity, 0.0, atol=1e-15) and np.allclose(r.acceleration, 0.0, atol=1e-12)
    poses, vel, acc = ref.sample([0.0, 1.0, 2.5])
    assert poses.shape == (3, 4, 4) and vel.shape == acc.shape == (3, 6)


@pytest.mark.parametrize("name", REFERENCES)
def test_spec_rebuilds_the_reference(name):
    ref = REFERENCES[name]
    again = Trajectory.from_spec(ref.spec())
    assert type(again) is type(ref)
    for t in (0.0, 0.7, 1.9):
        a, b = ref(t), again(t)
        assert np.array_equal(a.pose, b.pose) and np.array_equal(a.velocity, b.velocity)


def test_bad_input_names_the_argument():
    bent = A.copy()
    bent[0, 0] += 0.01
    with pytest.raises(ValueError, match=r"start_pose\[:3, :3\]: expected a rotation matrix"):
        line(bent, B, 1.0)
    with pytest.raises(ValueError, match=r"end_pose: expected shape \(4, 4\)"):
        line(A, np.eye(3), 1.0)
    with pytest.raises(ValueError, match="duration"):
        line(A, B, 0.0)
    with pytest.raises(ValueError, match="duration"):
        line(A, B, 1e-200)  # accelerations would overflow
    with pytest.raises(ValueError, match="profile: expected one of"):
        line(A, B, 1.0, profile="linear")
    with pytest.raises(ValueError, match="normal: expected a vector of length > 0"):
        circle([0, 0, 0], 0.1, [0, 0, 0], 1.0)
    with pytest.raises(ValueError, match="radius"):
        circle([0, 0, 0], -0.1, [0, 0, 1], 1.0)
    with pytest.raises(ValueError, match="period"):
        circle([0, 0, 0], 0.1, [0, 0, 1], math.inf)
    with pytest.raises(ValueError, match="period"):
        circle([0, 0, 0], 0.1, [0, 0, 1], 1e-160)
    with pytest.raises(ValueError, match="rotation"):
        circle([0, 0, 0], 0.1, [0, 0, 1], 1.0, rotation=np.eye(3) * 2)
    with pytest.raises(ValueError, match="center"):
        circle(["a", 0, 0], 0.1, [0, 0, 1], 1.0)
    with pytest.raises(ValueError, match="times: expected strictly increasing"):
        pose_waypoints([A, B], [1.0, 1.0])
    with pytest.raises(ValueError, match=r"poses: expected shape \(m, 4, 4\) with m >= 2"):
        pose_waypoints([A], [0.0])
    with pytest.raises(ValueError, match=r"poses\[1\]"):
        pose_waypoints([A, bent], [0.0, 1.0])
    with pytest.raises(ValueError, match="unknown keyword"):
        circle([0, 0, 0], 0.1, [0, 0, 1], 1.0, speed=2)
    with pytest.raises(ValueError, match="t: expected a finite number"):
        REFERENCES["circle"](math.nan)
