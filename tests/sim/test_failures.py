"""Runs that blow up return what they computed, with success=False and a message."""

import numpy as np
import pytest

import torquelab as tl
from torquelab.control import Controller


class NegativeDamping(Controller):
    """u = +k qd pumps energy in: speed grows like exp(k t / I)."""

    n_states = 0

    def __init__(self, k):
        self.k = k

    def controller(self, t, q, qd, ref, z):
        return self.k * qd, np.zeros(0)


class NaNAfter(Controller):
    n_states = 0

    def controller(self, t, q, qd, ref, z):
        return np.full(q.shape, np.nan if t >= 0.05 else 0.0), np.zeros(0)


@pytest.mark.parametrize("period", [1e-3, None])
def test_speed_blow_up_stops_the_run_and_keeps_the_samples(period):
    robot = tl.robots.load("pendulum")
    res = tl.simulate(robot, NegativeDamping(2.0), tl.trajectory.Setpoint([0.0]), t_final=10.0, q0=[-np.pi / 2], qd0=[1.0],
                      control_period=period, max_speed=100.0)
    assert not res.success
    assert "blow-up" in res.message and "max_speed = 100" in res.message
    t_blow = float(res.message.split("t = ")[1].split(" s")[0])
    assert 0.5 < t_blow < 10.0 and res.t[-1] <= t_blow + 1e-3
    assert len(res.t) > 10 and np.all(np.isfinite(res.q)) and np.abs(res.qd).max() <= 100.0
    assert res.q.shape == (len(res.t), 1) and res.u.shape == (len(res.t), 1)


def test_non_finite_torque_is_reported_with_its_time():
    res = tl.simulate(tl.robots.load("planar2"), NaNAfter(), tl.trajectory.Setpoint([0.0, 0.0]), t_final=1.0, q0=[0.0, 0.0])
    assert not res.success
    assert "non-finite" in res.message and "t = 0.05 s" in res.message
    np.testing.assert_allclose(res.t[-1], 0.05)
    assert np.all(np.isfinite(res.q))


def test_stiff_gains_on_a_light_wrist_blow_up_at_1khz():
    """The sampled loop is really discrete: PD with kd / M_77 * T > 2 on the
    panda's last joint is unstable, and the run says so instead of running on. (Without the
    URDF's effort limits: clipped at 12 N m the loop only rings in a bounded limit cycle.)"""
    robot = tl.robots.load("panda", limits=False)
    q = robot.poses["ready"]
    res = tl.simulate(robot, tl.control.PD(100.0, 20.0), tl.trajectory.Setpoint(q), t_final=1.0, q0=q + 0.01)
    assert not res.success and "blow-up" in res.message


class InPlace(Controller):
    """Edits q in place (a bug in a user's law): must not corrupt the plant."""

    n_states = 0

    def controller(self, t, q, qd, ref, z):
        q -= ref.q
        return -10.0 * q - qd, np.zeros(0)


class ListsAfterStart(Controller):
    """Returns plain lists (fine), then the wrong length after t = 0.01 s."""

    n_states = 0

    def controller(self, t, q, qd, ref, z):
        return ([0.0, 0.0] if t < 0.01 else [0.0, 0.0, 0.0]), []


@pytest.mark.parametrize("period", [1e-3, None])
def test_a_law_cannot_edit_the_plant_state(period):
    """Both modes hand the law the state read-only (one control period serves both)."""
    robot = tl.robots.load("planar2")
    ref = tl.trajectory.Setpoint([0.5, 0.5])
    if period is None:  # the continuous mode raises the law's exception
        with pytest.raises(ValueError, match="read-only"):
            tl.simulate(robot, InPlace(), ref, t_final=0.05, q0=[0.0, 0.0], control_period=period)
        return
    res = tl.simulate(robot, InPlace(), ref, t_final=0.05, q0=[0.0, 0.0], control_period=period)
    assert res.status == 6 and "read-only" in res.message  # a sampled run ends there, its samples kept
    assert np.array_equal(res.q[0], [0.0, 0.0])  # the state the law tried to edit is untouched


def test_law_output_is_checked_at_every_sample():
    robot = tl.robots.load("planar2")
    with pytest.raises(ValueError, match=r"controller: at t = 0.01 s ListsAfterStart.controller\(...\) returned a "
                                         r"bad output: u has shape \(3,\), expected \(2,\)"):
        tl.simulate(robot, ListsAfterStart(), tl.trajectory.Setpoint([0.0, 0.0]), t_final=0.05, q0=[0.0, 0.0])


def test_continuous_run_always_logs_the_final_time():
    robot = tl.robots.load("planar2")
    res = tl.simulate(robot, tl.control.PD(50.0, 10.0), tl.trajectory.Setpoint([0.3, 0.2]), t_final=1.0, q0=[0.0, 0.0],
                      control_period=None, output_period=0.7)
    np.testing.assert_allclose(res.t, [0.0, 0.7, 1.0])


def test_result_arrays_are_read_only():
    robot = tl.robots.load("pendulum")
    res = tl.simulate(robot, tl.control.ConstantTorque([0.0]), tl.trajectory.Setpoint([0.0]), t_final=0.01, q0=[0.0])
    with pytest.raises(ValueError):
        res.q[0, 0] = 1.0


def test_continuous_mode_gives_up_on_a_chattering_kink_and_keeps_the_samples():
    """Uncancelled Coulomb friction near rest makes RK45 take tiny steps forever; the run stops at
    max_evaluations with success=False and keeps what it had computed."""
    base = tl.robots.load("planar2")
    plant = tl.Robot(base.pinocchio_model(), joint_coulomb=[1.5, 0.7])
    law = tl.control.PDGravity(base, 50.0, 10.0)
    res = tl.simulate(plant, law, tl.trajectory.Setpoint([0.4, -0.3]), t_final=3.0, q0=[0.0, 0.0], control_period=None,
                      max_evaluations=20_000)
    assert not res.success and "max_evaluations = 20000" in res.message
    assert len(res.t) > 1 and np.all(np.diff(res.t) > 0) and res.t[-1] < 3.0
    with pytest.raises(ValueError, match="method: expected one of"):
        tl.simulate(plant, law, tl.trajectory.Setpoint([0.0, 0.0]), t_final=0.1, q0=[0, 0], control_period=None, method="Euler")
