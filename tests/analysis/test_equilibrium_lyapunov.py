"""pd_equilibrium against simulation and against an independent minimisation; Lyapunov traces."""

import numpy as np
import pytest
from shared_helpers import Wave, without_gravity
from scipy.optimize import minimize

import torquelab as tl
from torquelab.analysis import computed_torque_lyapunov, pd_equilibrium, pd_lyapunov
from torquelab.control import PD, ComputedTorque, PDGravity
from torquelab.trajectory import Setpoint

# planar2, Kp = 50, Kd = 20: the slowest closed-loop pole near rest is ~ -2.5/s,
# so after 6 s the distance to the rest point is ~0.4 rad * e^-15 ~ 1e-7 rad.
# At rest the held torque equals the continuous law's, so sampling does not
# move the rest point. 1e-5 rad leaves margin for the slow pole estimate.
SETTLE_TOL = 1e-5
# Continuous runs at rtol = 1e-10: V(t) is computed from states accurate to
# ~1e-9 relative, so a rise below 1e-8 V(0) is integrator noise.
V_RISE_REL = 1e-8


def _wrong_model(robot, factor):
    theta = robot.parameters.copy()
    theta[: 10 * robot.n] *= factor
    return robot.with_parameters(theta)


def test_pd_settles_where_pd_equilibrium_says(robot_cache):
    robot = robot_cache("planar2")
    q_des = np.array([0.5, 0.5])
    eq = pd_equilibrium(robot, 50.0, q_des)
    assert eq.converged and eq.stable
    assert np.abs(eq.offset).max() > 0.05  # gravity really pulls it off
    res = tl.simulate(robot, PD(50.0, 20.0), Setpoint(q_des), t_final=6.0, q0=q_des)
    assert np.abs(res.q[-1] - eq.q).max() < SETTLE_TOL
    np.testing.assert_allclose(res.final_error, eq.offset, atol=SETTLE_TOL)


def test_offset_sign_is_kp_e_equals_minus_g(robot_cache):
    """The lecture's K_P e = g(q) has the wrong sign: the arm sags, it does not rise."""
    robot = robot_cache("pendulum")
    eq = pd_equilibrium(robot, 30.0, [0.0])  # horizontal: gravity pulls q down (negative)
    np.testing.assert_allclose(30.0 * eq.offset, -robot.gravity_torque(eq.q), atol=1e-10)
    assert eq.offset[0] < 0


def test_equilibrium_is_the_minimum_of_the_potential(robot_cache):
    """Independent path: minimise 1/2 e'Kp e + P(q) with P from Pinocchio's potential energy."""
    robot = robot_cache("puma560")
    kp = np.array([400.0, 800.0, 300.0, 30.0, 30.0, 10.0])
    q_des = np.asarray(robot.poses["qn"], dtype=float)
    eq = pd_equilibrium(robot, kp, q_des)

    def potential(q):
        e = q - q_des
        return 0.5 * e @ (kp * e) + robot.potential_energy(q)

    best = minimize(potential, q_des, method="BFGS", options={"gtol": 1e-10})
    np.testing.assert_allclose(eq.q, best.x, atol=1e-6)
    assert eq.stable and eq.stiffness_eigenvalues.min() > 0
    assert "offset" in eq.text


def test_wrong_gravity_compensation_leaves_the_predicted_offset(robot_cache):
    robot = robot_cache("planar2")
    model = _wrong_model(robot, 1.2)
    q_des = np.array([0.5, 0.5])
    eq = pd_equilibrium(robot, 50.0, q_des, compensation=model)
    exact = pd_equilibrium(robot, 50.0, q_des, compensation=robot)
    np.testing.assert_allclose(exact.offset, 0.0, atol=1e-12)
    assert np.all(eq.offset > 0)  # over-compensated: pushed up
    res = tl.simulate(robot, PDGravity(model, 50.0, 20.0), Setpoint(q_des), t_final=6.0, q0=q_des)
    np.testing.assert_allclose(res.final_error, eq.offset, atol=SETTLE_TOL)


def _setpoint_run(robot, law):
    n = robot.n
    return tl.simulate(robot, law, Setpoint(np.full(n, 0.7)), t_final=2.0, q0=np.full(n, 0.2),
                       qd0=np.linspace(-1.0, 1.0, n), control_period=None, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("name", ["planar2", "puma560"])
@pytest.mark.parametrize("case", ["PD, no gravity", "PD + gravity compensation", "PD under gravity"])
def test_lyapunov_function_never_increases(robot_cache, name, case):
    robot = robot_cache(name)
    n = robot.n
    kp, kd = np.full(n, 30.0), np.full(n, 5.0)
    if case == "PD, no gravity":
        plant, law, comp = without_gravity(robot), PD(kp, kd), None
    elif case == "PD + gravity compensation":
        plant, law, comp = robot, PDGravity(robot, kp, kd), robot
    else:  # the total energy, arm plus PD spring, also decreases
        plant, law, comp = robot, PD(kp, kd), None
    res = _setpoint_run(plant, law)
    assert res.success
    trace = pd_lyapunov(res, plant, kp, compensation=comp)
    assert trace.is_nonincreasing(V_RISE_REL * abs(trace.V[0]))
    assert trace.V[-1] < 0.5 * trace.V[0]  # it really decreases
    # centred at the rest point the loop settles to (for PD under gravity: q_des plus the offset),
    # so it stays >= 0 and ends near 0 instead of going negative (issue 7: it ended at -0.27 J)
    assert trace.V.min() >= -V_RISE_REL * abs(trace.V[0])


def test_lyapunov_check_can_fail(robot_cache):
    """The book's V without the potential, on PD under gravity, does rise: the check has teeth."""
    robot = robot_cache("planar2")
    res = _setpoint_run(robot, PD(30.0, 5.0))
    # claiming an exact compensation removes P - P_c from V: the book's V, wrong here
    wrong = pd_lyapunov(res, robot, 30.0, compensation=robot)
    assert wrong.max_increase() > 1e3 * V_RISE_REL * abs(wrong.V[0])


def test_pd_lyapunov_refuses_a_moving_reference(robot_cache):
    robot = robot_cache("planar2")
    ref = Wave([0.1, 0.1], [1.0, 1.0], [0.0, 0.0])
    res = tl.simulate(robot, PD(30.0, 5.0), ref, t_final=0.2, q0=[0.0, 0.0])
    with pytest.raises(ValueError, match="setpoint"):
        pd_lyapunov(res, robot, 30.0)


def test_computed_torque_lyapunov_decays_within_its_bound(robot_cache):
    robot = robot_cache("puma560")
    ref = Wave(0.4 * np.ones(6), 1.5 * np.ones(6), 0.2 * np.ones(6))
    ct = ComputedTorque.from_bandwidth(robot, 6.0)
    r0 = ref(0.0)
    res = tl.simulate(robot, ct, ref, t_final=1.0, q0=r0.q + 0.1, qd0=r0.qd, control_period=None,
                      rtol=1e-10, atol=1e-12)
    trace = computed_torque_lyapunov(res, ct.kp, ct.kd)
    A = tl.analysis.error_system_matrix(ct.kp, ct.kd)
    np.testing.assert_allclose(A.T @ trace.P + trace.P @ A, -np.eye(12), atol=1e-10)
    assert np.all(np.linalg.eigvalsh(trace.P) > 0)
    assert trace.is_nonincreasing(V_RISE_REL * trace.V[0])
    assert np.all(trace.V <= trace.bound() * (1 + V_RISE_REL) + 1e-15)
    # with a 20 % wrong model it is no longer a Lyapunov function of the run
    wrong = ComputedTorque(_wrong_model(robot, 1.2), ct.kp, ct.kd)
    res_w = tl.simulate(robot, wrong, ref, t_final=1.0, q0=r0.q + 0.1, qd0=r0.qd, control_period=None,
                        rtol=1e-10, atol=1e-12)
    trace_w = computed_torque_lyapunov(res_w, ct.kp, ct.kd)
    assert trace_w.max_increase() > 1e3 * V_RISE_REL * trace_w.V[0]


def test_bad_input(robot_cache):
    robot = robot_cache("planar2")
    with pytest.raises(ValueError, match="kp"):
        pd_equilibrium(robot, [1.0, -1.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="q_des"):
        pd_equilibrium(robot, 1.0, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="compensation"):
        pd_equilibrium(robot, 1.0, [0.0, 0.0], compensation=robot_cache("pendulum"))
    res = tl.simulate(robot, PD(1.0, 1.0), Setpoint([0.0, 0.0]), t_final=0.01, q0=[0.0, 0.0])
    with pytest.raises(ValueError, match="kd"):
        computed_torque_lyapunov(res, 1.0, 0.0)
    with pytest.raises(ValueError, match="Q"):
        computed_torque_lyapunov(res, 1.0, 1.0, Q=-np.eye(4))
    with pytest.raises(ValueError, match="robot"):
        pd_lyapunov(res, robot_cache("puma560"), 1.0)
