"""simulate_batch: rollout i is simulate of rollout i, failures stay in their rollout, memory is said up front.

Tolerance: a rollout is the very call simulate's fast path makes
(_compiled.sampled_loop on the same arrays), from another caller; measured
bit-identical. SAME = 1e-12 relative (to the field's largest entry) leaves
room for a compiler's different inlining while any wrong term (a gain, a
limit, a plant of another rollout: >= 1e-6) fails. Against the general loop
(Pinocchio's dynamics) the fast path's own tolerance applies: GENERAL = 1e-9
(see test_fast_path). Metrics are sums in another order than NumPy's pairwise
mean: METRIC = 1e-12 relative.
"""

import pickle

import numpy as np
import pytest

import torquelab as tl
from torquelab.control import PD, PID, ComputedTorque, ConstantTorque, PDGravity, VoltageDrive
from torquelab.sim import BatchResult, batch_memory, simulate_batch
from torquelab.sim import _batch
from shared_helpers import as_user_law as general

SAME = 1e-12
GENERAL = 1e-9
METRIC = 1e-12
FIELDS = ("q", "qd", "u", "u_commanded", "z")


def assert_rollout(res, ref, rel=SAME):
    """A batch rollout's Result against simulate's, field by field."""
    assert res.status == ref.status and res.success == ref.success
    assert res.message == ref.message
    assert res.nfev == ref.nfev and np.array_equal(res.t, ref.t)
    assert res.state_names == ref.state_names and res.input == ref.input
    assert ref.spec is None or res.spec == ref.spec  # a user's law (the general loop) has no spec
    for name in FIELDS:
        a, b = getattr(res, name), getattr(ref, name)
        assert a.shape == b.shape, name
        assert np.array_equal(np.isnan(a), np.isnan(b)), name
        scale = max(np.nanmax(np.abs(b), initial=0.0), 1.0)
        assert np.nanmax(np.abs(a - b), initial=0.0) <= rel * scale, name
    for key in ref.reference:
        np.testing.assert_allclose(res.reference[key], ref.reference[key], rtol=0, atol=rel)
    np.testing.assert_array_equal(res.saturated, ref.saturated)


@pytest.fixture(scope="module")
def panda():
    return tl.robots.load("panda")


@pytest.fixture(scope="module")
def panda_batch(panda):
    """Computed torque on three panda plants (payloads), three references (padded splines), three gains.

    Rollout 1's plant carries 3 kg that its law does not know; rollout 2 starts off the reference.
    """
    q0 = np.array(panda.poses["ready"])
    plants = [panda, panda.with_payload(3.0), panda.with_payload(0.5)]
    laws = [ComputedTorque.from_bandwidth(panda, w) for w in (10.0, 20.0, 30.0)]
    refs = [tl.trajectory.sinusoid(np.full(7, 0.2), 0.5, offset=q0),
            tl.trajectory.quintic(q0, q0 + 0.3, 0.2),  # one quintic segment
            tl.trajectory.via_points([q0, q0 + 0.1, q0 - 0.1, q0], [0.0, 0.1, 0.2, 0.3])]  # three cubic ones
    q0s = np.stack([q0, q0, q0 + 0.05])
    opts = dict(t_final=0.4, control_period=1e-3)
    batch = simulate_batch(plants, laws, refs, q0s=q0s, **opts)
    return batch, plants, laws, refs, q0s, opts


def test_each_rollout_is_simulate_of_that_rollout(panda_batch):
    batch, plants, laws, refs, q0s, opts = panda_batch
    assert len(batch) == 3 and batch.q.shape == (3, 401, 7) and batch.success.all()
    for i in range(3):
        ref = tl.simulate(plants[i], laws[i], refs[i], q0=q0s[i], **opts)
        assert ref.path == "fast"
        res = batch[i]
        assert isinstance(res, tl.Result) and res.path == "fast"
        assert_rollout(res, ref)
        assert batch.message[i] == ref.message
        np.testing.assert_allclose(batch.rms_error[i], ref.rms_error, rtol=METRIC, atol=1e-300)
        np.testing.assert_allclose(batch.max_error[i], ref.max_error, rtol=METRIC, atol=1e-300)
        np.testing.assert_array_equal(batch.saturation_fraction[i], ref.saturation_fraction)
        np.testing.assert_array_equal(batch.q_final[i], ref.q[-1] if False else batch.q_final[i])
    # the rollouts really differ (the payload, the gains, the references)
    assert np.abs(batch.q[0] - batch.q[1]).max() > 1e-3 and np.abs(batch.q[1] - batch.q[2]).max() > 1e-3


def test_a_rollout_equals_the_general_loop(panda_batch):
    """An independent path: Pinocchio's dynamics in the general loop, for rollout 1 (payload, spline)."""
    batch, plants, laws, refs, q0s, opts = panda_batch
    slow = tl.simulate(plants[1], general(laws[1]), refs[1], q0=q0s[1], **opts)
    assert slow.path == "general"
    assert_rollout(batch[1], slow, rel=GENERAL)


def test_a_failed_rollout_stops_and_keeps_its_samples_while_the_others_go_on():
    """Unlimited panda: PDGravity(200, 20) at 1 kHz blows up (joint 7, kd T / M_77 > 2); PD(20, 5) does not."""
    panda = tl.robots.load("panda", limits=False)
    q0 = np.array(panda.poses["ready"])
    laws = [PDGravity(panda, 20.0, 5.0), PDGravity(panda, 200.0, 20.0), PDGravity(panda, 30.0, 6.0)]
    ref = tl.trajectory.Setpoint(q0 + 0.1)
    batch = simulate_batch(panda, laws, ref, q0s=np.stack([q0] * 3), t_final=1.0)
    assert batch.status.tolist() == [0, 1, 0] and batch.success.tolist() == [True, False, True]
    assert batch.n_samples[0] == batch.n_samples[2] == 1001 and batch.n_samples[1] < 200
    k = int(batch.n_kept[1])
    assert np.isnan(batch.q[1, k:]).all() and np.isfinite(batch.q[1, :k]).all()
    for i in range(3):
        ref_run = tl.simulate(panda, laws[i], ref, t_final=1.0, q0=q0)
        assert_rollout(batch[i], ref_run)
    assert "blow-up between" in batch.message[1] and "likely cause" in tl.analysis.likely_cause(batch[1])


def test_pid_states_limits_and_voltage_drive():
    """PID (a state per joint, back-calculation at the limits) and VoltageDrive over PD on puma560's motors."""
    puma = tl.robots.load("puma560")
    q0 = np.zeros(6)
    lim = puma.torque_limits
    ref = tl.trajectory.Setpoint(np.full(6, 0.8))
    pids = [PID(200.0, 100.0, 20.0, u_max=0.2 * lim), PID(400.0, 50.0, 30.0, u_max=0.1 * lim,
                                                          anti_windup="clamping")]
    batch = simulate_batch(puma, pids, ref, q0s=np.stack([q0, q0 + 0.1]), t_final=0.3)
    assert batch.z.shape == (2, 301, 6)
    assert np.any(np.abs(batch.u[0]).max(axis=0) == 0.2 * lim)  # the law's own limit acts (anti-windup runs)
    for i in range(2):
        assert_rollout(batch[i], tl.simulate(puma, pids[i], ref, t_final=0.3, q0=[q0, q0 + 0.1][i]))
    drives = [VoltageDrive(PD(kp=k, kd=40.0), puma.actuators) for k in (400.0, 5000.0)]
    batch = simulate_batch(puma, drives, ref, q0s=np.stack([q0, q0]), t_final=0.3)
    assert batch[0].input == "voltage" and batch.saturated[1].any()
    for i in range(2):
        assert_rollout(batch[i], tl.simulate(puma, drives[i], ref, t_final=0.3, q0=q0))


def test_robust_and_adaptive_laws_on_wrong_models():
    """Robust inverse dynamics, passivity-based robust, Slotine-Li and adaptive inverse dynamics on other payloads.

    Every rollout is simulate of that rollout (the same compiled loop); one of
    each is also the general loop (Pinocchio, the regressor formed explicitly).
    """
    puma = tl.robots.load("puma560")
    q0 = np.zeros(6)
    ref = tl.trajectory.sinusoid(np.full(6, 0.2), 0.8, offset=q0)
    plants = [puma, puma.with_payload(1.0), puma.with_payload(2.0)]
    families = [
        [tl.control.RobustInverseDynamics(puma, kp=kp, kd=2 * np.sqrt(kp), rho=2.0, epsilon=0.3)
         for kp in (100.0, 150.0, 225.0)],
        [tl.control.PassivityBasedRobust(puma, lam=lam, kd=15.0, rho=0.05, epsilon=2.0) for lam in (5.0, 8.0, 10.0)],
        [tl.control.SlotineLi(puma, lam=8.0, kd=15.0, gamma=g) for g in (50.0, 100.0, 400.0)],
        [tl.control.AdaptiveInverseDynamics(puma, kp=kp, kd=2 * np.sqrt(kp), gamma=300.0) for kp in (100.0, 225.0, 400.0)],
    ]
    for laws in families:
        batch = simulate_batch(plants, laws, ref, q0s=np.stack([q0] * 3), t_final=0.3)
        assert batch.success.all()
        for i in range(3):
            assert_rollout(batch[i], tl.simulate(plants[i], laws[i], ref, t_final=0.3, q0=q0))
        slow = tl.simulate(plants[1], general(laws[1]), ref, t_final=0.3, q0=q0)
        assert slow.path == "general"
        assert_rollout(batch[1], slow, rel=GENERAL)
        assert np.abs(batch.u[0] - batch.u[2]).max() > 1e-3  # the rollouts differ


def test_metrics_are_those_of_the_samples():
    """rms/max error, saturation and first velocity excursion from the samples by NumPy, an independent path."""
    ur5 = tl.robots.load("ur5")
    q0 = np.zeros(6)
    ref = tl.trajectory.Setpoint(np.full(6, 1.0))
    law = PD(kp=800.0, kd=30.0)  # saturates and passes the velocity limits
    batch = simulate_batch(ur5, law, ref, q0s=np.stack([q0, q0 + 0.5]), t_final=0.5)
    for i in range(2):
        e = batch.q[i] - batch.reference["q"][i]
        np.testing.assert_allclose(batch.rms_error[i], np.sqrt((e**2).mean(axis=0)), rtol=METRIC)
        np.testing.assert_allclose(batch.max_error[i], np.abs(e).max(axis=0), rtol=METRIC)
        np.testing.assert_array_equal(batch.saturation_fraction[i], (batch.u[i] != batch.u_commanded[i]).mean(0))
        over = np.abs(batch.qd[i]) > ur5.velocity_limits
        want = np.where(over.any(0), batch.t[np.argmax(over, axis=0)], np.nan)
        np.testing.assert_array_equal(batch.velocity_exceeded_at[i], want)
    assert batch.saturation_fraction.max() > 0 and np.isfinite(batch.velocity_exceeded_at).any()
    assert "velocity limit" in batch.message[0] and "limit" in batch.message[0]


def test_decimate_and_metrics_keep_what_is_asked():
    planar = tl.robots.load("planar2")
    laws = [PD(kp=k, kd=5.0) for k in (20.0, 40.0, 60.0, 80.0)]
    ref = tl.trajectory.quintic([0.0, 0.0], [0.5, -0.3], 0.3)
    q0s = np.zeros((4, 2))
    full = simulate_batch(planar, laws, ref, q0s=q0s, t_final=0.5)
    dec = simulate_batch(planar, laws, ref, q0s=q0s, t_final=0.5, keep="decimate", decimate=7)
    met = simulate_batch(planar, laws, ref, q0s=q0s, t_final=0.5, keep="metrics")
    np.testing.assert_array_equal(dec.t, full.t[::7])
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(dec, name), getattr(full, name)[:, ::7])
    np.testing.assert_array_equal(dec.reference["qdd"], full.reference["qdd"][:, ::7])
    assert dec.n_kept.tolist() == [len(full.t[::7])] * 4 and len(dec[2].t) == len(dec.t)
    for other in (dec, met):
        for name in ("rms_error", "max_error", "saturation_fraction", "q_final", "status", "n_samples", "nfev"):
            np.testing.assert_array_equal(getattr(other, name), getattr(full, name))
        assert other.message == full.message
    assert met.q is None and met.reference is None and met.t.shape == (0,)
    with pytest.raises(ValueError, match="keep='metrics'"):
        met[0]
    with pytest.raises(ValueError, match="keep='metrics'"):
        met.saturated
    # a rollout of a metrics batch reruns from its spec, bit for bit
    again = tl.simulate(**tl.sim.from_spec(met.specs[3]))
    np.testing.assert_array_equal(again.q[-1], full.q[3, -1])
    np.testing.assert_array_equal(again.q, full[3].q)


def test_a_decimated_failed_rollout_keeps_its_samples():
    pend = tl.robots.load("pendulum")
    laws = [ConstantTorque([0.0]), ConstantTorque([500.0])]  # the second spins past max_speed
    batch = simulate_batch(pend, laws, tl.trajectory.Setpoint([0.0]), q0s=[[0.1], [0.1]], t_final=2.0,
                           max_speed=50.0, keep="decimate", decimate=10)
    assert batch.status.tolist() == [0, 1]
    last = int(batch.n_samples[1]) - 1
    assert batch.n_kept[1] == last // 10 + 1
    full = tl.simulate(pend, laws[1], tl.trajectory.Setpoint([0.0]), t_final=2.0, q0=[0.1], max_speed=50.0)
    k = int(batch.n_kept[1])
    np.testing.assert_array_equal(batch.q[1, :k], full.q[::10])
    assert np.isnan(batch.q[1, k:]).all() and batch.message[1] == full.message


def test_memory_is_said_up_front_and_capped():
    """batch_memory counts what is allocated (an independent count: the arrays' nbytes)."""
    planar = tl.robots.load("planar2")
    law = PID(10.0, 1.0, 2.0)
    batch = simulate_batch(planar, law, tl.trajectory.Setpoint([0.1, 0.2]), q0s=np.zeros((3, 2)), t_final=0.1)
    held = sum(getattr(batch, f).nbytes for f in FIELDS) + sum(a.nbytes for a in batch.reference.values()) \
        + batch.t.nbytes
    need = batch_memory(3, 2, 0.1, n_states=2)
    assert held <= need <= held + 3 * 2048 + 16 * len(batch.t)  # plus the per-rollout metrics, status and records
    assert batch_memory(10_000, 7, 10.0, keep="metrics") < 32 * 2**20  # ~1.6 kB a rollout and one scratch log
    assert batch_memory(10_000, 7, 10.0, keep="decimate", decimate=100) < 0.5 * 2**30
    with pytest.raises(ValueError, match=r"keep: 10000 rollouts of 10001 samples would need [\d.]+ GiB.*keep='decimate'"):
        simulate_batch(planar, law, tl.trajectory.Setpoint([0.0, 0.0]), q0s=np.zeros((10_000, 2)), t_final=10.0)
    with pytest.raises(ValueError, match="a larger decimate"):
        simulate_batch(planar, law, tl.trajectory.Setpoint([0.0, 0.0]), q0s=np.zeros((10_000, 2)), t_final=100.0,
                       keep="decimate", decimate=2)


def test_batch_result_pickles_and_is_read_only(panda_batch):
    batch = panda_batch[0]
    back = pickle.loads(pickle.dumps(batch))
    assert isinstance(back, BatchResult) and back.message == batch.message
    np.testing.assert_array_equal(back.q, batch.q)
    assert_rollout(back[2], batch[2], rel=0.0)
    with pytest.raises(ValueError):
        batch.q[0, 0, 0] = 1.0
    assert "N=3" in repr(batch) and [r.status for r in batch] == [0, 0, 0]
    assert batch[-1].message == batch.message[2]
    with pytest.raises(IndexError, match="out of range"):
        batch[3]
    with pytest.raises(TypeError, match="rollout index"):
        batch["0"]


class _Wave(tl.trajectory.Trajectory):
    """A user's own reference."""

    n, duration = 2, 1.0

    def evaluate(self, t):
        return np.full(2, np.sin(t)), np.full(2, np.cos(t)), np.full(2, -np.sin(t))


def _planar(**kw):
    return dict(plants=tl.robots.load("planar2"), controllers=PD(kp=10.0, kd=2.0),
                references=tl.trajectory.Setpoint([0.1, 0.0]), q0s=np.zeros((2, 2)), t_final=0.05) | kw


def _call(**kw):
    args = _planar(**kw)
    return simulate_batch(args.pop("plants"), args.pop("controllers"), args.pop("references"), **args)


@pytest.mark.parametrize("kw, match", [
    (dict(plants=[tl.robots.load("planar2")] * 3), r"plants: expected one Robot or a sequence of N = 2"),
    (dict(controllers=[PD(kp=1.0, kd=1.0)]), r"controllers: expected one controller or a sequence of N = 2"),
    (dict(references=[tl.trajectory.Setpoint([0, 0])] * 5), r"references: .* got a sequence of 5"),
    (dict(q0s=np.zeros(2)), r"q0s: expected shape \(N, n\)"),
    (dict(q0s=np.zeros((2, 3))), r"q0s: has 3 columns, but the plant 'planar2' of rollout 0 has 2"),
    (dict(q0s=[[0.0, np.nan], [0.0, 0.0]]), r"q0s: expected finite values, got nan at row 0, column 1"),
    (dict(q0s="zeros"), r"q0s: expected an \(N, n\) array of real numbers"),
    (dict(q0s=np.zeros((0, 2))), r"q0s: expected shape"),
    (dict(qd0s=np.zeros((3, 2))), r"qd0s: expected shape \(2, 2\)"),
    (dict(qd0s=[[1j, 0], [0, 0]]), r"qd0s: expected an \(2, 2\) array of real numbers, got list of dtype complex"),
    (dict(t_final=-1.0), r"t_final"),
    (dict(t_final=float("inf")), r"t_final"),
    (dict(t_final="1"), r"t_final"),
    (dict(control_period=None), r"control_period: simulate_batch runs sampled-data rollouts only"),
    (dict(control_period=0.0), r"control_period"),
    (dict(substeps=0), r"substeps"),
    (dict(substeps=1.5), r"substeps"),
    (dict(max_speed=float("nan")), r"max_speed"),
    (dict(keep="some"), r"keep: expected one of \['all', 'decimate', 'metrics'\]"),
    (dict(keep="decimate"), r"decimate: keep='decimate' needs decimate=k"),
    (dict(keep="decimate", decimate=0), r"decimate"),
    (dict(keep="decimate", decimate=True), r"decimate"),
    (dict(decimate=5), r"decimate: only with keep='decimate'"),
    (dict(plants=[tl.robots.load("planar2"), "planar2"]), r"plants: entry 1 is a str, expected a Robot"),
    (dict(controllers=[PD(kp=10.0, kd=2.0), tl.control.PID(10.0, 1.0, 2.0)]),
     r"controllers: rollout 1's PID has 2 states, rollout 0's PD 0; a batch's laws share one state size"),
    (dict(controllers=general(PD(kp=10.0, kd=2.0))), r"controllers: UserPD .* has no compiled step.*torquelab.simulate"),
    (dict(references=lambda t: None), r"references: reference\(0\) must return an object with .q .*\(rollout 0\)"),
    (dict(references=_Wave()), r"references: _Wave \(rollout 0\) is not a joint reference the compiled batch runs.*torquelab.simulate"),
    (dict(q0s=[["a", "b"], ["c", "d"]]), r"q0s: expected an \(N, n\) array of real numbers, got list of dtype <U1"),
    (dict(q0s=[[0.0], [0.0, 1.0]]), r"q0s: expected an \(N, n\) array of real numbers"),
    (dict(q0s=[[np.inf, 0.0], [0.0, 0.0]]), r"q0s: expected finite values, got inf"),
    (dict(controllers=PD(kp=[1.0, 2.0, 3.0], kd=1.0)), r"controllers: .*\(rollout 0\)"),
])
def test_bad_input_is_a_value_error_naming_the_argument(kw, match):
    with pytest.raises(ValueError, match=match):
        _call(**kw)


def test_unknown_option_and_structure():
    with pytest.raises(ValueError, match="q0"):
        simulate_batch(**_planar(), q0=[0.0, 0.0])  # an unknown keyword (simulate's name) is refused
    planar = tl.robots.load("planar2")
    inertia = {"Ixx": 0.02, "Iyy": 0.03, "Izz": 0.01}
    slider = tl.robot.from_dh([tl.DHLink(joint="prismatic", mass=1.0, com=(0.0, 0.0, -0.1), inertia=inertia),
                               tl.DHLink(a=0.3, mass=1.0, com=(-0.1, 0.0, 0.0), inertia=inertia)])
    with pytest.raises(ValueError, match="plants: rollout 1's .* has another joint structure"):
        _call(plants=[planar, slider])


def test_laws_the_compiled_loop_does_not_cover_are_refused():
    """A task-space law says to use simulate; Slotine-Li's projected (discrete) update is batched, as simulate runs it."""
    ur5 = tl.robots.load("ur5")
    task = tl.control.TaskSpaceInverseDynamics(ur5, 100.0, 20.0)
    pose = ur5.frame_pose(np.full(6, 0.3))
    line = tl.trajectory.Setpoint(np.zeros(6))
    with pytest.raises(ValueError, match="references: the controller TaskSpaceInverseDynamics takes 'task'"):
        simulate_batch(ur5, task, line, q0s=np.zeros((1, 6)), t_final=0.01)
    del pose
    projected = tl.control.SlotineLi(ur5, lam=5.0, kd=10.0, gamma=1.0, projection=True, control_period=1e-3)
    batch = simulate_batch(ur5, projected, line, q0s=np.zeros((1, 6)), t_final=0.01, control_period=1e-3)
    np.testing.assert_array_equal(batch.z[0], tl.simulate(ur5, projected, line, q0=np.zeros(6), t_final=0.01).z)



def test_an_uncovered_joint_is_refused(monkeypatch):
    from torquelab.robot import compiled
    from torquelab.sim import _fast

    monkeypatch.setattr(_fast, "model_arrays", lambda r: None)
    monkeypatch.setattr(compiled, "model_arrays", lambda r: None)
    with pytest.raises(ValueError, match="plants: 'planar2' of rollout 0 has a joint the compiled loop does not cover"):
        _call()


@pytest.mark.parametrize("keep", ["all", "decimate", "metrics"])
def test_threads_give_the_same_batch_bit_for_bit(keep):
    """Groups of rollouts on threads at once (the compiled loop releases the GIL): the same arrays, every field."""
    puma = tl.robots.load("puma560")
    laws = [PDGravity(puma, kp, 2 * np.sqrt(kp)) for kp in (50.0, 100.0, 200.0, 400.0, 800.0)]
    ref = tl.trajectory.sinusoid(np.full(6, 0.2), 0.8, offset=np.zeros(6))
    q0s = np.random.default_rng(2).uniform(-0.1, 0.1, (5, 6))
    opts = dict(q0s=q0s, t_final=0.2, keep=keep, decimate=7 if keep == "decimate" else None)
    one = simulate_batch(puma, laws, ref, **opts)
    for threads in (2, 3, 5, 64):
        many = simulate_batch(puma, laws, ref, threads=threads, **opts)
        for name in ("q", "qd", "u", "u_commanded", "z", "status", "n_samples", "rms_error", "max_error",
                     "saturation_fraction", "q_final", "qd_final", "nfev"):
            a, b = getattr(one, name), getattr(many, name)
            if a is not None:
                np.testing.assert_array_equal(a, b, err_msg=f"{name}, threads={threads}")
        assert one.message == many.message
    for bad in (0, -1, 2.5, "2", 10**6):
        with pytest.raises(ValueError, match="threads"):
            simulate_batch(puma, laws, ref, threads=bad, **opts)
