"""Building and running experiments: default gains against the closed loop they promise, the
disturbance and sensor wrappers against their definitions, mismatch, determinism, the resolved file."""

import dataclasses
import copy

import numpy as np
import pytest

import torquelab as tl
from exp_helpers import BASE
from torquelab.experiment import build, default_gains, resolved, validate
from torquelab.experiment._run import simulate_built
from torquelab.experiment._wrappers import Monitor, StopRequest

# continuous-time runs at rtol 1e-10: the linear closed loops below are matched to this
CLOSED_FORM_TOL = 1e-6  # rad, on errors of 0.1 rad
ROUND_OFF = 1e-12


def experiment(**changes):
    data = copy.deepcopy(BASE)
    for key, value in changes.items():
        data[key] = value
    return build(validate(data))


def pendulum_step(controller, omega, *, duration=1.5):
    """A 1-dof pendulum with a geared motor: M and B constant, so PD + gravity is exactly linear."""
    return experiment(robot={"name": "pendulum", "options": {"actuators": True}}, initial={"q": [0.0]},
                      controller={"name": controller, "bandwidth": omega}, reference={"kind": "setpoint", "q": [0.1]},
                      duration=duration, control_period=None,
                      integrator={"method": "DOP853", "rtol": 1e-11, "atol": 1e-12, "output_period": 0.01})


@pytest.mark.parametrize("omega", [20.0, 5.0])
def test_pd_gravity_default_gains_give_the_promised_closed_loop(omega):
    """m e'' + (kd + b) e' + kp e = 0 with the default gains: a double root at -omega when the motor
    damps less than 2 omega m (omega = 20), roots -omega and -(c/m - omega) when it damps more (omega = 5)."""
    b_ = pendulum_step("PDGravity", omega)
    m = b_.plant.mass_matrix([0.0])[0, 0]
    b = b_.plant.damping[0, 0]
    assert (b > 2 * omega * m) == (omega == 5.0)  # one case per branch of the rule
    res = simulate_built(b_)
    assert res.success
    e0, t = -0.1, res.t
    if omega == 20.0:
        expected = e0 * (1 + omega * t) * np.exp(-omega * t)
    else:
        c = b + b_.law.kd[0]
        r1, r2 = -omega, -(c / m - omega)
        expected = e0 * (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r2 - r1)
    np.testing.assert_allclose(res.error[:, 0], expected, atol=CLOSED_FORM_TOL)


@pytest.mark.parametrize("zeta", [0.7, 1.0, 2.0])
@pytest.mark.parametrize("robot", ["planar2", "puma560"])
def test_pid_default_gains_place_the_roots(robot, zeta):
    r = tl.robots.load(robot)
    q0 = np.zeros(r.n)
    w = 8.0
    g = default_gains("PID", r, q0, bandwidth=w, damping_ratio=zeta)
    m, b = np.diag(r.mass_matrix(q0)), np.diag(r.damping)
    for i in range(r.n):
        roots = np.sort_complex(np.roots([m[i], g["kd"][i] + b[i], g["kp"][i], g["ki"][i]]))
        full = (2 * zeta + 1) * w * m[i]
        if b[i] <= full:
            expected = np.roots(np.polymul([1, w], [1, 2 * zeta * w, w * w]))
        else:  # the motor overdamps: a double root at -omega and a fast one
            a = b[i] + g["kd"][i] - 2 * m[i] * w
            expected = np.array([-w, -w, -a / m[i]])
        np.testing.assert_allclose(roots, np.sort_complex(expected.astype(complex)), rtol=1e-5, atol=1e-6)


def test_computed_torque_and_constant_torque_defaults():
    r = tl.robots.load("puma560")
    q0 = r.poses["qn"]
    ct = default_gains("ComputedTorque", r, q0, bandwidth=20.0, damping_ratio=0.5)
    assert ct == {"kp": [400.0] * 6, "kd": [20.0] * 6}
    u0 = default_gains("ConstantTorque", r, q0)["u0"]
    np.testing.assert_array_equal(u0, r.gravity_torque(q0))
    with pytest.raises(ValueError, match="has no default gains"):
        default_gains("VoltageDrive", r, q0)
    with pytest.raises(ValueError, match="bandwidth"):
        default_gains("PD", r, q0, bandwidth=1e200)


def test_constant_torque_default_holds_the_arm_where_it_starts():
    b = experiment(initial={"q": [0.3, -0.4]}, controller={"name": "ConstantTorque"}, duration=0.5)
    res = simulate_built(b)
    assert np.abs(res.q - [0.3, -0.4]).max() < 1e-9  # u = g(q0) with an exact model: at rest


def test_a_constant_disturbance_moves_the_rest_point_by_d_over_kp():
    """PD + gravity with an exact model at rest: kp e = d, so e = d / kp."""
    d = [3.0, -1.0]
    b = experiment(disturbances=[{"kind": "constant", "torque": d}], duration=6.0)
    res = simulate_built(b)
    np.testing.assert_allclose(res.final_error, np.array(d) / b.law.kp, atol=1e-6)
    np.testing.assert_allclose(res.u_commanded[0] - b.law.controller(0, res.q[0], res.qd[0], b.reference(0), [])[0],
                               d, atol=ROUND_OFF)


def test_a_step_disturbance_changes_nothing_before_it_starts():
    # a zero disturbance: the same (general) loop as the step's, so the samples before it agree bit for bit
    # (an undisturbed experiment takes the compiled loop, equal to round-off)
    quiet = simulate_built(experiment(disturbances=[{"kind": "constant", "torque": 0.0}]))
    step = simulate_built(experiment(disturbances=[{"kind": "step", "torque": 2.0, "time": 0.1, "end": 0.15}]))
    k = int(round(0.1 / 1e-3))
    np.testing.assert_array_equal(step.q[: k + 1], quiet.q[: k + 1])  # the torque acts from sample k on
    assert not np.array_equal(step.q[k + 2], quiet.q[k + 2])
    d = step.u_commanded - quiet.u_commanded
    assert np.all(d[k + 1 : k + 2] != 0)


def test_a_disturbance_on_a_voltage_law_is_the_same_torque():
    base = {"robot": {"name": "puma560"}, "initial": {"q": "qz"}, "reference": {"kind": "setpoint", "q": "qn"},
            "controller": {"name": "VoltageDrive"}, "duration": 0.01}
    d = [1.0, 2.0, 3.0, 0.1, 0.2, 0.3]
    clean = simulate_built(build(validate(base)))
    hit = simulate_built(build(validate({**base, "disturbances": [{"kind": "constant", "torque": d}]})))
    np.testing.assert_allclose(hit.u_commanded[0] - clean.u_commanded[0], d, rtol=1e-12, atol=1e-9)


def test_the_encoder_quantises_q_and_qd_to_its_resolution():
    b = experiment(measurement={"encoder_counts": 1000}, duration=0.05)
    sensor = b.controller
    dq, dqd = 2 * np.pi / 1000, 2 * np.pi / 1000 / 1e-3
    rng = np.random.default_rng(0)
    for _ in range(20):
        q, qd = rng.uniform(-3, 3, 2), rng.uniform(-30, 30, 2)
        qm, qdm = sensor.measure(0.01, q, qd)
        np.testing.assert_allclose(qm / dq, np.round(qm / dq), atol=1e-9)
        np.testing.assert_allclose(qdm / dqd, np.round(qdm / dqd), atol=1e-9)
        assert np.all(np.abs(qm - q) <= dq / 2 + 1e-12) and np.all(np.abs(qdm - qd) <= dqd / 2 + 1e-9)


def test_noise_is_one_draw_per_sample_with_the_given_spread():
    sigma = [1e-3, 2e-3]
    b = experiment(measurement={"q_noise": sigma, "qd_noise": 0.0}, duration=4.0)
    sensor = b.controller
    q = np.zeros(2)
    draws = np.array([sensor.measure(k * 1e-3, q, q)[0] for k in range(4001)])
    again = np.array([sensor.measure(k * 1e-3 + 1e-7, q, q)[0] for k in range(4001)])  # same sample, same draw
    np.testing.assert_array_equal(draws, again)
    np.testing.assert_allclose(draws.std(axis=0), sigma, rtol=0.05)  # 4001 draws: ~1.1 % standard error
    assert abs(np.corrcoef(draws[:-1, 0], draws[1:, 0])[0, 1]) < 0.1  # white


def test_the_same_seed_gives_bit_identical_runs_and_another_seed_does_not():
    noisy = dict(model={"perturbation": 0.2, "mass_error": 0.1}, measurement={"q_noise": 1e-3, "encoder_counts": 2048},
                 disturbances=[{"kind": "sinusoid", "amplitude": 1.0, "frequency": 2.0}], duration=0.3)
    a = simulate_built(experiment(seed=3, **noisy))
    b = simulate_built(experiment(seed=3, **noisy))
    c = simulate_built(experiment(seed=4, **noisy))
    for name in ("q", "qd", "u", "u_commanded"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.q, c.q)


def test_mismatch_models():
    plant = tl.robots.load("planar2")
    scaled = experiment(model={"mass_scale": 1.2}).model
    np.testing.assert_allclose(scaled.parameters[:20], 1.2 * plant.parameters[:20], rtol=1e-12)
    pert = experiment(seed=5, model={"perturbation": 0.3}).model
    np.testing.assert_array_equal(pert.parameters, plant.perturbed(0.3, seed=5).parameters)
    carried = experiment(robot={"name": "planar2", "payload": {"mass": 2.0}})
    assert carried.plant.parameters[10] == pytest.approx(plant.parameters[10] + 2.0)  # link 2's mass
    np.testing.assert_array_equal(carried.model.parameters, plant.parameters)  # unmodelled
    known = experiment(robot={"name": "planar2", "payload": {"mass": 2.0}}, model={"payload_known": True})
    np.testing.assert_array_equal(known.model.parameters, known.plant.parameters)
    assert experiment().model is experiment().plant or np.array_equal(experiment().model.parameters,
                                                                       plant.parameters)


def test_the_resolved_experiment_rebuilds_the_same_run():
    b = experiment(controller={"name": "PID", "bandwidth": 6.0}, duration=0.3)
    data = resolved(b)
    assert data["controller"]["ki"] == b.law.ki.tolist() and data["integrator"]["substeps"] == 1
    again = build(validate(data))
    r1, r2 = simulate_built(b), simulate_built(again)
    np.testing.assert_array_equal(r1.q, r2.q)
    np.testing.assert_array_equal(r1.z, r2.z)


def test_a_stop_request_ends_the_run_marked_interrupted():
    b = experiment(duration=1.0)
    stop = StopRequest()
    seen = []

    def progress(t):
        seen.append(t)
        if t >= 0.25:
            stop.request()

    res = simulate_built(b, stop=stop, progress=progress)
    assert res.path == "fast"  # the compiled loop runs in pieces between the monitor's reports
    assert res.status == 5 and not res.success and "interrupted" in res.message
    assert 0.25 <= res.t[-1] < 0.3 and np.all(np.isfinite(res.u))
    full = simulate_built(b)
    np.testing.assert_array_equal(res.q, full.q[: len(res.t)])  # what was kept is what ran
    assert seen == sorted(seen) and seen[0] == 0.0
    # the general loop (the same law as a user's subclass) reports at the same times and stops at the same sample
    parent = type(b.law)
    user = type("UserPDGravity", (parent,), {"controller": lambda self, *a: parent.controller(self, *a)})
    law = user.__new__(user)
    law.__dict__.update(b.law.__dict__)
    stop, general_seen = StopRequest(), []

    def progress_general(t):
        general_seen.append(t)
        if t >= 0.25:
            stop.request()

    slow = simulate_built(dataclasses.replace(b, controller=law), stop=stop, progress=progress_general)
    assert slow.path == "general" and slow.status == 5 and slow.message == res.message
    assert general_seen == seen and np.array_equal(slow.t, res.t)
    np.testing.assert_allclose(slow.q, res.q, rtol=0, atol=1e-12)


def test_a_continuous_run_stops_too_and_keeps_its_samples():
    b = experiment(duration=1.0, control_period=None)
    stop = StopRequest()
    res = simulate_built(b, stop=stop, progress=lambda t: stop.request() if t > 0.4 else None)
    assert res.status == 5 and 0.3 < res.t[-1] < 0.5 and np.all(np.isfinite(res.u))


def test_the_monitor_keeps_the_law_spec():
    b = experiment()
    assert Monitor(b.controller, StopRequest()).spec() == b.law.spec()
    noisy = experiment(measurement={"q_noise": 0.1})
    assert noisy.controller.spec() is None  # a noisy run is rebuilt from its experiment file


_PUMA_DRIVE = dict(robot={"name": "puma560"}, initial={"q": [0.0] * 6},
                   controller={"name": "VoltageDrive", "torque_controller": {
                       "name": "PDGravity", "kp": [400.0, 800.0, 400.0, 40.0, 40.0, 40.0],
                       "kd": [30.0, 30.0, 20.0, 2.0, 2.0, 2.0]}},
                   reference={"kind": "setpoint", "q": [0.2, -0.3, 0.1, 0.1, 0.0, 0.1]})


@pytest.mark.parametrize("changes", [
    dict(disturbances=[{"kind": "constant", "torque": [1.0, -0.5]},
                       {"kind": "step", "torque": 2.0, "time": 0.05, "end": 0.1},
                       {"kind": "step", "torque": [0.0, -1.0], "time": 0.12},
                       {"kind": "sinusoid", "amplitude": [0.5, 0.2], "frequency": [3.0, 5.0], "phase": [0.1, 0.0]}]),
    dict(measurement={"q_noise": 1e-3, "qd_noise": 1e-2}),
    dict(measurement={"q_noise": 1e-4, "encoder_counts": 4096},
         disturbances=[{"kind": "sinusoid", "amplitude": 1.0, "frequency": 2.0, "phase": 0.0}]),
    dict(_PUMA_DRIVE, disturbances=[{"kind": "step", "torque": 5.0, "time": 0.05}],
         measurement={"qd_noise": 1e-3}),
], ids=["disturbances", "noise", "encoder-and-sinusoid", "voltage-drive"])
def test_disturbed_and_noisy_experiments_take_the_fast_path_with_the_same_answer(changes, monkeypatch):
    """The experiment's wrappers are compiled around the law: the same run as the general loop's (to round-off;
    the noise draws are the same arrays, so noisy runs agree too), and the same messages."""
    from torquelab.sim import _fast

    b = experiment(**changes, duration=0.3)
    fast = simulate_built(b)
    monkeypatch.setattr(_fast, "_numba_available", lambda: False)
    slow = simulate_built(b)
    assert fast.path == "fast" and slow.path == "general"
    assert fast.message == slow.message and fast.status == slow.status and len(fast.t) == len(slow.t)
    for name in ("q", "qd", "u", "u_commanded"):
        a, c = getattr(fast, name), getattr(slow, name)
        assert np.abs(a - c).max() <= 1e-9 * max(np.abs(c).max(), 1.0), name
    assert np.abs(fast.u_commanded - simulate_built(experiment(**{k: v for k, v in changes.items()
                                                                    if k not in ("disturbances", "measurement")},
                                                                 duration=0.3)).u_commanded).max() > 1e-3


def test_a_subclassed_or_patched_wrapper_runs_the_general_loop():
    """Only the experiment's own wrapper classes are compiled around a law: a subclass (which may change what
    the wrapper does) or an instance whose controller was replaced is a user's law."""
    from torquelab.experiment._wrappers import Disturbed

    b = experiment(disturbances=[{"kind": "constant", "torque": [1.0, 0.0]}], duration=0.05)
    assert simulate_built(b).path == "fast"

    class Doubled(Disturbed):
        def controller(self, t, q, qd, ref, z):
            u, z_out = super().controller(t, q, qd, ref, z)
            return 2.0 * u, z_out

    doubled = Doubled(b.controller.inner, b.controller.disturbance)
    res = simulate_built(dataclasses.replace(b, controller=doubled))
    assert res.path == "general"
    plain = simulate_built(b)
    np.testing.assert_allclose(res.u_commanded[0], 2.0 * plain.u_commanded[0], rtol=1e-12)
    patched = Disturbed(b.controller.inner, b.controller.disturbance)
    patched.controller = lambda t, q, qd, ref, z: (np.zeros(2), np.zeros(0))
    assert simulate_built(dataclasses.replace(b, controller=patched)).path == "general"
    # a disturbance that is not its terms (a subclass with its own d(t)): evaluated by the general loop
    from torquelab.experiment._wrappers import Disturbance

    class Pulse(Disturbance):
        def __call__(self, t):
            return np.full(self.n, 5.0 if t > 0.02 else 0.0)

    pulsed = simulate_built(dataclasses.replace(b, controller=Disturbed(b.controller.inner, Pulse([], 2))))
    assert pulsed.path == "general" and np.abs(pulsed.u_commanded[-1] - plain.u_commanded[-1]).max() > 1.0


def test_the_first_compiled_run_says_it_compiles(monkeypatch):
    """A run whose preparation takes long (numba compiling the law's step or the loop) tells the user, once, while
    it compiles; a warm one says nothing."""
    import time

    from torquelab.sim import _fast

    b = experiment(duration=0.05)
    heard = []
    simulate_built(b, notice=heard.append)
    assert heard == []  # compiled or loaded in this process by now: well under the notice's delay
    real = _fast.check_compiled

    def slow_compile(*args, **kwargs):  # as a compile that takes longer than the notice's delay
        time.sleep(5 * _fast._NOTICE_AFTER)
        return real(*args, **kwargs)

    monkeypatch.setattr(_fast, "check_compiled", slow_compile)
    res = simulate_built(b, notice=heard.append)
    assert res.path == "fast" and heard == [_fast.COMPILING]
    simulate_built(b)  # no notice callback: nothing to say it to
    assert len(heard) == 1


def test_the_wrappers_pass_on_the_task_frame_and_rows():
    """A task law inside the experiment's wrappers logs the frame it controls and its task rows (position only)."""
    puma = tl.robots.load("puma560")
    q0 = np.array(puma.poses["qn"])
    law = tl.control.TaskSpaceInverseDynamics(puma, 200.0, 28.0, frame="link5", position_only=True)
    P = puma.kernel().frame_pose(q0, puma.frame_id("link5"))
    circle = tl.trajectory.circle(P[:3, 3], 0.02, [0, 0, 1], 1.0)
    bare = tl.simulate(puma, law, circle, t_final=0.1, q0=q0)
    watched = tl.simulate(puma, Monitor(law, StopRequest()), circle, t_final=0.1, q0=q0)
    assert watched.task_frame == bare.task_frame == "link5"
    np.testing.assert_array_equal(watched.sigma_min, bare.sigma_min)
    np.testing.assert_array_equal(watched.q, bare.q)


@pytest.mark.parametrize("with_progress", [False, True])
def test_a_stop_requested_before_the_run_stops_it_at_once_on_both_paths(monkeypatch, with_progress):
    """As the general loop's monitor: NaN at sample 0, one sample kept, status 5, stop time 0."""
    from torquelab.sim import _fast

    b = experiment(duration=1.0)
    runs = []
    for numba in (True, False):
        monkeypatch.setattr(_fast, "_numba_available", lambda n=numba: n)
        stop = StopRequest()
        stop.request()
        res = simulate_built(b, stop=stop, progress=(lambda t: None) if with_progress else None)
        assert res.status == 5 and len(res.t) == 1 and stop.at == 0.0
        runs.append(res)
    assert [r.path for r in runs] == ["fast", "general"] and runs[0].message == runs[1].message
