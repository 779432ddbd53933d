"""The compiled fast path: taken by itself where it applies, equal to the general loop, never a wrong answer.

The general loop is forced by running the same law through a subclass whose
``controller`` calls the parent's (a subclass that overrides ``controller`` is
a user's law): both runs then compute the same closed loop with the same
compiled step (the law's one definition), the general one with Pinocchio's
dynamics for the plant, the fast one with the compiled kernels.

Tolerance: the two runs differ by round-off only. The compiled RNEA/ABA equal
Pinocchio's to <= 5e-16 relative per evaluation (test_compiled_dynamics), the
law, reference and RK4 are the same operations except a polynomial's dot
product; an exponentially stable closed loop does not amplify that (measured:
q within 2e-16, qd and u within 2e-14 relative to their largest entry over
10 s of panda tracking). REL = 1e-9 leaves five decades of margin and still
fails for a wrong term (a missing damping or a mis-clipped torque changes
them by >= 1e-4). Open-loop runs (ConstantTorque) are short, since free motion
amplifies round-off.
"""

import numpy as np
import pytest

import torquelab as tl
from torquelab.control import (PD, PID, ComputedTorque, ConstantTorque, PassivityBasedRobust, PDGravity,
                               RobustInverseDynamics, SlotineLi, VoltageDrive)
from torquelab.sim import _fast
from shared_helpers import as_user_law as general

REL = 1e-9
FIELDS = ("q", "qd", "u", "u_commanded", "z")


def assert_same(fast, slow):
    assert fast.path == "fast" and slow.path == "general"
    assert fast.status == slow.status and fast.success == slow.success
    assert fast.message == slow.message
    assert fast.t.shape == slow.t.shape and np.array_equal(fast.t, slow.t)
    assert fast.nfev == slow.nfev
    for name in FIELDS:
        a, b = getattr(fast, name), getattr(slow, name)
        assert a.shape == b.shape, name
        scale = max(np.nanmax(np.abs(b), initial=0.0), 1.0)
        assert np.array_equal(np.isnan(a), np.isnan(b)), name
        assert np.nanmax(np.abs(a - b), initial=0.0) <= REL * scale, (name, np.nanmax(np.abs(a - b)) / scale)
    for key in slow.reference:
        np.testing.assert_allclose(fast.reference[key], slow.reference[key], rtol=0, atol=REL)
    np.testing.assert_array_equal(fast.saturated, slow.saturated)


def both(plant, law, reference, **options):
    fast = tl.simulate(plant, law, reference, **options)
    slow = tl.simulate(plant, general(law, plant.n) if type(law) is not VoltageDrive
                       else VoltageDrive(general(law.torque_controller, plant.n), law.actuators), reference,
                       **options)
    assert_same(fast, slow)
    return fast


@pytest.fixture(scope="module")
def robots():
    return {name: tl.robots.load(name) for name in tl.robots.names()}


def _laws(robot, q0):
    """Each built-in law, with gains scaled by M(q0)'s diagonal so that every loop is stable at T = 2 ms.

    An unstable sampled loop (e.g. kd T / M_ii > 2, see analysis.sampling_stability)
    rings chaotically at its limits and amplifies round-off: no two evaluation
    orders agree there, so the comparison uses stable loops. The passivity-based robust law's
    boundary layer is a gain rho / epsilon on Y Y' r (large on the panda's light wrist), so it is kept
    small; its pure switching form (gain rho / |w| as w -> 0) chatters by design and is left out.
    """
    m = np.diag(robot.mass_matrix(q0))
    lim = np.where(np.isfinite(robot.torque_limits), robot.torque_limits, 50.0)
    kp, ki, kd = 100.0 * m, 50.0 * m, 20.0 * m
    return {
        "PD": PD(kp=kp, kd=kd),
        "PDGravity": PDGravity(robot, kp=kp, kd=kd),
        "PID": PID(kp, ki, kd),
        "PID-back": PID(kp, ki, kd, u_max=0.3 * lim),
        "PID-clamp": PID(kp, ki, kd, u_max=0.3 * lim, anti_windup="clamping"),
        "PID-none": PID(kp, ki, kd, u_max=0.3 * lim, anti_windup="none"),
        "ComputedTorque": ComputedTorque.from_bandwidth(robot, 15.0),
        "scalar-PD": PD(kp=float(kp.min()), kd=float(kd.min())),
        "RobustInverseDynamics": RobustInverseDynamics(robot, kp=225.0, kd=30.0, rho=2.0, epsilon=0.5),
        "RobustInverseDynamics-switching": RobustInverseDynamics(robot, kp=225.0, kd=30.0, rho=0.5),
        "PassivityBasedRobust": PassivityBasedRobust(robot, lam=10.0, kd=kd, rho=0.01, epsilon=1.0),
        "SlotineLi": SlotineLi(robot, lam=10.0, kd=kd, gamma=200.0),
        "AdaptiveInverseDynamics": tl.control.AdaptiveInverseDynamics(robot, kp=225.0, kd=30.0, gamma=500.0),
        "SlotineLi-projection": SlotineLi(robot, lam=10.0, kd=kd, gamma=200.0, projection=True,
                                          control_period=2e-3),
    }


@pytest.mark.parametrize("name", tl.robots.names())
def test_every_law_on_every_robot_equals_the_general_loop(robots, name):
    robot = robots[name]
    q0 = np.array(robot.poses.get("ready", np.zeros(robot.n)), dtype=float)
    refs = [tl.trajectory.Setpoint(q0 + 0.3), tl.trajectory.quintic(q0, q0 - 0.4, 0.3),
            tl.trajectory.sinusoid(np.full(robot.n, 0.2), 1.5, offset=q0)]
    for i, (label, law) in enumerate(_laws(robot, q0).items()):
        ref = refs[i % len(refs)]
        if label.startswith(("Passivity", "Slotine", "Adaptive")):
            # Their regressor's Coulomb column, sign(qd), makes these laws jump where a joint's velocity is 0:
            # a reference that comes to rest (a setpoint reached, the quintic's end) lets round-off pick the
            # sign, so they are compared on the sinusoid, whose velocities cross 0 in one sample.
            ref = refs[2]
        both(robot, law, ref, t_final=0.4, q0=q0, control_period=2e-3, substeps=2)


def test_panda_tracking_for_ten_seconds_within_the_tolerance(robots):
    """The benchmark's run: 10 s of computed torque and PD + gravity at 1 kHz on the panda (limits clip)."""
    panda = robots["panda"]
    q0 = np.array(panda.poses["ready"])
    ref = tl.trajectory.sinusoid(np.full(7, 0.2), 0.5, offset=q0)
    kp = np.array([600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0])
    kd = np.array([50.0, 50.0, 50.0, 20.0, 10.0, 5.0, 2.0])
    for law in (ComputedTorque.from_bandwidth(panda, 20.0), PDGravity(panda, kp, kd)):
        res = both(panda, law, ref, t_final=10.0, q0=q0)
        assert res.success and len(res.t) == 10_001


def test_via_points_model_mismatch_and_friction(robots):
    """A multi-segment spline, a law's model that differs from the plant, and Coulomb friction on the plant."""
    puma = robots["puma560"]
    plant = puma.with_payload(1.5)
    friction = tl.Robot(plant.pinocchio_model(), name="rubbing", joint_coulomb=np.full(6, 0.8),
                        joint_viscous=np.full(6, 0.3))
    ref = tl.trajectory.via_points([np.zeros(6), np.full(6, 0.3), np.full(6, -0.2)], [0.0, 0.3, 0.6])
    both(friction, ComputedTorque.from_bandwidth(puma, 12.0), ref, t_final=0.8, q0=np.zeros(6),
         control_period=1e-3)
    both(friction, PDGravity(puma, kp=80.0, kd=15.0), ref, t_final=0.8, q0=np.full(6, 0.1), control_period=1e-3)
    # the robust and adaptive laws on the wrong model, with matrix gains
    lam = np.diag(np.linspace(8.0, 12.0, 6)) + 0.5
    K = np.diag(np.full(6, 15.0))
    for law in (RobustInverseDynamics(puma, kp=np.diag(np.full(6, 150.0)) + 5.0, kd=25.0, rho=3.0, epsilon=0.2),
                PassivityBasedRobust(puma, lam=lam, kd=K, rho=0.5, epsilon=2.0),
                SlotineLi(puma, lam=lam, kd=K, gamma=np.linspace(50.0, 500.0, 78)),
                tl.control.AdaptiveInverseDynamics(puma, kp=np.diag(np.full(6, 150.0)), kd=25.0,
                                                   gamma=np.linspace(100.0, 1000.0, 78), tau=0.01)):
        both(friction, law, ref, t_final=0.8, q0=np.full(6, 0.05), control_period=1e-3)


def test_voltage_drive_and_saturation(robots):
    puma = robots["puma560"]
    ref = tl.trajectory.Setpoint(np.full(6, 0.8))
    for inner in (PD(kp=400.0, kd=40.0), PID(200.0, 100.0, 20.0), ComputedTorque.from_bandwidth(puma, 30.0)):
        res = both(puma, VoltageDrive(inner, puma.actuators), ref, t_final=0.3, q0=np.zeros(6))
        assert res.input == "voltage"
    sat = both(puma, VoltageDrive(PD(kp=5000.0, kd=50.0), puma.actuators), ref, t_final=0.3, q0=np.zeros(6))
    assert sat.saturated.any()


def test_constant_torque_open_loop(robots):
    for name in ("pendulum", "planar2"):
        robot = robots[name]
        both(robot, ConstantTorque(np.full(robot.n, 0.5)), tl.trajectory.Setpoint(np.zeros(robot.n)),
             t_final=0.5, q0=np.full(robot.n, 0.3))


def test_blow_up_has_the_same_message_and_samples(robots):
    """panda PDGravity(200, 20) at 1 kHz without limits blows up (joint 7): same sample, same message."""
    panda = tl.robots.load("panda", limits=False)
    q0 = np.array(panda.poses["ready"])
    res = both(panda, PDGravity(panda, 200.0, 20.0), tl.trajectory.Setpoint(q0 + 0.1), t_final=2.0, q0=q0)
    assert res.status == 1 and "blow-up" in res.message


def test_non_finite_law_output_has_the_same_message(robots):
    """kp = 1e308 with an error of 10 rad: u = inf at t = 0, the law failure of the general loop."""
    pend = robots["pendulum"]
    with np.errstate(over="ignore", invalid="ignore"):  # the general loop's NumPy warns on the overflow
        res = both(pend, PD(kp=1e308, kd=1.0), tl.trajectory.Setpoint([10.0]), t_final=0.1, q0=[0.0])
    assert res.status == 2 and len(res.t) == 1 and np.isnan(res.u).all()
    with np.errstate(over="ignore", invalid="ignore"):
        res = both(pend, PID(1.0, 1e308, 1.0), tl.trajectory.Setpoint([10.0]), t_final=0.1, q0=[0.0])
    assert res.status in (1, 2) and not res.success


def test_the_path_is_saved_loaded_and_rerun(robots, tmp_path):
    robot = robots["planar2"]
    res = tl.simulate(robot, PD(kp=30.0, kd=5.0), tl.trajectory.Setpoint([0.2, 0.1]), t_final=0.2, q0=[0, 0])
    assert res.path == "fast"
    res.save(tmp_path / "r.npz")
    back = tl.Result.load(tmp_path / "r.npz")
    assert back.path == "fast"
    assert res.rerun().path == "fast"
    np.testing.assert_array_equal(res.rerun().q, res.q)  # deterministic, bit for bit
    slow = tl.simulate(robot, general(PD(kp=30.0, kd=5.0)), tl.trajectory.Setpoint([0.2, 0.1]), t_final=0.2,
                       q0=[0, 0])
    slow.save(tmp_path / "s.npz")
    assert tl.Result.load(tmp_path / "s.npz").path == "general"
    with pytest.raises(ValueError, match="path: expected 'general' or 'fast'"):
        tl.Result(t=res.t, q=res.q, qd=res.qd, u=res.u, u_commanded=res.u_commanded, z=res.z,
                  reference=res.reference, success=True, message="", path="turbo")


class _Wave(tl.trajectory.Trajectory):
    """A user's own reference."""

    n, duration = 2, 1.0

    def evaluate(self, t):
        return np.full(2, np.sin(t)), np.full(2, np.cos(t)), np.full(2, -np.sin(t))


def test_fallbacks_take_the_general_loop(robots, monkeypatch):
    """Each part the fast path does not cover sends the run to the general loop, with the same answer."""
    robot = robots["planar2"]
    law, ref = PD(kp=30.0, kd=5.0), tl.trajectory.Setpoint([0.2, 0.1])
    opts = dict(t_final=0.1, q0=[0.0, 0.0])
    assert tl.simulate(robot, law, ref, **opts).path == "fast"
    # a user's law (a subclass overriding controller), and a built-in law whose controller was replaced
    assert tl.simulate(robot, general(law), ref, **opts).path == "general"
    # a subclass that changes nothing is the same law: compiled
    assert tl.simulate(robot, type("Same", (PD,), {})(kp=30.0, kd=5.0), ref, **opts).path == "fast"
    patched = PD(kp=30.0, kd=5.0)
    patched.controller = lambda t, q, qd, r, z: (np.zeros(2), np.zeros(0))
    replaced = tl.simulate(robot, patched, ref, **opts)
    assert replaced.path == "general" and np.all(replaced.u == 0.0)
    # a user's reference
    assert tl.simulate(robot, law, _Wave(), **opts).path == "general"
    # the continuous-time mode
    assert tl.simulate(robot, law, ref, t_final=0.1, q0=[0, 0], control_period=None).path == "general"
    # a drive over a user's law
    puma = robots["puma560"]
    drive = VoltageDrive(general(PD(kp=50.0, kd=5.0)), puma.actuators)
    assert tl.simulate(puma, drive, tl.trajectory.Setpoint(np.zeros(6)), t_final=0.05, q0=np.zeros(6)).path \
        == "general"
    # Slotine-Li with its projected (discrete) update: compiled too
    projected = SlotineLi(robot, lam=5.0, kd=2.0, gamma=100.0, projection=True, control_period=1e-3)
    assert tl.simulate(robot, projected, ref, t_final=0.1, q0=[0.0, 0.0], control_period=1e-3).path == "fast"
    assert tl.simulate(robot, SlotineLi(robot, lam=5.0, kd=2.0, gamma=100.0), ref, **opts).path == "fast"
    # numba missing
    monkeypatch.setattr(_fast, "_numba_available", lambda: False)
    assert tl.simulate(robot, law, ref, **opts).path == "general"


def test_a_plant_with_an_uncovered_joint_runs_the_general_loop(robots, monkeypatch):
    """A plant the compiled model cannot read (model_arrays None, as for a 3-dof joint) runs the general loop."""
    monkeypatch.setattr(_fast, "model_arrays", lambda r: None)
    res = tl.simulate(robots["planar2"], PD(kp=10.0, kd=2.0), tl.trajectory.Setpoint([0.1, 0.0]), t_final=0.05,
                      q0=np.zeros(2))
    assert res.path == "general" and res.success


def test_a_law_model_with_an_uncovered_joint_runs_the_general_loop(robots, monkeypatch):
    """The law's own model is read too: where it cannot be compiled, the general loop runs."""
    robot = robots["planar2"]
    law = PDGravity(robot, kp=30.0, kd=5.0)
    real = _fast.model_arrays
    monkeypatch.setattr(_fast, "model_arrays", lambda r: None if r is law.model else real(r))
    res = tl.simulate(tl.robots.load("planar2"), law, tl.trajectory.Setpoint([0.2, 0.1]), t_final=0.05, q0=[0, 0])
    assert res.path == "general"


def _task_references(robot, q0):
    """A circle through the tool's start (orientation held), a line with a turn, and three waypoints."""
    P = robot.kernel().frame_pose(q0, robot.frame_id(None))
    P2 = P.copy()
    P2[:3, 3] += [0.04, 0.02, -0.03]
    c, s = np.cos(0.4), np.sin(0.4)
    P2[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ P[:3, :3]
    return [tl.trajectory.circle(P[:3, 3] - np.array([0.03, 0.0, 0.0]), 0.03, [0.0, 0.0, 1.0], 1.0,
                                 rotation=P[:3, :3]),
            tl.trajectory.line(P, P2, 0.3),
            tl.trajectory.pose_waypoints([P, P2, P], [0.0, 0.2, 0.35], profile="cubic")]


# every built-in robot with the 6 joints a pose task needs, each at a pose away from its singularities
_TASK_STARTS = {"ur5": [0.3, -1.2, 1.5, -1.9, -0.8, 0.4], "panda": "ready", "puma560": "qn"}


@pytest.mark.parametrize("name", sorted(_TASK_STARTS))
def test_task_space_laws_equal_the_general_loop(robots, name):
    """TaskSpaceInverseDynamics and OperationalSpace (geometric Jacobian) on circle, line and waypoints.

    The compiled side has its own frame kinematics, CRBA, SO(3) log/exp and
    left Jacobians (each checked against Pinocchio in test_compiled_dynamics);
    here the closed loops agree with the general loop's, including the
    position-only variant with a posture in the null space and matrix gains.
    """
    robot = robots[name]
    start = _TASK_STARTS[name]
    q0 = np.array(robot.poses[start] if isinstance(start, str) else start, dtype=float)
    K0 = np.diag([400.0, 400.0, 400.0, 300.0, 300.0, 300.0]) + 10.0
    laws = [tl.control.TaskSpaceInverseDynamics(robot, 400.0, 40.0),
            tl.control.OperationalSpace(robot, K0, 40.0, damping=1e-3),
            tl.control.TaskSpaceInverseDynamics(robot, 400.0, 40.0, position_only=True, posture=q0 + 0.1,
                                                k_posture=16.0)]
    for ref in _task_references(robot, q0):
        for law in laws:
            res = both(robot, law, ref, t_final=0.4, q0=q0, control_period=1e-3)
            assert res.success and np.all(np.isfinite(res.position_error))
        # the logged tool: compiled kinematics and one-sided Jacobi on the fast path, Pinocchio and LAPACK's
        # SVD on the general one (the same q to round-off, see above)
        slow = tl.simulate(robot, general(law), ref, t_final=0.4, q0=q0, control_period=1e-3)
        np.testing.assert_allclose(res.pose, slow.pose, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res.sigma_min, slow.sigma_min, rtol=1e-9, atol=1e-12)
        assert res.message == slow.message


def test_task_space_fallbacks(robots):
    """The analytic (Euler-angle) variant is compiled (equal to the general loop); a user's task reference is not."""
    ur5 = robots["ur5"]
    q0 = np.array([0.3, -1.2, 1.5, -1.9, -0.8, 0.4])
    circle = _task_references(ur5, q0)[0]
    for cls in (tl.control.TaskSpaceInverseDynamics, tl.control.OperationalSpace):
        for euler in ("ZYX", "ZYZ", "XYZ"):
            both(ur5, cls(ur5, 400.0, 40.0, jacobian="analytic", euler=euler), circle, t_final=0.2, q0=q0)
    assert tl.simulate(ur5, tl.control.TaskSpaceInverseDynamics(ur5, 400.0, 40.0), circle, t_final=0.05,
                       q0=q0).path == "fast"

    class Held(tl.trajectory.TaskTrajectory):
        def evaluate(self, t):
            return circle.evaluate(0.0)[0], np.zeros(6), np.zeros(6)

    assert tl.simulate(ur5, tl.control.TaskSpaceInverseDynamics(ur5, 400.0, 40.0), Held(), t_final=0.05,
                       q0=q0).path == "general"
    # a public method replaced on the instance: a user's law (the general loop)
    held = tl.control.TaskSpaceInverseDynamics(ur5, 400.0, 40.0)
    original = held.task_acceleration
    held.task_acceleration = lambda q, qd, ref: (0.0 * original(q, qd, ref)[0], original(q, qd, ref)[1])
    res = tl.simulate(ur5, held, circle, t_final=0.05, q0=q0)
    assert res.path == "general"
    np.testing.assert_allclose(res.u, tl.simulate(ur5, general(held), circle, t_final=0.05, q0=q0).u, rtol=1e-12)


def _with_singular_values(rng, s: np.ndarray, s_min: float) -> np.ndarray:
    """A random (d, 7) matrix U diag(s) V' whose last singular value is replaced by s_min."""
    d = s.shape[0]
    U, _ = np.linalg.qr(rng.normal(size=(d, d)))
    V, _ = np.linalg.qr(rng.normal(size=(7, 7)))
    s = s.copy()
    s[-1] = s_min
    return U @ np.diag(s) @ V[:d]


def test_the_compiled_filtered_pseudoinverse_equals_the_laws():
    """Both branches of _compiled_linalg.filtered_pinv (Cholesky where no singular value is filtered, else the SVD)
    against control._task._filtered_pinv: full rank, one singular value below the damping, rank deficient."""
    from torquelab._compiled_linalg import filtered_pinv

    def _filtered_pinv(J, damping):  # the definition of the module docstring of control/_task.py, by LAPACK's SVD
        U, s, Vt = np.linalg.svd(J, full_matrices=False)
        inv = s / np.maximum(s * s, damping * damping) if damping > 0 else np.where(s > 0, 1.0 / np.where(s > 0, s, 1.0), 0.0)
        return (Vt.T * inv) @ U.T

    rng = np.random.default_rng(3)
    for d in (3, 6):
        for s_min in (0.5, 3e-3, 0.0):
            J = _with_singular_values(rng, np.linspace(2.0, 1.0, d), s_min)
            for damping in (1e-2, 0.0):
                if s_min == 0.0 and damping == 0.0:
                    continue  # 1 / (round-off) in both: no common answer
                want = _filtered_pinv(J, damping)
                got = filtered_pinv(np.ascontiguousarray(J), damping)
                # the Cholesky branch squares J's condition number (<= 2 / 3e-3 here): 1e-10 relative
                np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * np.abs(want).max())


def test_the_compiled_smallest_singular_value():
    """One-sided Jacobi against LAPACK's SVD: well conditioned, nearly singular, rank deficient (3 and 6 rows)."""
    from torquelab._compiled_linalg import smallest_singular_value

    rng = np.random.default_rng(4)
    G = np.empty((7, 6))
    for rows in (3, 6):
        for s_min in (0.7, 1e-6, 0.0):
            J = np.zeros((6, 7))
            J[:rows] = _with_singular_values(rng, np.linspace(3.0, 1.0, rows), s_min)
            got = smallest_singular_value(J, rows, G)
            want = np.linalg.svd(J[:rows], compute_uv=False)[-1]
            assert abs(got - want) <= 1e-14 * 3.0 + 1e-9 * want, (rows, s_min, got, want)


def test_adaptive_laws_with_a_coupled_gamma(robots):
    """A full (non-diagonal) Gamma takes the compiled matrix product; a diagonal one its elementwise product."""
    planar = robots["planar2"]
    rng = np.random.default_rng(8)
    B = rng.normal(size=(26, 26))
    gamma = 50.0 * np.eye(26) + B @ B.T  # symmetric positive definite, coupled
    ref = tl.trajectory.sinusoid(np.full(2, 0.3), 1.0, offset=np.zeros(2))
    for law in (SlotineLi(planar, lam=5.0, kd=10.0, gamma=gamma),
                tl.control.AdaptiveInverseDynamics(planar, kp=100.0, kd=20.0, gamma=gamma)):
        assert np.count_nonzero(law.gamma_inverse - np.diag(np.diag(law.gamma_inverse))) > 0
        res = both(planar, law, ref, t_final=0.5, q0=np.zeros(2), control_period=1e-3)
        assert np.abs(res.z[-1, :26] - res.z[0, :26]).max() > 1e-6  # the estimate moved
