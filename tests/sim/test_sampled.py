"""The sampled-data loop: the law runs once per period, u is held, logs line up."""

import numpy as np
import pytest

import torquelab as tl
from torquelab.control import Controller

T = 0.01
INERTIA = 2.0


class Recorder(Controller):
    """u = sin(5 t), recording the times it is called at (test-only, so mutable)."""

    n = 1
    n_states = 0

    def __init__(self):
        self.calls = []

    def controller(self, t, q, qd, ref, z):
        self.calls.append(t)
        return np.array([np.sin(5.0 * t)]), np.zeros(0)


def free_body():
    """One revolute joint with inertia 2 kg m^2 about its axis and no gravity: qdd = u / 2."""
    link = tl.DHLink(mass=0.0, inertia=np.diag([0.0, 0.0, INERTIA]))
    return tl.robot.from_dh([link], gravity=(0, 0, 0))


def test_law_is_evaluated_exactly_at_the_control_instants():
    rec = Recorder()
    res = tl.simulate(free_body(), rec, tl.trajectory.Setpoint([0.0]), t_final=0.5, q0=[0.0], control_period=T, substeps=3)
    np.testing.assert_allclose(res.t, np.arange(51) * T, rtol=0, atol=1e-15)
    np.testing.assert_allclose(rec.calls, res.t, rtol=0, atol=1e-15)
    np.testing.assert_allclose(res.u[:, 0], np.sin(5.0 * res.t))


def test_u_is_held_between_samples():
    """With u_k held on [t_k, t_k+1), qdd = u_k / I is constant there, so
    q_k+1 = q_k + T qd_k + T^2 u_k / (2 I): RK4 reproduces this exactly."""
    res = tl.simulate(free_body(), Recorder(), tl.trajectory.Setpoint([0.0]), t_final=1.0, q0=[0.1], qd0=[0.2], control_period=T)
    q, qd, u = res.q[:, 0], res.qd[:, 0], res.u[:, 0]
    np.testing.assert_allclose(qd[1:], qd[:-1] + T * u[:-1] / INERTIA, atol=1e-13)
    np.testing.assert_allclose(q[1:], q[:-1] + T * qd[:-1] + T**2 * u[:-1] / (2 * INERTIA), atol=1e-13)
    # and the hold really changes the response: the continuous-time law differs
    cont = tl.simulate(free_body(), Recorder(), tl.trajectory.Setpoint([0.0]), t_final=1.0, q0=[0.1], qd0=[0.2], control_period=None, output_period=T)
    np.testing.assert_allclose(cont.t, res.t, atol=1e-12)
    assert np.abs(cont.q[-1, 0] - q[-1]) > 1e-4


def test_substeps_only_refine_the_plant_not_the_law():
    rec1, rec4 = Recorder(), Recorder()
    pend = tl.robots.load("pendulum")
    r1 = tl.simulate(pend, rec1, tl.trajectory.Setpoint([0.0]), t_final=0.2, q0=[0.0], control_period=T, substeps=1)
    r4 = tl.simulate(pend, rec4, tl.trajectory.Setpoint([0.0]), t_final=0.2, q0=[0.0], control_period=T, substeps=4)
    assert rec1.calls == rec4.calls
    # RK4 error ratio 4^4 = 256: the two agree to about the coarse error
    np.testing.assert_allclose(r4.q, r1.q, atol=1e-8)


def test_run_ends_at_first_control_instant_at_or_after_t_final():
    res = tl.simulate(free_body(), Recorder(), tl.trajectory.Setpoint([0.0]), t_final=0.105, q0=[0.0], control_period=T)
    assert res.t[-1] == pytest.approx(0.11)
    assert res.success and "0.11" in res.message
