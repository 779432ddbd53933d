"""Gains written as matrices, as the lecture writes K_P and K_D (issue 19, item 7).

The independent-joint laws (PD, PD + gravity, PID, computed torque) take a diagonal matrix as its diagonal
and refuse a coupled one with a message naming the gain; the analysis functions do the same.
"""

import numpy as np
import pytest

import torquelab as tl
from torquelab.control import PD, PID, ComputedTorque, PDGravity
from torquelab.trajectory import Reference

KP, KD, KI = np.array([100.0, 50.0]), np.array([20.0, 8.0]), np.array([5.0, 2.0])
LAW_TOL = 1e-12  # N m: the same products in another order at most


@pytest.mark.parametrize("make", [
    lambda r, g: PD(g(KP), g(KD)),
    lambda r, g: PDGravity(r, g(KP), g(KD)),
    lambda r, g: PID(g(KP), g(KI), g(KD)),
    lambda r, g: ComputedTorque(r, g(KP), g(KD)),
])
def test_a_diagonal_matrix_is_the_same_law_as_its_diagonal(robot_cache, make):
    robot = robot_cache("planar2")
    by_matrix, by_vector = make(robot, np.diag), make(robot, np.asarray)
    assert by_matrix.spec() == by_vector.spec()  # the same law, written back as vectors
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, qd = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        ref = Reference(rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2))
        z = rng.uniform(-1, 1, by_vector.n_states or 0)
        u_m, _ = by_matrix.controller(0.0, q, qd, ref, z)
        u_v, _ = by_vector.controller(0.0, q, qd, ref, z)
        np.testing.assert_allclose(u_m, u_v, rtol=0, atol=LAW_TOL)


def test_pd_with_matrix_gains_is_the_lectures_law(robot_cache):
    # u = -K_P e - K_D edot with the matrices themselves (SHV 8.2), e = q - q_des
    Kp, Kd = np.diag(KP), np.diag(KD)
    ref = Reference(np.array([0.3, -0.2]), np.array([0.5, 0.1]), np.zeros(2))
    q, qd = np.array([0.1, 0.4]), np.array([-0.3, 0.2])
    u, _ = PD(Kp, Kd).controller(0.0, q, qd, ref, np.zeros(0))
    np.testing.assert_allclose(u, -Kp @ (q - ref.q) - Kd @ (qd - ref.qd), rtol=0, atol=LAW_TOL)


@pytest.mark.parametrize("call, message", [
    (lambda r: PD(np.array([[100.0, 1.0], [1.0, 50.0]]), 1.0),
     "kp: expected a diagonal matrix (one gain per joint: this law closes independent joint loops), got "
     "off-diagonal entries up to 1"),
    (lambda r: PDGravity(r, 1.0, np.eye(3)), "kd: expected a scalar, a vector of 2 gains or a diagonal (2, 2) matrix, "
     "got shape (3, 3)"),
    (lambda r: PD(np.ones((2, 3)), 1.0), "kp: expected a scalar, a vector of n gains or a diagonal (n, n) matrix, "
     "got shape (2, 3)"),
    (lambda r: PID(1.0, np.diag([1.0, -1.0]), 1.0), "ki: expected every entry > 0, got [1.0, -1.0]"),
    (lambda r: ComputedTorque(r, np.diag([1.0, np.nan]), 1.0), "kp: expected finite values"),
    (lambda r: tl.analysis.pd_equilibrium(r, np.array([[100.0, 5.0], [5.0, 50.0]]), np.zeros(2)),
     "kp: expected a diagonal matrix"),
])
def test_coupled_or_bad_matrices_are_refused(robot_cache, call, message):
    with pytest.raises(ValueError) as info:
        call(robot_cache("planar2"))
    assert message in str(info.value) and "\n" not in str(info.value)


def test_round_off_off_the_diagonal_is_not_a_coupling(robot_cache):
    # a diagonal gain rotated there and back carries ~1e-14 off its diagonal
    c, s = np.cos(0.3), np.sin(0.3)
    R = np.array([[c, -s], [s, c]])
    K = R.T @ (R @ np.diag(KP) @ R.T) @ R
    assert np.abs(K - np.diag(np.diag(K))).max() > 0
    np.testing.assert_allclose(PD(K, KD).kp, KP, rtol=1e-13)


def test_pd_equilibrium_takes_the_matrix(robot_cache):
    robot = robot_cache("planar2")
    q_des = np.array([0.7, 0.4])
    a = tl.analysis.pd_equilibrium(robot, np.diag(KP), q_des)
    b = tl.analysis.pd_equilibrium(robot, KP, q_des)
    np.testing.assert_array_equal(a.offset, b.offset)
