"""Task-space inverse dynamics and operational-space control with an exact model.

The task error obeys e'' + K1 e' + K0 e = 0, whose solution x(t) = expm(A t) x0,
A = [[0, I], [-K0, -K1]], x = [e; e'], is computed here with scipy (no robot
model). The error is measured from the run's logged tool pose (the plant's
kinematics) and the reference's: e_p = p - p_d, and e_o = log(R R_d') for the
geometric variant or the wrapped difference of Euler angles for the analytic
one; its initial rate comes from a finite difference along q0 + qd0 t, not
from the law.
"""

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import expm

import torquelab as tl
from torquelab.robot import rotation_to_euler

# Continuous mode, rtol = 1e-10, atol = 1e-12: local errors ~1e-10 on states of
# size ~1, not amplified by the stable error dynamics, and the finite-difference
# initial rate (error ~1e-10); observed 3e-12 to 1e-11, so 1e-8 has two orders of margin.
CONTINUOUS_TOL = 1e-8
H = 1e-6  # s: central difference for the initial error rate
HOLD_SAFETY = 1.25  # the hold perturbation's peak within a period, over its value at the period's end
NULL_TOL = 1e-6  # m and rad: two runs that both follow the error ODE to CONTINUOUS_TOL

rng = np.random.default_rng(11)
_Q, _ = np.linalg.qr(rng.normal(size=(6, 6)))
_OMEGA = np.linspace(8.0, 13.0, 6)
K0 = _Q @ np.diag(_OMEGA**2) @ _Q.T  # SPD, coupling position and orientation
K1 = _Q @ np.diag(2.0 * np.linspace(0.7, 1.3, 6) * _OMEGA) @ _Q.T


def _ur5_start(robot):
    q_ref = np.array([0.3, -1.2, 1.5, -1.9, -0.8, 0.4])  # every Euler convention well away from its singularity
    A = robot.frame_pose(q_ref)
    B = A.copy()
    B[:3, 3] += [-0.1, 0.15, 0.05]
    B[:3, :3] = A[:3, :3] @ pin.exp3(np.array([0.4, -0.3, 0.5]))
    ref = tl.trajectory.line(A, B, 1.0)
    q0 = q_ref + np.array([0.02, -0.03, 0.02, 0.04, -0.03, 0.05])  # initial error in position and orientation
    qd0 = np.array([0.1, -0.1, 0.2, 0.0, 0.1, -0.2])
    return ref, q0, qd0


def _errors(robot, frame, ref, poses, t, jacobian, euler="ZYX", position_only=False):
    """e(t) (T, d) from actual poses and the reference, with the variant's orientation error."""
    out = []
    for pose, tk in zip(poses, t):
        Rd = ref(float(tk)).pose
        e = list(pose[:3, 3] - Rd[:3, 3])
        if not position_only:
            if jacobian == "geometric":
                e += list(pin.log3(pose[:3, :3] @ Rd[:3, :3].T))
            else:
                diff = rotation_to_euler(pose[:3, :3], euler) - rotation_to_euler(Rd[:3, :3], euler)
                e += list(np.mod(diff + np.pi, 2 * np.pi) - np.pi)
        out.append(e)
    return np.array(out)


def _initial(robot, ref, q0, qd0, **variant):
    poses = [robot.frame_pose(q0 + qd0 * s) for s in (-H, 0.0, H)]
    e = _errors(robot, None, ref, poses, [-H, 0.0, H], **variant)
    return e[1], (e[2] - e[0]) / (2 * H)


def _ode(K0, K1, e0, ed0, t):
    d = len(e0)
    A = np.block([[np.zeros((d, d)), np.eye(d)], [-K0, -K1]])
    return np.array([(expm(A * tk) @ np.concatenate([e0, ed0]))[:d] for tk in t])


VARIANTS = [
    ("TaskSpaceInverseDynamics", {"jacobian": "geometric"}),
    ("TaskSpaceInverseDynamics", {"jacobian": "analytic", "euler": "ZYX"}),
    ("TaskSpaceInverseDynamics", {"jacobian": "analytic", "euler": "ZYZ"}),
    ("OperationalSpace", {"jacobian": "geometric"}),
    ("TaskSpaceInverseDynamics", {"jacobian": "geometric", "position_only": True}),
]


@pytest.mark.parametrize("law_name, variant", VARIANTS, ids=[f"{a}-{'-'.join(map(str, b.values()))}" for a, b in VARIANTS])
def test_task_error_follows_the_linear_ode_continuous(robot_cache, law_name, variant):
    robot = robot_cache("ur5")
    ref, q0, qd0 = _ur5_start(robot)
    d = 3 if variant.get("position_only") else 6
    kp, kd = (K0, K1) if d == 6 else (np.diag(_OMEGA[:3] ** 2), 2.0 * _OMEGA[:3])
    law = getattr(tl.control, law_name)(robot, kp, kd, damping=0.0, **variant)
    res = tl.simulate(robot, law, ref, t_final=0.6, q0=q0, qd0=qd0, control_period=None, rtol=1e-10, atol=1e-12,
                      output_period=0.02)
    assert res.success, res.message
    opts = {k: v for k, v in variant.items()}
    opts.setdefault("jacobian", "geometric")
    e = _errors(robot, None, ref, res.pose, res.t, **opts)
    e0, ed0 = _initial(robot, ref, q0, qd0, **opts)
    assert np.abs(e0).max() > 0.01 and np.abs(ed0).max() > 0.05  # a real transient to follow
    K0d, K1d = (law._K0, law._K1)
    e_true = _ode(K0d, K1d, e0, ed0, res.t)
    assert np.abs(e - e_true).max() < CONTINUOUS_TOL
    assert np.allclose(res.position_error, np.linalg.norm(e[:, :3], axis=1), atol=1e-12)


def test_geometric_variant_recovers_from_any_orientation(robot_cache):
    """From a 2.4 rad orientation error at rest, e = [e_p; log(R R_d')] decays as e0 (1 + w t) exp(-w t).

    Critically damped scalar gains, a constant reference and e'(0) = 0: the
    error moves along a straight line in rotation-vector space, the closed
    form of the linear ODE, however large the rotation (|e_o| < pi).
    """
    robot = robot_cache("ur5")
    q_ref = np.array([0.3, -1.2, 1.5, -1.9, -0.8, 0.4])
    A = robot.frame_pose(q_ref)
    turned = A.copy()
    turned[:3, :3] = pin.exp3(np.array([0.0, 2.5, 0.0])) @ A[:3, :3]
    q0 = robot.inverse_kinematics(turned, q_ref).q  # near the turned pose (joint limits stop it short)
    law = tl.control.TaskSpaceInverseDynamics(robot, 25.0, 10.0, damping=0.0)
    res = tl.simulate(robot, law, tl.trajectory.line(A, A, 1.0), t_final=1.5, q0=q0, control_period=None,
                      rtol=1e-10, atol=1e-12, output_period=0.05)
    assert res.success, res.message
    e = _errors(robot, None, tl.trajectory.line(A, A, 1.0), res.pose, res.t, jacobian="geometric")
    assert res.orientation_error[0] > 2.3
    closed_form = np.outer((1.0 + 5.0 * res.t) * np.exp(-5.0 * res.t), e[0])
    assert np.abs(e - closed_form).max() < CONTINUOUS_TOL


def test_sampled_run_stays_within_the_hold_bound(robot_cache):
    """With a zero-order hold, e_p'' + K1 e_p' + K0 e_p = w(t), w = J M^-1 (u_k - u_law(t)) [position rows].

    w = 0 at each control instant and peaks at the period's end, where
    w(t_k+1-) = J(q_k+1) M(q_k+1)^-1 (u_k - u_k+1) from the logged samples; each
    coordinate (scalar gains: decoupled) is then off the ODE by at most
    ||h||_1 sup|w_i|, h the impulse response of 1 / (s^2 + k1 s + k0), here
    (k1^2 = 4 k0) never negative, so ||h||_1 = 1 / k0.
    """
    robot = robot_cache("ur5")
    ref, q0, qd0 = _ur5_start(robot)
    k0, k1 = 100.0, 20.0
    law = tl.control.TaskSpaceInverseDynamics(robot, k0, k1, damping=0.0)
    res = tl.simulate(robot, law, ref, t_final=0.6, q0=q0, qd0=qd0, control_period=1e-3)
    assert res.success and not res.saturated.any(), res.message
    e = _errors(robot, None, ref, res.pose, res.t, jacobian="geometric")[:, :3]
    e0, ed0 = _initial(robot, ref, q0, qd0, jacobian="geometric")
    e_true = _ode(k0 * np.eye(3), k1 * np.eye(3), e0[:3], ed0[:3], res.t)
    w = np.array([robot.jacobian(res.q[k + 1], kind="geometric")[:3]
                  @ np.linalg.solve(robot.mass_matrix(res.q[k + 1]), res.u[k] - res.u[k + 1])
                  for k in range(len(res.t) - 1)])
    l1 = 1.0 / k0  # critically damped: h(t) = t exp(-10 t) >= 0, so ||h||_1 = its integral = H(0) = 1 / k0
    bound = HOLD_SAFETY * l1 * np.abs(w).max(axis=0)
    gap = np.abs(e - e_true).max(axis=0)
    assert np.all(gap <= bound), (gap, bound)
    assert np.all(gap > 0.05 * bound)  # the bound is not vacuous


def test_panda_null_space_moves_the_joints_not_the_tool(robot_cache):
    robot = robot_cache("panda")
    q0 = np.array(robot.poses["ready"], dtype=float)
    A = robot.frame_pose(q0)
    ref = tl.trajectory.circle(A[:3, 3] - [0.08, 0, 0], 0.08, [0, 0, 1], 1.0, rotation=A[:3, :3])
    elbow_up = q0 + np.array([0.4, 0.0, -0.6, 0.0, 0.3, 0.0, 0.0])
    runs = {}
    for label, cls, posture in [("free", tl.control.TaskSpaceInverseDynamics, None),
                                ("elbow", tl.control.TaskSpaceInverseDynamics, elbow_up),
                                ("khatib", tl.control.OperationalSpace, elbow_up)]:
        law = cls(robot, 100.0, 20.0, posture=posture, k_posture=50.0, damping=0.0)
        runs[label] = tl.simulate(robot, law, ref, t_final=0.5, q0=q0, control_period=None, rtol=1e-10,
                                  atol=1e-12, output_period=0.01)
        assert runs[label].success, runs[label].message
    base = runs["free"]
    for label in ("elbow", "khatib"):
        run = runs[label]
        assert np.abs(run.pose[:, :3, 3] - base.pose[:, :3, 3]).max() < NULL_TOL
        assert np.abs(run.pose[:, :3, :3] - base.pose[:, :3, :3]).max() < NULL_TOL
        assert np.abs(run.q - base.q).max() > 0.1  # the joints did something else
    # the posture term pulled toward the elbow-up configuration (as far as the task lets it)
    assert np.linalg.norm(runs["elbow"].q[-1] - elbow_up) < np.linalg.norm(base.q[-1] - elbow_up)


def _wrist_flip(robot):
    """puma560: hold the tool's orientation while its position moves through the wrist singularity (q5 = 0)."""
    q_s = np.array([0.0, 0.6, -2.8, 0.0, 0.02, 0.0])
    P = robot.frame_pose(q_s)
    A, B = P.copy(), P.copy()
    A[:3, 3] -= [0.15, 0, 0]
    B[:3, 3] += [0.15, 0, 0]
    ik = robot.inverse_kinematics(A, q_s)
    assert ik.converged
    return tl.trajectory.line(A, B, 1.0), ik.q


def test_damped_pseudoinverse_keeps_torques_bounded_near_a_singularity(robot_cache):
    robot = robot_cache("puma560")
    ref, q0 = _wrist_flip(robot)
    peak = {}
    for damping in (0.0, 0.05):
        law = tl.control.TaskSpaceInverseDynamics(robot, 100.0, 20.0, damping=damping)
        res = tl.simulate(robot, law, ref, t_final=1.0, q0=q0)
        assert np.all(np.isfinite(res.u_commanded)) and np.all(np.isfinite(res.pose))  # no NaN, no LinAlgError
        assert res.smallest_singular_value < 1e-3
        assert 0.4 < res.smallest_singular_value_at < 0.6
        assert "near a singularity" in res.message and f"{res.smallest_singular_value:.3g}" in res.message
        peak[damping] = np.abs(res.u_commanded).max()
    assert peak[0.05] < 500.0 < 10 * peak[0.05] < peak[0.0]


def test_operational_space_is_khatibs_law(robot_cache):
    """u = J' Lambda (a - Jdot qd) + h + (I - J' Jbar') M a0 with Lambda = (J M^-1 J')^-1, formed directly."""
    robot = robot_cache("panda")
    q_post = np.array(robot.poses["ready"], dtype=float) + 0.2
    law = tl.control.OperationalSpace(robot, 50.0, 15.0, posture=q_post, k_posture=30.0, damping=0.0)
    ref = tl.trajectory.circle([0.3, 0.0, 0.5], 0.1, [0, 0, 1], 2.0)
    gen = np.random.default_rng(3)
    for _ in range(5):
        q = np.array(robot.poses["ready"]) + gen.uniform(-0.3, 0.3, 7)
        qd = gen.uniform(-0.5, 0.5, 7)
        r = ref(float(gen.uniform(0, 2)))
        u, _ = law.controller(0.0, q, qd, r, np.zeros(0))
        b, J = law.task_acceleration(q, qd, r)
        M = robot.mass_matrix(q)
        Minv = np.linalg.inv(M)
        Lam = np.linalg.inv(J @ Minv @ J.T)
        Jbar = Minv @ J.T @ Lam
        a0 = 30.0 * (q_post - q) - 2.0 * np.sqrt(30.0) * qd
        h = robot.inverse_dynamics(q, qd, np.zeros(7))
        expected = J.T @ Lam @ b + h + (np.eye(7) - J.T @ Jbar.T) @ M @ a0
        assert np.allclose(u, expected, rtol=1e-9, atol=1e-9)
        # dynamically consistent: the null-space torque gives no tool acceleration
        assert np.allclose(J @ Minv @ (np.eye(7) - J.T @ Jbar.T) @ M @ a0, 0.0, atol=1e-9)


def test_spec_rebuilds_laws_and_runs(robot_cache):
    robot = robot_cache("ur5")
    ref, q0, qd0 = _ur5_start(robot)
    law = tl.control.TaskSpaceInverseDynamics(robot, K0, K1, jacobian="analytic", euler="XYZ",
                                              posture=q0, k_posture=np.linspace(10, 20, 6), damping=0.02)
    again = tl.control.Controller.from_spec(law.spec())
    assert type(again) is type(law) and np.array_equal(again.kp, law.kp) and again.euler == "XYZ"
    osc = tl.control.OperationalSpace(robot, [100.0] * 3, 20.0, position_only=True, frame="tool0")
    assert tl.control.Controller.from_spec(osc.spec()).position_only
    res = tl.simulate(robot, law, ref, t_final=0.05, q0=q0, qd0=qd0)
    again = res.rerun()
    assert np.array_equal(again.q, res.q) and np.array_equal(again.pose, res.pose)


def test_bad_input_names_the_argument(robot_cache):
    ur5, planar = robot_cache("ur5"), robot_cache("planar2")
    TSID = tl.control.TaskSpaceInverseDynamics
    with pytest.raises(ValueError, match="position_only: a 6-D task .* needs at least 6 joints.*position_only=True"):
        TSID(planar, 1.0, 1.0)
    with pytest.raises(ValueError, match="model: a 3-D position task needs at least 3 joints"):
        TSID(planar, 1.0, 1.0, position_only=True)
    with pytest.raises(ValueError, match=r"frame: expected one of the robot's frames \[.*tool0"):
        TSID(ur5, 1.0, 1.0, frame="hand")
    with pytest.raises(ValueError, match="euler: expected one of"):
        TSID(ur5, 1.0, 1.0, jacobian="analytic", euler="ABC")
    with pytest.raises(ValueError, match="jacobian: expected one of"):
        TSID(ur5, 1.0, 1.0, jacobian="spatial")
    with pytest.raises(ValueError, match="kp: expected a symmetric matrix"):
        TSID(ur5, np.triu(np.ones((6, 6))) + 6 * np.eye(6), 1.0)
    with pytest.raises(ValueError, match="kd: expected a positive definite matrix"):
        TSID(ur5, 1.0, -np.eye(6))
    with pytest.raises(ValueError, match=r"kp: expected shape \(3, 3\)"):
        TSID(ur5, np.eye(6), 1.0, position_only=True)
    for bad in (np.nan, "10", [1.0] * 5, -1.0):
        with pytest.raises(ValueError, match="kp"):
            TSID(ur5, bad, 1.0)
    with pytest.raises(ValueError, match="posture"):
        TSID(ur5, 1.0, 1.0, posture=np.zeros(7))
    with pytest.raises(ValueError, match="damping"):
        TSID(ur5, 1.0, 1.0, damping=-0.1)
    with pytest.raises(ValueError, match="model: expected a torquelab Robot"):
        tl.control.OperationalSpace("ur5", 1.0, 1.0)
    with pytest.raises(ValueError, match="unknown keyword"):
        TSID(ur5, 1.0, 1.0, null_space=True)
