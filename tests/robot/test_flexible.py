"""Flexible joints (Spong's reduced model): the plant, its limits, its runs and its bad input."""

import pickle

import numpy as np
import pytest

import torquelab as tl

# RK4 at h = 0.25 ms on the fastest mode sqrt(K/J) ~ 90 rad/s (w h ~ 0.02): the global energy error of the
# 4th-order method is ~ (w h)^4 ~ 2e-7 of the energy scale per unit time, so 1e-6 over 2 s leaves a margin
ENERGY_TOL = 1e-6


def _arm(stiffness=400.0, **kw):
    kw.setdefault("motor_inertia", 0.05)
    return tl.robots.load("planar2").with_elasticity(stiffness, **kw)


def test_the_derivative_is_the_reduced_model_written_out():
    # an independent path: M, C, g from the rigid robot's checked queries, the springs by hand
    f = _arm([300.0, 200.0], damping=[0.5, 0.2], motor_inertia=[0.05, 0.03], motor_damping=[0.1, 0.2])
    rng = np.random.default_rng(3)
    for _ in range(5):
        x, u = rng.uniform(-1, 1, 8), rng.uniform(-5, 5, 2)
        q1, q2, v1, v2 = x[:2], x[2:4], x[4:6], x[6:]
        tau = f.stiffness * (q1 - q2) + f.damping * (v1 - v2)
        links = f.links
        q1dd = np.linalg.solve(links.mass_matrix(q1), -tau - links.coriolis_matrix(q1, v1) @ v1
                               - links.gravity_torque(q1))
        q2dd = (u + tau - f.motor_damping * v2) / f.motor_inertia
        np.testing.assert_allclose(f.state_derivative(0.0, x, u), np.r_[v1, v2, q1dd, q2dd], rtol=1e-12, atol=1e-12)


def test_a_free_undamped_flexible_arm_conserves_energy():
    f = _arm()
    q0, qd0 = np.array([0.3, -0.4]), np.array([1.0, -2.0])
    res = tl.simulate(f, tl.control.ConstantTorque(np.zeros(2)), tl.trajectory.Setpoint(np.zeros(2)), t_final=2.0,
                      q0=q0, qd0=qd0, q0_motor=q0 + [0.05, -0.02], control_period=2.5e-4)
    assert res.success, res.message
    E = np.array([f.energy(np.r_[a, b, c, d]) for a, b, c, d in zip(res.q, res.q_motor, res.qd, res.qd_motor)])
    scale = np.ptp([f.links.potential_energy(q) for q in res.q]) + E[0] - f.links.potential_energy(q0)
    assert np.abs(E - E[0]).max() <= ENERGY_TOL * scale
    assert np.ptp(res.q[:, 0] - res.q_motor[:, 0]) > 1e-3  # the springs really worked


def test_the_continuous_mode_conserves_energy_and_agrees_with_the_sampled_one():
    # continuous: DOP853 at rtol 1e-10 keeps the energy to ~1e-9 of its scale; the sampled RK4 run at
    # h = 0.1 ms (w h ~ 0.01 on the motor mode) agrees with it to ~1e-10 rad over 1 s (measured), 1e-8 asked
    f = _arm()
    kw = dict(t_final=1.0, q0=[0.3, -0.4], qd0=[1.0, -2.0], q0_motor=[0.35, -0.42])
    free, ref = tl.control.ConstantTorque(np.zeros(2)), tl.trajectory.Setpoint(np.zeros(2))
    cont = tl.simulate(f, free, ref, control_period=None, method="DOP853", rtol=1e-10, atol=1e-12,
                       output_period=0.01, **kw)
    assert cont.success, cont.message
    assert cont.q_motor.shape == cont.q.shape and cont.mode == "continuous"
    E = np.array([f.energy(np.r_[a, b, c, d]) for a, b, c, d in zip(cont.q, cont.q_motor, cont.qd, cont.qd_motor)])
    assert np.abs(E - E[0]).max() <= 1e-8 * abs(E[0])
    samp = tl.simulate(f, free, ref, control_period=1e-4, **kw)
    np.testing.assert_allclose(samp.q[::100], cont.q, atol=1e-8)
    np.testing.assert_allclose(samp.q_motor[::100], cont.q_motor, atol=1e-8)


def test_a_stiff_arm_approaches_the_rigid_one():
    # the deviation from the rigid limit falls with K (a singular perturbation in eps = 1 / sqrt(K)); checked as
    # "each tenfold K at least halves it" and small at the stiffest. The law is a PD + gravity on the motor
    # encoders (collocated, stable at any K); substeps keep RK4's w h <= 0.03 on the motor mode sqrt(K / J)
    rigid = tl.robots.load("planar2")
    ref = tl.trajectory.Setpoint([0.5, -0.3])
    kw = dict(t_final=0.5, q0=[0.0, 0.0], control_period=2e-4, substeps=10)
    errors = []
    for K in (1e3, 1e4, 1e5):
        f = rigid.with_elasticity(K, motor_inertia=0.05, measured="motor")
        law = tl.control.PDGravity(f.rigid_limit(), kp=50.0, kd=10.0)
        res = tl.simulate(f, law, ref, **kw)
        exact = tl.simulate(f.rigid_limit(), law, ref, **kw)
        assert res.success, res.message
        errors.append(np.abs(res.q - exact.q).max())
    assert errors[1] < 0.5 * errors[0] and errors[2] < 0.5 * errors[1], errors
    assert errors[2] < 1e-3, errors


def test_the_rigid_limit_of_an_arm_with_motors_is_the_arm():
    robot = tl.robots.load("planar2", actuators=True)
    f = robot.with_elasticity(1e3)
    lim = f.rigid_limit()
    q = np.array([0.2, -0.7])
    np.testing.assert_allclose(lim.mass_matrix(q), robot.mass_matrix(q), rtol=1e-14)
    np.testing.assert_allclose(lim.damping, robot.damping, rtol=1e-14)
    np.testing.assert_allclose(f.motor_inertia, np.diag(robot.rotor_inertia), rtol=1e-14)
    assert np.all(f.links.rotor_inertia == 0)  # the rotors left the link side
    np.testing.assert_array_equal(f.torque_limits, robot.torque_limits)


def test_a_flexible_arm_pickles_describes_itself_and_reruns():
    f = _arm(damping=0.1, measured="motor")
    g = pickle.loads(pickle.dumps(f))
    assert g.measured == "motor" and np.array_equal(g.stiffness, f.stiffness)
    h = tl.Robot.from_spec(f.spec())
    assert isinstance(h, tl.robot.FlexibleRobot) and np.array_equal(h.damping, f.damping)
    law = tl.control.PDGravity(f.rigid_limit(), kp=50.0, kd=10.0)
    res = tl.simulate(f, law, tl.trajectory.Setpoint([0.3, 0.1]), t_final=0.2, q0=[0.0, 0.0])
    np.testing.assert_array_equal(res.rerun().q, res.q)


def test_a_flexible_run_saves_and_loads_its_motor_side(tmp_path):
    f = _arm()
    res = tl.simulate(f, tl.control.ConstantTorque(np.zeros(2)), tl.trajectory.Setpoint([0.0, 0.0]), t_final=0.1,
                      q0=[0.2, 0.0])
    res.save(tmp_path / "r.npz")
    back = tl.Result.load(tmp_path / "r.npz")
    np.testing.assert_array_equal(back.q_motor, res.q_motor)
    np.testing.assert_array_equal(back.qd_motor, res.qd_motor)
    # the default motor start holds the links at rest: the spring carries gravity
    np.testing.assert_allclose(res.q_motor[0], f.resting_motor_position([0.2, 0.0]))


def test_the_measured_side_is_what_a_rigid_law_sees():
    f = _arm()
    seen = {}

    class Spy(tl.control.Controller):
        def controller(self, t, q, qd, ref, z):
            seen.setdefault(t, q.copy())
            return np.zeros(2), np.zeros(0)

    for side in ("link", "motor"):
        seen.clear()
        res = tl.simulate(f.with_measured(side), Spy(), tl.trajectory.Setpoint([0.0, 0.0]), t_final=0.05,
                          q0=[0.3, 0.0])
        log = res.q if side == "link" else res.q_motor
        np.testing.assert_array_equal(np.array([seen[t] for t in res.t]), log)
    assert not np.allclose(res.q, res.q_motor)


@pytest.mark.parametrize("value, expected", [
    (0.0, "stiffness: expected every entry > 0 (a stiffness of 0"),
    (-5.0, "stiffness: expected every entry > 0"),
    (float("nan"), "stiffness: expected finite entries"),
    (float("inf"), "stiffness: expected finite entries"),
    ([100.0, 0.0], "stiffness: expected every entry > 0"),
    ([1.0, 2.0, 3.0], "stiffness: expected shape (2,), got shape (3,)"),
    ("stiff", "stiffness: expected a vector of 2"),
])
def test_bad_stiffness_is_named(value, expected):
    with pytest.raises(ValueError, match=expected.replace("(", r"\(").replace(")", r"\)")):
        tl.robots.load("planar2").with_elasticity(value, motor_inertia=0.05)


def test_other_bad_elasticity_is_named():
    robot = tl.robots.load("planar2")
    with pytest.raises(ValueError, match="motor_inertia: robot 'planar2' has no actuators"):
        robot.with_elasticity(100.0)
    with pytest.raises(ValueError, match="motor_inertia: expected every entry > 0"):
        robot.with_elasticity(100.0, motor_inertia=0.0)
    with pytest.raises(ValueError, match="damping: expected every entry >= 0"):
        robot.with_elasticity(100.0, motor_inertia=0.1, damping=-1.0)
    with pytest.raises(ValueError, match="measured: expected one of"):
        robot.with_elasticity(100.0, motor_inertia=0.1, measured="tip")
    f = robot.with_elasticity(100.0, motor_inertia=0.1)
    with pytest.raises(AttributeError, match="immutable"):
        f.stiffness = 3
    ref = tl.trajectory.Setpoint([0.0, 0.0])
    law = tl.control.ConstantTorque(np.zeros(2))
    with pytest.raises(ValueError, match="q0_motor: only for flexible-joint plants"):
        tl.simulate(robot, law, ref, t_final=0.1, q0=[0, 0], q0_motor=[0, 0])
    with pytest.raises(ValueError, match=r"q0_motor: expected shape \(2,\)"):
        tl.simulate(f, law, ref, t_final=0.1, q0=[0, 0], q0_motor=[0, 0, 0])
