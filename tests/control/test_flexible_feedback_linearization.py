"""FlexibleFeedbackLinearization: the relative-degree-4 law of the flexible-joint arm.

Oracles: the book's single-link closed form (written out here, independently of the n-link law's
Pinocchio derivatives), and the linear error ODE e'''' + k3 e''' + k2 e'' + k1 e' + k0 e = 0 solved
by the matrix exponential, against the closed loop integrated by solve_ivp.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

import torquelab as tl

FL = tl.control.FlexibleFeedbackLinearization
# the law's snap drift is a central difference with relative truncation ~2e-9 (module docstring), and the ODE
# solver runs at rtol 1e-10: the closed loop follows the linear closed form to ~1e-8 of the initial error
CLOSED_FORM_TOL = 1e-7
# the law's torque against the single-link closed form: the central difference's ~2e-9 relative error
SINGLE_LINK_TOL = 1e-7


def single_link_torque(x, v, I, J, k, MgL):
    """u = (I J / k) (v - a(x)) for I q1'' + MgL sin q1 + k (q1 - q2) = 0, J q2'' - k (q1 - q2) = u."""
    q1, q2, w1, _ = x
    acc = -(MgL * np.sin(q1) + k * (q1 - q2)) / I
    a = (MgL * np.sin(q1) * w1 ** 2 - (MgL * np.cos(q1) + k) * acc + k * k * (q1 - q2) / J) / I
    return I * J / k * (v - a)


class Wave:
    """A smooth reference that gives its 3rd and 4th derivatives: q = c + A sin(w t)."""

    kind = "joint"

    def __init__(self, c, A, w):
        self.c, self.A, self.w = np.asarray(c, float), np.asarray(A, float), w

    def __call__(self, t):
        s, co, w, A = np.sin(self.w * t), np.cos(self.w * t), self.w, self.A
        return type("R", (), dict(q=self.c + A * s, qd=A * w * co, qdd=-A * w ** 2 * s, qddd=-A * w ** 3 * co,
                                  qdddd=A * w ** 4 * s))()


def test_the_pendulum_law_is_the_books_closed_form():
    pend = tl.robots.load("pendulum")
    I = float(pend.mass_matrix([0.0])[0, 0])
    # this pendulum's q is measured from the horizontal, g(q) = MgL cos q = MgL sin(q + pi/2): the book's angle
    # (from the downward vertical) is q + pi/2, the spring's q1 - q2 the same
    MgL = float(pend.gravity_torque([0.0])[0])
    assert float(pend.gravity_torque([0.4])[0]) == pytest.approx(MgL * np.sin(0.4 + np.pi / 2), rel=1e-12)
    shift = np.array([np.pi / 2, np.pi / 2, 0.0, 0.0])
    J, k = 0.2, 50.0
    law = FL(pend.with_elasticity(k, motor_inertia=J), gains=[1.0, 2.0, 3.0, 4.0])
    rng = np.random.default_rng(0)
    for _ in range(10):
        x = rng.uniform(-1.5, 1.5, 4)
        ref = Wave([0.1], [0.3], 2.0)(rng.uniform(0, 3))
        u, _ = law.controller(0.0, x[:2], x[2:], ref, np.zeros(0))
        q1, q2, w1, _ = x
        acc = -(MgL * np.cos(q1) + k * (q1 - q2)) / I
        jerk = -(-MgL * np.sin(q1) * w1 + k * (w1 - x[3])) / I
        e = np.array([q1 - ref.q[0], w1 - ref.qd[0], acc - ref.qdd[0], jerk - ref.qddd[0]])
        v = ref.qdddd[0] - np.array([1.0, 2.0, 3.0, 4.0]) @ e
        expected = single_link_torque(x + shift, v, I, J, k, MgL)
        assert u[0] == pytest.approx(expected, rel=SINGLE_LINK_TOL, abs=SINGLE_LINK_TOL * abs(k * (q1 - q2)))


@pytest.mark.parametrize("reference", [tl.trajectory.Setpoint([0.5, -0.3]), Wave([0.2, -0.1], [0.3, 0.2], 3.0),
                                       tl.trajectory.quintic([0.1, 0.2], [0.9, -0.4], 2.0)],
                         ids=["setpoint", "wave", "quintic"])  # the quintic outlasts the run: no jerk jump in it
def test_the_error_follows_the_linear_closed_form(reference):
    f = tl.robots.load("planar2").with_elasticity([300.0, 200.0], motor_inertia=[0.05, 0.03],
                                                  motor_damping=[0.1, 0.05])
    pole = 8.0
    law = FL(f, pole=pole)
    q0 = np.array([0.1, 0.2])
    x0 = np.r_[q0, f.resting_motor_position(q0), 0.0, 0.0, 0.0, 0.0]
    forward = f.links.kernel().forward

    def rhs(t, x):
        u, _ = law.controller(t, x[:4], x[4:], reference(t), np.zeros(0))
        return f.derivative(x, u, forward)

    t_end = 1.5
    sol = solve_ivp(rhs, (0.0, t_end), x0, method="DOP853", rtol=1e-10, atol=1e-12, dense_output=True)
    assert sol.success
    a, j, _, _ = law.output_derivatives(x0[:2], x0[2:4], x0[4:6], x0[6:])
    p = pole
    A = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-p ** 4, -4 * p ** 3, -6 * p ** 2, -4 * p]])
    r0 = reference(0.0)
    r3 = getattr(r0, "qddd", np.zeros(2))
    E0 = np.array([q0 - r0.q, x0[4:6] - r0.qd, a - r0.qdd, j - r3])  # (4, n): e, e', e'', e''' at t = 0
    scale = np.abs(E0[0]).max() + np.abs(r0.q).max()
    for t in np.linspace(0.1, t_end, 8):
        e_sim = sol.sol(t)[:2] - reference(t).q
        e_ode = (expm(A * t) @ E0)[0]
        np.testing.assert_allclose(e_sim, e_ode, atol=CLOSED_FORM_TOL * scale)


def _error_closed_form(A, t, jumps):
    """e(t) of E' = A E (companion form, first row e) with the state's jumps: ``jumps`` is
    [(0, E_0), (t_1, dE_1), ...] in time order, each E of shape (4, n)."""
    t0, E = jumps[0]
    for t1, dE in jumps[1:]:
        if t < t1:
            break
        E = expm(A * (t1 - t0)) @ E + dE
        t0 = t1
    return (expm(A * (t - t0)) @ E)[0]


def test_the_sampled_run_follows_the_closed_form_to_first_order_in_the_period():
    # a minimum-jerk quintic starts with jerk 60 (q1 - q0) / T^3 and ends with it (then holds): the error's
    # third derivative jumps by minus that at 0 and by plus it at 1 s; the error ODE from those jumps is the
    # oracle, and the zero-order hold adds an error O(T) (measured: 3.4 T rad/s at T = 1, 0.5, 0.25 ms)
    f = tl.robots.load("planar2").with_elasticity(400.0, motor_inertia=0.05)
    traj = tl.trajectory.quintic([0.0, 0.0], [0.8, 0.5], 1.0)
    p = 15.0
    A = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-p ** 4, -4 * p ** 3, -6 * p ** 2, -4 * p]])
    zero = np.zeros(2)
    jumps = [(0.0, np.array([zero, zero, zero, -traj(0.0).qddd])),
             (1.0, np.array([zero, zero, zero, traj(1.0).qddd]))]
    deviations = []
    for T in (5e-4, 2.5e-4):
        res = tl.simulate(f, FL(f, pole=p), traj, t_final=1.5, q0=[0.0, 0.0], control_period=T)
        assert res.success, res.message
        every = slice(None, None, 10)  # 1 sample in 10: the matrix exponentials cost more than the run
        e_ode = np.array([_error_closed_form(A, t, jumps) for t in res.t[every]])
        deviations.append(np.abs(res.error[every] - e_ode).max())
        assert deviations[-1] < 5.0 * T, (T, deviations[-1])
    assert 0.4 < deviations[1] / deviations[0] < 0.6, deviations  # first order in T
    np.testing.assert_array_equal(res.rerun().q, res.q)


def test_bad_input_is_named():
    robot = tl.robots.load("planar2")
    f = robot.with_elasticity(300.0, motor_inertia=0.05)
    with pytest.raises(ValueError, match="model: expected a FlexibleRobot"):
        FL(robot)
    with pytest.raises(ValueError, match="model: spring damping"):
        FL(robot.with_elasticity(300.0, motor_inertia=0.05, damping=0.1))
    with pytest.raises(ValueError, match="gains: joint 0's .* is not Hurwitz"):
        FL(f, gains=[100.0, 1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="gains: expected 4 finite numbers"):
        FL(f, gains=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="pole: "):
        FL(f, pole=0.0)
    with pytest.raises(ValueError, match="measures a flexible-joint arm's full state"):
        tl.simulate(robot, FL(f), tl.trajectory.Setpoint([0.0, 0.0]), t_final=0.1, q0=[0.0, 0.0])


def test_the_gallery_experiment_shows_the_rigid_laws_fail(tmp_path, capsys):
    # flexible_joint_compare.yaml: rigid-model laws with link encoders destabilise the spring mode; the
    # flexible-joint law tracks
    import pathlib

    from torquelab.cli.main import main

    path = pathlib.Path(__file__).resolve().parents[2] / "examples" / "experiments" / "flexible_joint_compare.yaml"
    assert main(["compare", str(path), "-o", str(tmp_path / "out"), "--no-plots"]) == 1  # 1: a law failed
    rows = {line.split()[0]: line.split()[1] for line in capsys.readouterr().out.splitlines()
            if line.split() and line.split()[0] in ("PD", "PDGravity", "ComputedTorque",
                                                    "FlexibleFeedbackLinearization")}
    assert rows["FlexibleFeedbackLinearization"] == "ok"
    assert rows["PD"] == rows["PDGravity"] == rows["ComputedTorque"] == "failed", rows


def test_simulate_continuous_follows_the_closed_form():
    # the same oracle through simulate's continuous mode (the full state handed to the law by the simulator)
    f = tl.robots.load("planar2").with_elasticity(400.0, motor_inertia=0.05, measured="motor")
    p, q0, ref = 10.0, np.array([0.1, 0.2]), tl.trajectory.Setpoint([0.5, -0.3])
    law = FL(f, pole=p)
    res = tl.simulate(f, law, ref, t_final=1.0, q0=q0, control_period=None, method="DOP853", rtol=1e-10,
                      atol=1e-12, output_period=0.05)
    assert res.success, res.message
    x0 = np.r_[q0, f.resting_motor_position(q0), 0.0, 0.0, 0.0, 0.0]
    a, j, _, _ = law.output_derivatives(x0[:2], x0[2:4], x0[4:6], x0[6:])
    A = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-p ** 4, -4 * p ** 3, -6 * p ** 2, -4 * p]])
    E0 = np.array([q0 - ref(0.0).q, np.zeros(2), a, j])
    e_ode = np.array([(expm(A * t) @ E0)[0] for t in res.t])
    np.testing.assert_allclose(res.error, e_ode, atol=CLOSED_FORM_TOL * 0.5)


def test_the_conformance_checker_takes_a_full_state_law_on_a_flexible_arm():
    robot = tl.robots.load("planar2")
    f = robot.with_elasticity(300.0, motor_inertia=0.05)
    tl.control.check_controller(FL(f), f, n_trials=3)  # q, qd of 2n entries: conforms
    with pytest.raises(tl.control.ControllerCheckError, match="measures: the law measures"):
        tl.control.check_controller(FL(f), robot)


@pytest.mark.parametrize("name", ["puma560", "panda"])
def test_the_n_link_law_is_exact_on_spatial_arms(name):
    # the PUMA 560 with its motors (their rotors move to the motor side), the 7-dof Panda with given rotors;
    # a quintic that outlasts the run: e from the jumps of e''' at 0 only. Measured ~1e-11 rad.
    robot = tl.robots.load(name)
    f = robot.with_elasticity(2000.0) if robot.actuators is not None else robot.with_elasticity(2000.0,
                                                                                               motor_inertia=0.5)
    q0 = np.array(robot.poses["qn"]) if "qn" in robot.poses else np.full(robot.n, 0.1)
    ref = tl.trajectory.quintic(q0, q0 + 0.1, 2.0)
    p, n = 10.0, robot.n
    law = FL(f, pole=p)
    res = tl.simulate(f, law, ref, t_final=0.8, q0=q0, control_period=None, method="DOP853", rtol=1e-10,
                      atol=1e-12, output_period=0.1)
    assert res.success, res.message
    x0 = np.r_[q0, f.resting_motor_position(q0), np.zeros(2 * n)]
    a, j, _, _ = law.output_derivatives(x0[:n], x0[n:2 * n], x0[2 * n:3 * n], x0[3 * n:])
    A = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-p ** 4, -4 * p ** 3, -6 * p ** 2, -4 * p]])
    r0 = ref(0.0)
    E0 = np.array([q0 - r0.q, -r0.qd, a - r0.qdd, j - r0.qddd])
    e_ode = np.array([(expm(A * t) @ E0)[0] for t in res.t])
    np.testing.assert_allclose(res.error, e_ode, atol=CLOSED_FORM_TOL * 0.1)


def test_the_pendulum_law_is_the_symbolic_modules_linearizing_feedback():
    # a third, symbolic path: torquelab.symbolic's Lie-derivative linearization of the book's single-link arm
    # (symbolic.examples.flexible_joint), regulating y = q1 to 0 in the book's angle (q + pi/2 here)
    import sympy as sp

    from torquelab.symbolic import examples, io_linearize

    pend = tl.robots.load("pendulum")
    I, MgL, J, k = float(pend.mass_matrix([0.0])[0, 0]), float(pend.gravity_torque([0.0])[0]), 0.2, 50.0
    gains = [1.0, 2.0, 3.0, 4.0]
    system = examples.flexible_joint(I=I, J=J, k=k, MgL=MgL)
    feedback = io_linearize(system, gains=gains).feedback[0]
    u_sym = sp.lambdify(list(system.states), feedback.subs(system.param_values(require=True)), "numpy")
    law = FL(pend.with_elasticity(k, motor_inertia=J), gains=gains)
    ref = tl.trajectory.Setpoint([-np.pi / 2])  # the book's y = 0
    rng = np.random.default_rng(1)
    for _ in range(10):
        x = rng.uniform(-1.5, 1.5, 4)  # (q1, q2, q1d, q2d) in torquelab's angle
        u, _ = law.controller(0.0, x[:2], x[2:], ref(0.0), np.zeros(0))
        book = (x[0] + np.pi / 2, x[2], x[1] + np.pi / 2, x[3])  # (x1, x2, x3, x4) = (q1, q1', q2, q2')
        expected = float(u_sym(*book))
        assert u[0] == pytest.approx(expected, rel=SINGLE_LINK_TOL, abs=SINGLE_LINK_TOL * abs(k * (x[0] - x[1])))
