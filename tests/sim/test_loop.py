"""The one control period: reference kinds, discrete state updates, saturation report, typed
Result fields, the run spec, and failures that keep their samples in both modes."""

import json

import numpy as np
import pytest

import torquelab as tl
from torquelab.control import Controller
from torquelab.trajectory import Setpoint


@pytest.fixture(scope="module")
def planar2():
    return tl.robots.load("planar2")


class TaskLaw(Controller):
    """A law that says it takes task-space references."""

    n_states = 0
    reference_kind = "task"

    def controller(self, t, q, qd, ref, z):
        return np.zeros(q.shape), np.zeros(0)


class Counter(Controller):
    """Discrete state: z_next = z + 1 at every sample (z_k = k exactly)."""

    n_states = 1
    state_update = "discrete"

    def controller(self, t, q, qd, ref, z):
        return np.zeros(q.shape), z + 1.0


class DiscretePI(Controller):
    """PD plus an integral advanced by forward Euler, written as a discrete update."""

    state_update = "discrete"

    def __init__(self, T):
        self.T, self.n_states = T, 2

    def controller(self, t, q, qd, ref, z):
        e = q - ref.q
        return -40.0 * e - 8.0 * qd - 20.0 * z, z + self.T * e


class ContinuousPI(Controller):
    n_states = 2

    def controller(self, t, q, qd, ref, z):
        e = q - ref.q
        return -40.0 * e - 8.0 * qd - 20.0 * z, e


def test_reference_of_another_kind_is_refused_before_the_run(planar2):
    with pytest.raises(ValueError, match="reference: the controller TaskLaw takes 'task' references, got a 'joint'"):
        tl.simulate(planar2, TaskLaw(), Setpoint([0.0, 0.0]), t_final=0.1, q0=[0, 0])


def test_a_reference_missing_a_field_of_its_kind_is_named(planar2):
    class Half:
        kind, n = "joint", 2

        def __call__(self, t):
            return type("R", (), {"q": np.zeros(2), "qd": np.zeros(2)})()

    with pytest.raises(ValueError, match=r"reference: reference\(0\) must return an object with .qdd of shape \(2,\)"):
        tl.simulate(planar2, tl.control.PD(1.0, 1.0), Half(), t_final=0.1, q0=[0, 0])


def test_discrete_state_update_is_taken_as_the_next_state(planar2):
    res = tl.simulate(planar2, Counter(), Setpoint([0.0, 0.0]), t_final=0.01, q0=[0.0, 0.0])
    np.testing.assert_array_equal(res.z[:, 0], np.arange(len(res.t)))


def test_discrete_forward_euler_equals_the_held_continuous_integral(planar2):
    """z_k+1 = z_k + T e_k written as a discrete law is what the sampled driver does with z_dot = e."""
    T = 1e-3
    ref = Setpoint([0.3, -0.2])
    a = tl.simulate(planar2, DiscretePI(T), ref, t_final=0.5, q0=[0.0, 0.0], control_period=T)
    b = tl.simulate(planar2, ContinuousPI(), ref, t_final=0.5, q0=[0.0, 0.0], control_period=T)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.z, b.z)


def test_discrete_law_needs_a_control_period(planar2):
    with pytest.raises(ValueError, match="state_update='discrete'.*control_period"):
        tl.simulate(planar2, Counter(), Setpoint([0.0, 0.0]), t_final=0.1, q0=[0, 0], control_period=None)


@pytest.mark.parametrize("attr, value", [("reference_kind", "cartesian"), ("state_update", "sometimes"),
                                         ("output", "current")])
def test_unknown_declarations_are_refused(planar2, attr, value):
    law = tl.control.PD(1.0, 1.0)
    bad = type("Bad", (tl.control.PD,), {attr: value})(1.0, 1.0)
    assert getattr(law, attr) != value
    with pytest.raises(ValueError, match=f"controller.{attr}: expected one of"):
        tl.simulate(planar2, bad, Setpoint([0.0, 0.0]), t_final=0.1, q0=[0, 0])


def test_saturation_is_reported_per_joint_and_sample():
    robot = tl.robots.load("puma560")
    law = tl.control.PD([3000.0, 3000.0, 3000.0, 10.0, 10.0, 10.0], [50.0, 50.0, 50.0, 1.0, 1.0, 1.0])
    res = tl.simulate(robot, law, Setpoint(robot.poses["qn"]), t_final=0.3, q0=robot.poses["qz"])
    limit = robot.torque_limits
    over = np.abs(res.u_commanded) > limit  # independent: where the command exceeded the limit
    np.testing.assert_array_equal(res.saturated, over)
    assert res.saturated.shape == (len(res.t), 6)
    np.testing.assert_allclose(res.saturation_fraction, over.mean(axis=0))
    assert (np.abs(res.u) <= limit * (1 + 1e-15)).all()
    for i in np.nonzero(over.any(axis=0))[0]:
        assert f"{robot.joint_names[i]} was at its voltage limit {100 * over[:, i].mean():.3g} % of the time" in res.message
    assert res.saturated[:, 3:].sum() == 0 and "joint4" not in res.message


def test_velocity_limits_are_flagged_not_enforced():
    base = tl.robots.load("pendulum")
    robot = tl.Robot(base.pinocchio_model(), name="p", velocity_limits=[1.0])
    res = tl.simulate(robot, tl.control.ConstantTorque([0.0]), Setpoint([0.0]), t_final=1.0, q0=[0.0])
    first = np.argmax(np.abs(res.qd[:, 0]) > 1.0)
    assert res.success and res.velocity_exceeded[0] and res.velocity_exceeded_at[0] == res.t[first]
    assert np.abs(res.qd).max() > 1.0  # not clipped
    assert f"joint1 exceeded its velocity limit 1 first at t = {res.t[first]:g} s" in res.message


def test_typed_fields_say_how_the_run_went(planar2):
    ref = Setpoint([0.3, 0.1])
    s = tl.simulate(planar2, tl.control.PD(20.0, 5.0), ref, t_final=0.1, q0=[0, 0], substeps=2)
    assert (s.mode, s.control_period, s.substeps, s.status, s.input) == ("sampled", 1e-3, 2, 0, "torque")
    assert s.nfev == 4 * 2 * (len(s.t) - 1)  # four forward-dynamics calls per RK4 step
    c = tl.simulate(planar2, tl.control.PD(20.0, 5.0), ref, t_final=0.1, q0=[0, 0], control_period=None)
    assert (c.mode, c.control_period, c.substeps, c.status) == ("continuous", None, None, 0)
    assert c.nfev > 0 and f"({c.nfev} derivative evaluations)" in c.message
    assert s.joint_names == ("joint1", "joint2") and s.voltage_gain is None


@pytest.mark.parametrize("option, value", [("method", "Euler"), ("rtol", -5), ("atol", 1e-9), ("output_period", 0.1),
                                           ("max_evaluations", 10)])
def test_options_of_the_continuous_mode_are_refused_in_sampled_mode(planar2, option, value):
    with pytest.raises(ValueError, match=f"{option}: only for the continuous-time mode"):
        tl.simulate(planar2, tl.control.PD(1.0, 1.0), Setpoint([0, 0]), t_final=0.1, q0=[0, 0], **{option: value})


def test_substeps_are_refused_in_continuous_mode(planar2):
    with pytest.raises(ValueError, match="substeps: only for the sampled-data mode"):
        tl.simulate(planar2, tl.control.PD(1.0, 1.0), Setpoint([0, 0]), t_final=0.1, q0=[0, 0], control_period=None,
                    substeps=4)


@pytest.mark.parametrize("options, match", [
    ({"control_period": 1e-12}, r"control_period: 1e-12 s gives 1e\+12 samples, whose log would need .* GiB"),
    ({"t_final": 1e5, "control_period": 1e-3}, "control_period: 0.001 s gives 1e\\+08 samples"),
    ({"control_period": None, "output_period": 1e-12}, "output_period: 1e-12 s gives"),
])
def test_runs_whose_log_cannot_fit_are_refused_up_front(planar2, options, match):
    kwargs = {"t_final": 1.0, **options}
    with pytest.raises(ValueError, match=match):
        tl.simulate(planar2, tl.control.PD(1.0, 1.0), Setpoint([0, 0]), q0=[0, 0], **kwargs)


class Returns(Controller):
    """Returns ``value`` from t >= t_bad on (a finite PD before)."""

    n_states = 0

    def __init__(self, value, t_bad=0.02):
        self.value, self.t_bad = value, t_bad

    def controller(self, t, q, qd, ref, z):
        if t >= self.t_bad:
            return self.value(q) if callable(self.value) else self.value, np.zeros(0)
        return -10.0 * (q - ref.q) - qd, np.zeros(0)


@pytest.mark.parametrize("period", [1e-3, None])
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_a_non_finite_law_output_keeps_the_samples_in_both_modes(planar2, period, value):
    """Issue 8: continuous mode raised AttributeError and lost every sample."""
    res = tl.simulate(planar2, Returns(lambda q: np.full(2, value)), Setpoint([0.3, 0.0]), t_final=0.1, q0=[0, 0],
                      control_period=period)
    assert not res.success and res.status == 2 and "non-finite output" in res.message
    assert res.t[-1] >= 0.02 - 1e-3 and len(res.t) > 1  # what came before is kept
    assert np.isfinite(res.q).all()


@pytest.mark.parametrize("period", [1e-3, None])
def test_a_huge_law_output_or_a_huge_gain_is_a_blow_up_not_a_crash(planar2, period):
    for law in (Returns(lambda q: np.full(2, 1e200)), tl.control.PD(1e9, 1e3)):
        res = tl.simulate(planar2, law, Setpoint([0.3, 0.0]), t_final=0.1, q0=[0, 0], control_period=period)
        assert not res.success and res.status in (1, 4), res.message
        assert len(res.t) >= 1 and np.isfinite(res.q).all()


@pytest.mark.parametrize("period", [1e-3, None])
def test_a_zero_mass_robot_fails_cleanly(period):
    try:
        zero = tl.robot.from_dh([tl.DHLink(a=1.0, mass=0.0)], gravity=(0, -9.81, 0), name="massless")
        res = tl.simulate(zero, tl.control.PD(1.0, 1.0), Setpoint([0.3]), t_final=0.1, q0=[0.0],
                          control_period=period)
    except ValueError as exc:  # refusing the robot up front is fine too
        assert "mass" in str(exc) or "singular" in str(exc) or "inertia" in str(exc), exc
        return
    assert not res.success and len(res.t) >= 1


def test_a_reference_with_a_non_finite_value_ends_the_run(planar2):
    class BadQdd:
        kind, n = "joint", 2

        def __call__(self, t):
            qdd = np.array([0.0, np.nan]) if t >= 0.05 else np.zeros(2)
            return tl.trajectory.Reference(np.zeros(2), np.zeros(2), qdd)

    res = tl.simulate(planar2, tl.control.PD(10.0, 2.0), BadQdd(), t_final=0.1, q0=[0.1, 0.0])
    assert not res.success and res.status == 3
    assert res.message.startswith("the reference returned a non-finite qdd at t = 0.05 s")
    assert np.isfinite(res.q).all() and res.t[-1] == pytest.approx(0.05)


def test_large_but_finite_torques_are_not_called_non_finite():
    """Issue 8: ConstantTorque([1e160]*6) was reported non-finite because u @ u overflows."""
    robot = tl.robots.load("puma560", actuators=False)
    res = tl.simulate(robot, tl.control.ConstantTorque([1e160] * 6), Setpoint(np.zeros(6)), t_final=0.01,
                      q0=np.zeros(6))
    assert res.status != 2, res.message


@pytest.mark.parametrize("bad", [("a", "b"), None, (np.zeros(2),), "u"])
def test_a_malformed_output_after_the_first_step_names_the_controller(planar2, bad):
    with pytest.raises(ValueError, match=r"controller: at t = 0.02 s Returns.controller\(...\) returned a bad output"):
        tl.simulate(planar2, Returns(lambda q: None) if bad is None else _Raw(bad), Setpoint([0, 0]), t_final=0.05,
                    q0=[0, 0])


class _Raw(Returns):
    __name__ = "Returns"

    def __init__(self, out):
        super().__init__(None)
        self.out = out

    def controller(self, t, q, qd, ref, z):
        return self.out if t >= self.t_bad else (np.zeros(2), np.zeros(0))


_Raw.__name__ = "Returns"


def test_pid_takes_scalar_gains_like_pd(planar2):
    """Issue 7: PID(100., 10., 5.) was refused."""
    ref = Setpoint([0.4, -0.3])
    scalar = tl.simulate(planar2, tl.control.PID(100.0, 10.0, 5.0), ref, t_final=0.3, q0=[0, 0])
    vector = tl.simulate(planar2, tl.control.PID([100.0] * 2, [10.0] * 2, [5.0] * 2), ref, t_final=0.3, q0=[0, 0])
    np.testing.assert_array_equal(scalar.q, vector.q)
    assert scalar.z.shape == (len(scalar.t), 2)
    tl.control.check_controller(tl.control.PID(100.0, 10.0, 5.0), planar2)


# ----------------------------------------------------------------- the run's spec
def _runs():
    puma = tl.robots.load("puma560")
    heavy = puma.with_parameters(puma.parameters * 1.2)
    planar = tl.robots.load("planar2", actuators=True)
    yield puma, tl.control.ComputedTorque.from_bandwidth(heavy, 8.0), tl.trajectory.quintic(
        puma.poses["qz"], puma.poses["qn"], 0.5), {"q0": puma.poses["qz"]}
    yield planar, tl.control.VoltageDrive(tl.control.PID(20.0, 5.0, 4.0, u_max=3.0), planar.actuators), \
        tl.trajectory.sinusoid([0.2, 0.1], [1.0, 2.0]), {"q0": [0.0, 0.0]}
    yield planar, tl.control.PDGravity(planar, 30.0, 6.0), Setpoint([0.3, 0.2]), \
        {"q0": [0.0, 0.0], "control_period": None, "rtol": 1e-9}
    yield planar, tl.control.PD(30.0, 6.0), tl.trajectory.trapezoidal([0, 0], [0.5, 0.2], qd_max=1.0, qdd_max=4.0), \
        {"q0": [0.0, 0.0], "substeps": 3}


@pytest.mark.parametrize("case", range(4))
def test_a_result_reruns_from_its_spec_bit_for_bit(case):
    plant, law, ref, options = list(_runs())[case]
    res = tl.simulate(plant, law, ref, t_final=0.3, **options)
    assert res.spec is not None
    spec = json.loads(json.dumps(res.spec))  # plain JSON, as a file would hold it
    again = tl.simulate(**tl.sim.from_spec(spec))
    for name in ("t", "q", "qd", "u", "u_commanded", "z"):
        np.testing.assert_array_equal(getattr(again, name), getattr(res, name))
    np.testing.assert_array_equal(res.rerun().q, res.q)


def test_a_users_own_law_has_no_spec_and_says_so(planar2):
    res = tl.simulate(planar2, ContinuousPI(), Setpoint([0.1, 0.1]), t_final=0.01, q0=[0, 0])
    assert res.spec is None
    with pytest.raises(ValueError, match="spec: this run cannot be rebuilt"):
        res.rerun()


@pytest.mark.parametrize("spec, match", [
    ({"format": "nope"}, "spec: expected a run spec"),
    ({"format": "torquelab.run/1", "robot": {"source": {"library": "planar2"}},
      "controller": {"class": "os.system", "parameters": {}}, "reference": None}, "class 'os.system' is not one of"),
    ({"format": "torquelab.run/1", "robot": {"source": {"library": "planar2"}},
      "controller": {"class": "PD", "parameters": {"kp": 1.0, "kd": 1.0}},
      "reference": {"class": "Trajectory", "parameters": {}}}, "class 'Trajectory' is not one of"),
])
def test_a_spec_never_names_code_to_run(spec, match):
    with pytest.raises(ValueError, match=match):
        tl.sim.from_spec(spec)


def test_a_loop_held_only_by_the_limits_is_called_unstable():
    """Issue 14 case with the URDF's 12 N m limit: no blow-up, but the message says why joint 7 rings."""
    robot = tl.robots.load("panda")
    q = robot.poses["ready"]
    res = tl.simulate(robot, tl.control.PDGravity(robot, 200.0, 20.0), Setpoint(q), t_final=0.3, q0=q + 0.1)
    assert res.success and res.saturation_fraction[6] > 0.25
    told = tl.analysis.with_likely_cause(res).message
    assert "the limits hold a loop that is unstable at this control period" in told
    assert "joint 7 (panda_joint7): kd T / M_77" in told
    calm = tl.simulate(robot, tl.control.PDGravity(robot, 200.0, 2.0), Setpoint(q), t_final=0.3, q0=q + 0.1)
    assert "unstable" not in tl.analysis.with_likely_cause(calm).message


# ------------------------------------------------------- review findings (each failed before its fix)
class NaNFromStart(Controller):
    def controller(self, t, q, qd, ref, z):
        return np.full(q.shape, np.nan), np.zeros(0)


@pytest.mark.parametrize("period", [1e-3, None])
def test_a_non_finite_output_at_t0_is_a_failed_run_in_both_modes(planar2, period):
    res = tl.simulate(planar2, NaNFromStart(), Setpoint([0.0, 0.0]), t_final=0.01, q0=[0.1, 0.0],
                      control_period=period)
    assert not res.success and res.status == 2 and len(res.t) == 1
    np.testing.assert_array_equal(res.q[0], [0.1, 0.0])


@pytest.mark.parametrize("period", [1e-3, None])
def test_a_nan_setpoint_is_a_reference_failure_in_both_modes(planar2, period):
    class NaNRef:
        kind, n = "joint", 2

        def __call__(self, t):
            return tl.trajectory.Reference(np.array([np.nan, 0.0]), np.zeros(2), np.zeros(2))

    res = tl.simulate(planar2, tl.control.PD(10.0, 1.0), NaNRef(), t_final=0.01, q0=[0, 0], control_period=period)
    assert not res.success and res.status == 3 and "non-finite q" in res.message


def test_a_reference_field_that_changes_shape_mid_run_is_named(planar2):
    class Shrinks:
        kind, n = "joint", 2

        def __call__(self, t):
            q = np.zeros(2) if t < 0.005 else np.float64(0.3)
            return type("R", (), {"q": q, "qd": np.zeros(2), "qdd": np.zeros(2)})()

    with pytest.raises(ValueError, match=r"reference: at t = 0.005 s its .q is of shape \(\); a 'joint' reference"):
        tl.simulate(planar2, tl.control.PD(1.0, 1.0), Shrinks(), t_final=0.01, q0=[0, 0])


def test_an_exception_from_the_law_says_when_and_whose(planar2):
    class Writes(Controller):
        def controller(self, t, q, qd, ref, z):
            if t > 0.002:
                q[0] = 0.0
            return np.zeros(2), np.zeros(0)

    res = tl.simulate(planar2, Writes(), Setpoint([0, 0]), t_final=0.01, q0=[0, 0])
    assert res.status == 6 and not res.success and len(res.t) == 4 and np.isnan(res.u[-1]).all()
    assert res.message.startswith("controller Writes raised ValueError at t = 0.003 s: ") and "read-only" in res.message
    # the continuous mode raises it as it was, saying when and whose
    with pytest.raises(ValueError, match="read-only") as info:
        tl.simulate(planar2, Writes(), Setpoint([0, 0]), t_final=0.01, q0=[0, 0], control_period=None)
    assert any("in the run of Writes" in note for note in info.value.__notes__)


def test_a_result_is_read_only_after_pickling_and_through_its_reference(planar2):
    import pickle

    res = tl.simulate(planar2, tl.control.PD(10.0, 1.0), Setpoint([0.1, 0]), t_final=0.01, q0=[0, 0])
    back = pickle.loads(pickle.dumps(res))
    assert not back.q.flags.writeable and not back.reference["q"].flags.writeable
    np.testing.assert_array_equal(back.q, res.q)
    with pytest.raises(TypeError):
        res.reference["q"] = None


@pytest.mark.parametrize("change, match", [
    ({"success": "false"}, "success: expected a bool"),
    ({"status": 99}, "status: expected one of"),
    ({"status": 2}, "success, status: success=True does not go with status 2"),
    ({"mode": "banana"}, "mode: expected one of"),
    ({"input": "banana"}, "input: expected one of"),
    ({"nfev": -5}, "nfev: expected an int >= 0"),
    ({"substeps": 0}, "substeps: expected an int >= 1"),
    ({"control_period": float("nan")}, "control_period: expected a finite number > 0"),
    ({"voltage_gain": [0.0, 0.0]}, "voltage_gain: expected 2 finite nonzero numbers"),
    ({"torque_limits": [-1.0, 1.0]}, "torque_limits: expected 2 numbers > 0"),
    ({"limit_kinds": ("voltage", "magic")}, r"limit_kinds: expected entries from"),
    ({"q": np.zeros(3)}, r"q: expected shape \(T, n\)"),
])
def test_a_result_checks_its_values(planar2, change, match):
    res = tl.simulate(planar2, tl.control.PD(10.0, 1.0), Setpoint([0.1, 0]), t_final=0.002, q0=[0, 0])
    values = {**res.__dict__, "reference": dict(res.reference), **change}
    with pytest.raises(ValueError, match=match):
        tl.Result(**values)


def test_settling_floor_keeps_round_off_from_setting_the_time():
    """Issue 7: a joint whose error only wobbles by round-off (1.8e-14) settles at t[0], not by noise."""
    t = np.linspace(0.0, 1.0, 101)
    e1 = np.exp(-5.0 * t)                         # a real move
    e2 = 1.8e-14 * np.sin(37.0 * t)               # round-off-sized wobble of a joint that never moves
    q = np.stack([e1, e2], axis=1)
    zeros = np.zeros_like(q)
    res = tl.Result(t=t, q=q, qd=zeros, u=zeros, u_commanded=zeros, z=np.zeros((101, 0)),
                    reference={"q": zeros, "qd": zeros, "qdd": zeros}, success=True, message="")
    ts = res.settling_time(0.02)
    assert ts[1] == 0.0  # with the old relative-only band (2 % of 1.8e-14) this was set by the wobble
    expected = t[np.nonzero(np.abs(e1 - e1[-1]) > 0.02 * abs(e1[0] - e1[-1]))[0][-1] + 1]
    assert ts[0] == expected
