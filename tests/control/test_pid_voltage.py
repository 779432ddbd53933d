"""PID (integral as controller state, anti-windup) and voltage-level control with saturation."""

import dataclasses

import numpy as np
import pytest

import torquelab as tl
from torquelab.analysis import pd_equilibrium, tracking_metrics
from torquelab.trajectory import Reference, Setpoint

# |V| = |u / gain| with |u| clipped to |gain| V_max: one division, so a few ulps over V_max at most
VOLTAGE_ROUNDOFF = 1e-12
V_SMALL = 3.0  # V: the pendulum's motor then gives 7.5 N m, against 4.9 N m of gravity at most


@pytest.fixture(scope="module")
def weak_pendulum():
    """The pendulum with its small motor, voltage limited to V_SMALL."""
    base = tl.robots.load("pendulum", actuators=True)
    return base.with_actuators([dataclasses.replace(base.actuators[0], V_max=V_SMALL)])


def test_pid_law_and_state():
    pid = tl.control.PID([2.0, 3.0], [0.5, 0.25], [1.0, 4.0])
    assert pid.n == pid.n_states == 2
    q, qd = np.array([0.3, -0.1]), np.array([0.2, 0.4])
    ref = Reference(np.array([0.1, 0.1]), np.array([0.5, 0.0]), np.zeros(2))
    z = np.array([1.0, -2.0])
    u, z_dot = pid.controller(0.0, q, qd, ref, z)
    e, edot = q - ref.q, qd - ref.qd
    np.testing.assert_allclose(u, -pid.kp * e - pid.ki * z - pid.kd * edot)
    np.testing.assert_allclose(z_dot, e)  # no limit: plain integral of e


def test_pid_removes_the_gravity_offset_pd_leaves(robot_cache):
    """PD settles at pd_equilibrium's offset; PID drives it to zero (the integral supplies g(q_des))."""
    robot = robot_cache("planar2")
    q_des = np.array([0.5, 0.5])
    kp, kd, ki = 100.0, 20.0, 200.0
    pd = tl.simulate(robot, tl.control.PD(kp, kd), Setpoint(q_des), t_final=4.0, q0=q_des)
    offset = pd_equilibrium(robot, kp, q_des).offset
    assert np.abs(pd.final_error - offset).max() < 1e-4
    pid = tl.simulate(robot, tl.control.PID(kp, ki, kd, n=2), Setpoint(q_des), t_final=6.0, q0=q_des)
    assert np.abs(pid.final_error).max() < 1e-3 * np.abs(offset).max()
    # at rest -Ki s = g(q_des): the integral holds the arm
    np.testing.assert_allclose(-ki * pid.z[-1], robot.gravity_torque(q_des), rtol=1e-3, atol=1e-2)


def test_voltage_drive_converts_and_the_plant_saturates(weak_pendulum):
    plant = weak_pendulum
    drive = tl.control.VoltageDrive(tl.control.PD(40.0, 5.0), plant.actuators)
    assert drive.output == "voltage"
    np.testing.assert_allclose(drive.torque_limits, plant.torque_limits)
    res = tl.simulate(plant, drive, Setpoint([0.3]), t_final=1.0, q0=[-np.pi / 2])
    gain = plant.actuators[0].voltage_gain
    # the law's voltages are its torques over r K_m / R
    e, edot = res.q - res.q_des, res.qd - res.qd_des
    np.testing.assert_allclose(res.V_commanded, (-40.0 * e - 5.0 * edot) / gain, rtol=1e-12)
    assert np.abs(res.V_commanded).max() > 5 * V_SMALL  # asked for far more than it can get
    assert np.abs(res.V).max() <= V_SMALL * (1 + VOLTAGE_ROUNDOFF)
    np.testing.assert_allclose(res.u, gain * res.V, rtol=1e-12)
    assert res.saturated.any()
    assert res.input == "voltage"


def test_simulator_applies_the_plants_limit_not_the_drives(weak_pendulum, robot_cache):
    """A drive that believes in a 24 V amplifier still gets only the plant's V_SMALL."""
    generous = robot_cache("pendulum", actuators=True).actuators
    drive = tl.control.VoltageDrive(tl.control.PD(40.0, 5.0), generous)
    res = tl.simulate(weak_pendulum, drive, Setpoint([0.3]), t_final=0.5, q0=[-np.pi / 2])
    assert np.abs(res.V).max() <= V_SMALL * (1 + VOLTAGE_ROUNDOFF)
    assert np.abs(res.V_commanded).max() > generous[0].V_max  # more than even the drive's own limit
    assert res.saturated.any()


def test_voltage_drive_needs_a_plant_with_actuators(robot_cache):
    drive = tl.control.VoltageDrive(tl.control.PD(1.0, 1.0), robot_cache("pendulum", actuators=True).actuators)
    with pytest.raises(ValueError, match="no actuators"):
        tl.simulate(robot_cache("pendulum"), drive, Setpoint([0.0]), t_final=0.1, q0=[0.0])
    res = tl.simulate(robot_cache("pendulum"), tl.control.PD(1.0, 1.0), Setpoint([0.0]), t_final=0.01, q0=[0.0])
    with pytest.raises(ValueError, match="no actuators"):
        res.V


RECOVERED = 0.02  # rad: |e| inside this band for good counts as recovered


def _time_within(res, band):
    """First time after which |e| stays <= band (nan if it is outside at the end)."""
    outside = np.nonzero(np.abs(res.error[:, 0]) > band)[0]
    if outside.size and outside[-1] == len(res.t) - 1:
        return np.nan
    return res.t[outside[-1] + 1] if outside.size else res.t[0]


def _windup_run(plant, anti_windup, control_period):
    limit = None if anti_windup == "none" else plant.torque_limits
    pid = tl.control.PID(40.0, 40.0, 5.0, n=1, u_max=limit, anti_windup=anti_windup)
    drive = tl.control.VoltageDrive(pid, plant.actuators)
    # a 1.87 rad step that the 7.5 N m motor can only climb slowly: the integral winds up on the way
    return tl.simulate(plant, drive, Setpoint([0.3]), t_final=6.0, q0=[-np.pi / 2], control_period=control_period)


@pytest.mark.parametrize("anti_windup", ["back_calculation", "clamping"])
def test_anti_windup_recovers_faster(weak_pendulum, anti_windup):
    wound = _windup_run(weak_pendulum, "none", 1e-3)
    cured = _windup_run(weak_pendulum, anti_windup, 1e-3)
    assert wound.saturated.any()
    for res in (wound, cured):
        assert np.abs(res.V).max() <= V_SMALL * (1 + VOLTAGE_ROUNDOFF)
    m_wound, m_cured = tracking_metrics(wound), tracking_metrics(cured)
    # without anti-windup: a large overshoot, and still far off after 6 s
    assert m_wound.overshoot[0] > 0.5
    assert np.isnan(_time_within(wound, RECOVERED))
    # with it: no real overshoot, and back within the band well before the end
    assert m_cured.overshoot[0] < 0.01
    assert _time_within(cured, RECOVERED) < 4.0
    assert np.abs(cured.final_error).max() < 1e-3


@pytest.mark.parametrize("anti_windup", ["back_calculation", "clamping"])
def test_anti_windup_keeps_the_integral_to_what_gravity_needs(weak_pendulum, anti_windup):
    """When e first reaches 0 the P term is 0 and the integral alone sets the torque.

    Plain PID has wound up far past the motor's limit by then (hence the
    overshoot); with anti-windup -Ki s is about g(q_des), what holding needs.
    """
    ki = 40.0
    hold = weak_pendulum.gravity_torque([0.3])[0]
    wound = _windup_run(weak_pendulum, "none", None)  # continuous: both laws are continuous in the state
    cured = _windup_run(weak_pendulum, anti_windup, None)
    at_wound = -ki * wound.z[np.argmax(wound.error[:, 0] >= 0), 0]
    at_cured = -ki * cured.z[np.argmax(cured.error[:, 0] >= 0), 0]
    assert at_wound > 10 * weak_pendulum.torque_limits[0]
    assert abs(at_cured - hold) < 0.05 * hold


def test_pid_in_continuous_mode_matches_sampled(weak_pendulum):
    """The integral state is integrated by the simulator in both modes: same run to O(T)."""
    a = _windup_run(weak_pendulum, "back_calculation", 1e-3)
    b = _windup_run(weak_pendulum, "back_calculation", None)
    t = np.linspace(0.0, 6.0, 61)
    qa, qb = np.interp(t, a.t, a.q[:, 0]), np.interp(t, b.t, b.q[:, 0])
    assert np.abs(qa - qb).max() < 1e-2


def test_voltages_survive_save_and_load(weak_pendulum, tmp_path):
    drive = tl.control.VoltageDrive(tl.control.PD(40.0, 5.0), weak_pendulum.actuators)
    res = tl.simulate(weak_pendulum, drive, Setpoint([0.3]), t_final=0.05, q0=[-np.pi / 2])
    res.save(tmp_path / "run.npz")
    back = tl.Result.load(tmp_path / "run.npz")
    np.testing.assert_array_equal(back.V, res.V)
    np.testing.assert_array_equal(back.V_commanded, res.V_commanded)
    assert back.saturated.any()
