"""Gains written as matrices, as the lecture writes K_P and K_D (issue 19, item 7).

PD, PD + gravity and computed torque take a diagonal matrix as its diagonal (the same law to the bit) and a
coupled symmetric positive definite one as it is (u = -K_P e - K_D edot; the Lyapunov argument holds for any
SPD gains), checked against the matrix formula written here and on a run; PID keeps one gain per joint (its
anti-windup acts per joint) and refuses a coupled one, naming the laws that take it. The analysis functions
(pd_equilibrium, the Lyapunov functions) take the same gains.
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
    (lambda r: PID(np.array([[100.0, 1.0], [1.0, 50.0]]), 1.0, 1.0),
     "kp: expected a diagonal matrix (one gain per joint: this law closes independent joint loops), got "
     "off-diagonal entries up to 1"),
    (lambda r: PD(np.array([[100.0, 80.0], [80.0, 50.0]]), 1.0),
     "kp: expected a symmetric positive definite matrix, got smallest eigenvalue"),
    (lambda r: PD(np.array([[100.0, 1.0], [2.0, 50.0]]), 1.0),
     "kp: expected a symmetric positive definite matrix, got one with |K - K'| up to 1"),
    (lambda r: PDGravity(r, 1.0, np.eye(3)), "kd: expected a scalar, a vector of 2 gains or a diagonal (2, 2) matrix, "
     "got shape (3, 3)"),
    (lambda r: PD(np.ones((2, 3)), 1.0), "kp: expected a scalar, a vector of n gains or a diagonal (n, n) matrix, "
     "got shape (2, 3)"),
    (lambda r: PID(1.0, np.diag([1.0, -1.0]), 1.0), "ki: expected every entry > 0, got [1.0, -1.0]"),
    (lambda r: ComputedTorque(r, np.diag([1.0, np.nan]), 1.0), "kp: expected finite values"),
    (lambda r: tl.analysis.pd_equilibrium(r, np.array([[100.0, 5.0], [5.0, -50.0]]), np.zeros(2)),
     "kp: expected a symmetric positive definite matrix"),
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


KP_C, KD_C = np.array([[40.0, 10.0], [10.0, 30.0]]), np.array([[6.0, 1.0], [1.0, 5.0]])  # coupled, SPD


@pytest.mark.parametrize("name", ["PD", "PDGravity", "ComputedTorque"])
def test_coupled_spd_gains_are_the_matrix_law(robot_cache, name):
    """The step against the formula with the matrices (SHV 8.2-8.3), and a run on the compiled loop."""
    robot = robot_cache("planar2")
    law = {"PD": lambda: PD(KP_C, KD_C), "PDGravity": lambda: PDGravity(robot, KP_C, KD_C),
           "ComputedTorque": lambda: ComputedTorque(robot, KP_C, KD_C)}[name]()
    np.testing.assert_array_equal(law.kp, KP_C)
    k = robot.kernel()
    rng = np.random.default_rng(11)
    for _ in range(3):
        q, qd = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        ref = Reference(rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2))
        e, ed = q - ref.q, qd - ref.qd
        expected = {"PD": lambda: -KP_C @ e - KD_C @ ed,
                    "PDGravity": lambda: -KP_C @ e - KD_C @ ed + k.gravity(q),
                    "ComputedTorque": lambda: k.inverse(q, qd, ref.qdd - KP_C @ e - KD_C @ ed)}[name]()
        u, _ = law.controller(0.0, q, qd, ref, np.zeros(0))
        np.testing.assert_allclose(u, expected, rtol=1e-12, atol=LAW_TOL)
    res = tl.simulate(robot, law, tl.trajectory.Setpoint([0.5, -0.3]), t_final=4.0, q0=[0.0, 0.0])
    assert res.path == "fast" and res.success
    trace, _ = tl.analysis.lyapunov(res, law=law, plant=robot)
    assert trace.is_nonincreasing() and trace.V[-1] < 1e-3 * trace.V[0]  # the SPD Lyapunov argument, on the run
    assert law.joint_loop(2) is None  # no per-joint loop to analyse
    with pytest.raises(ValueError, match="coupled .matrix. gains closes no per-joint loop"):
        tl.analysis.sampling_stability(law, 1e-3, plant=robot)


def test_pd_with_coupled_gains_settles_at_the_predicted_offset(robot_cache):
    """Under gravity PD rests where K_P e = -g(q): pd_equilibrium with the matrix, against the run's end."""
    robot = robot_cache("planar2")
    q_des = np.array([0.5, -0.3])
    eq = tl.analysis.pd_equilibrium(robot, KP_C, q_des)
    np.testing.assert_allclose(KP_C @ eq.offset, -robot.kernel().gravity(eq.q), rtol=0, atol=1e-9)
    res = tl.simulate(robot, PD(KP_C, KD_C), tl.trajectory.Setpoint(q_des), t_final=12.0, q0=[0.0, 0.0])
    np.testing.assert_allclose(res.final_error, eq.offset, rtol=0, atol=1e-5)  # e^(-t / tau) left after 12 s
