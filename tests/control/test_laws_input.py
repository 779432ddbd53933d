"""PD laws along a trajectory, the protocol on the new laws, and bad input."""

import numpy as np
import pytest
from shared_helpers import Wave

import torquelab as tl
from torquelab.control import PD, PID, ComputedTorque, PDGravity, VoltageDrive
from torquelab.trajectory import Reference, Setpoint


def test_pd_laws_feed_the_reference_velocity_forward(robot_cache):
    """edot = qd - qd_des: moving exactly with the reference there is no damping torque."""
    robot = robot_cache("planar2")
    ref = Reference(np.array([0.2, -0.4]), np.array([1.5, -0.7]), np.array([3.0, 1.0]))
    for law in (PD(30.0, 8.0), PDGravity(robot, 30.0, 8.0)):
        u, _ = law.controller(0.0, ref.q.copy(), ref.qd.copy(), ref, np.zeros(0))
        expected = robot.gravity_torque(ref.q) if isinstance(law, PDGravity) else np.zeros(2)
        np.testing.assert_allclose(u, expected, atol=1e-12)


def test_pd_gravity_tracks_a_slow_trajectory(robot_cache):
    """Along a slow wave, PD + gravity keeps the error small; without the velocity term it lags far more."""
    robot = robot_cache("planar2")
    ref = Wave([0.4, 0.3], [1.0, 1.0], [0.2, 0.3])
    r0 = ref(0.0)
    res = tl.simulate(robot, PDGravity(robot, 400.0, 40.0), ref, t_final=3.0, q0=r0.q, qd0=r0.qd)

    class NoFeedForward(PDGravity):
        def controller(self, t, q, qd, ref, z):
            return super().controller(t, q, qd, Reference(ref.q, 0.0 * ref.qd, ref.qdd), z)

    lagging = tl.simulate(robot, NoFeedForward(robot, 400.0, 40.0), ref, t_final=3.0, q0=r0.q, qd0=r0.qd)
    assert res.max_error.max() < 0.05
    assert lagging.max_error.max() > 2 * res.max_error.max()


@pytest.mark.parametrize("make", [
    lambda r: PID([10.0, 10.0], 1.0, 2.0),
    lambda r: PID(10.0, 1.0, 2.0, n=2, u_max=5.0, anti_windup="clamping"),
    lambda r: ComputedTorque.from_bandwidth(r, 5.0),
    lambda r: VoltageDrive(PID(10.0, 1.0, 2.0, n=2), tl.robots.load("planar2", actuators=True).actuators),
])
def test_new_laws_pass_the_protocol_check(robot_cache, make):
    robot = robot_cache("planar2")
    tl.control.check_controller(make(robot), robot)


def test_available_lists_the_new_laws():
    found = tl.control.available()
    for name in ("PID", "ComputedTorque", "VoltageDrive"):
        assert name in found


@pytest.mark.parametrize("call, name", [
    (lambda r: PID(-1.0, 1.0, 1.0, n=2), "kp"),
    (lambda r: PID(1.0, 0.0, 1.0, n=2), "ki"),
    (lambda r: PID(1.0, 1.0, [1.0, np.nan], n=2), "kd"),
    (lambda r: PID([1.0, 2.0], [1.0, 2.0, 3.0], 1.0), "ki"),
    (lambda r: PID(1.0, 1.0, 1.0, n=2, u_max=0.0), "u_max"),
    (lambda r: PID(1.0, 1.0, 1.0, n=2, anti_windup="magic"), "anti_windup"),
    (lambda r: PID(1.0, 1.0, 1.0, n=2, tracking_time=-1.0), "tracking_time"),
    (lambda r: PID([1.0, 2.0], 1.0, 1.0, n=3), r"^n:"),
    (lambda r: ComputedTorque(r, 0.0, 1.0), "kp"),
    (lambda r: ComputedTorque(r, 1.0, [1.0, 2.0, 3.0]), "kd"),
    (lambda r: ComputedTorque("planar2", 1.0, 1.0), "model"),
    (lambda r: ComputedTorque.from_bandwidth(r, -2.0), "omega"),
    (lambda r: ComputedTorque.from_bandwidth(r, 2.0, zeta=0.0), "zeta"),
    (lambda r: VoltageDrive(PD(1.0, 1.0), []), "actuators"),
    (lambda r: VoltageDrive(PD(1.0, 1.0), ["motor"]), "actuators"),
    (lambda r: VoltageDrive(object(), tl.robots.load("planar2", actuators=True).actuators), "torque_controller"),
    (lambda r: VoltageDrive(PID(1.0, 1.0, 1.0, n=3), tl.robots.load("planar2", actuators=True).actuators),
     "actuators"),
])
def test_bad_input_names_the_argument(robot_cache, call, name):
    with pytest.raises(ValueError, match=name):
        call(robot_cache("planar2"))


def test_unknown_keywords_raise(robot_cache):
    with pytest.raises(ValueError, match="gain"):
        PID(1.0, 1.0, 1.0, n=2, gain=3.0)
    with pytest.raises(ValueError, match="omega_n"):
        ComputedTorque.from_bandwidth(robot_cache("planar2"), omega_n=3.0)


def test_computed_torque_model_of_another_robot_is_refused_before_the_run(robot_cache):
    ct = ComputedTorque.from_bandwidth(robot_cache("puma560"), 5.0)
    assert ct.n == 6
    with pytest.raises(ValueError, match="6 joints"):
        tl.simulate(robot_cache("planar2"), ct, Setpoint([0.0, 0.0]), t_final=0.1, q0=[0.0, 0.0])
