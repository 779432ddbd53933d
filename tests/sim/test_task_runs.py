"""Task-space runs: checks at the start, the tool's log in the Result, save/load, plots."""

import json
import zipfile

import numpy as np
import pytest

import torquelab as tl
from torquelab.robot import rotation_angle
from torquelab.trajectory import TaskReference

Q0 = np.array([0.3, -1.2, 1.5, -1.9, -0.8, 0.4])


def _circle(robot, q0=Q0):
    A = robot.frame_pose(q0)
    return tl.trajectory.circle(A[:3, 3] - [0.05, 0, 0], 0.05, [0, 0, 1], 1.0, rotation=A[:3, :3])


@pytest.fixture(scope="module")
def run(robot_cache):
    robot = robot_cache("ur5")
    law = tl.control.TaskSpaceInverseDynamics(robot, 100.0, 20.0)
    return robot, tl.simulate(robot, law, _circle(robot), t_final=0.1, q0=Q0)


def test_result_carries_the_tool_motion(run):
    robot, res = run
    assert res.task_frame == robot.tool_frame and res.reference_kind == "task"
    T = len(res.t)
    assert res.pose.shape == (T, 4, 4) and res.sigma_min.shape == (T,) and res.pose_des.shape == (T, 4, 4)
    for k in (0, T // 2, T - 1):  # independent path: the checked robot methods
        pose = robot.frame_pose(res.q[k])
        assert np.allclose(res.pose[k], pose, atol=1e-14)
        assert res.position_error[k] == pytest.approx(np.linalg.norm(pose[:3, 3] - res.pose_des[k, :3, 3]), abs=1e-14)
        assert res.orientation_error[k] == pytest.approx(rotation_angle(res.pose_des[k, :3, :3], pose[:3, :3]), abs=1e-12)
        assert res.sigma_min[k] == pytest.approx(robot.smallest_singular_value(res.q[k]), rel=1e-12)
    assert res.smallest_singular_value == res.sigma_min.min()
    assert res.smallest_singular_value_at == res.t[np.argmin(res.sigma_min)]
    assert "near a singularity" not in res.message  # sigma_min ~ 0.2 here


def test_save_and_load_keep_the_task_fields(run, tmp_path):
    _, res = run
    path = tmp_path / "task.npz"
    res.save(path)
    back = tl.sim.Result.load(path)
    assert back.task_frame == res.task_frame
    assert np.array_equal(back.pose, res.pose) and np.array_equal(back.sigma_min, res.sigma_min)
    assert np.array_equal(back.position_error, res.position_error)
    # a file that declares a task frame but lacks the pose is refused, naming the path
    broken = tmp_path / "broken.npz"
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            if item.filename != "pose.npy":
                dst.writestr(item, src.read(item.filename))
    with pytest.raises(ValueError, match="not a valid torquelab result.*pose"):
        tl.sim.Result.load(broken)
    wrong = tmp_path / "wrong.npz"
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(wrong, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "header.npy":
                header = json.loads(np.load(path)["header"].item())
                header["task_frame"] = 3
                buf = __import__("io").BytesIO()
                np.save(buf, np.array(json.dumps(header)))
                data = buf.getvalue()
            dst.writestr(item, data)
    with pytest.raises(ValueError, match="task_frame"):
        tl.sim.Result.load(wrong)


def test_joint_runs_have_no_task_fields(robot_cache):
    robot = robot_cache("planar2")
    res = tl.simulate(robot, tl.control.PD(10.0, 2.0), tl.trajectory.Setpoint([0.1, 0.2]), t_final=0.01, q0=[0, 0])
    assert res.task_frame is None and res.pose is None and res.sigma_min is None
    for name in ("pose_des", "position_error", "orientation_error", "smallest_singular_value"):
        with pytest.raises(ValueError, match="joint-space law"):
            getattr(res, name)
    with pytest.raises(ValueError, match="task_frame, pose, sigma_min"):
        tl.sim.Result(t=res.t, q=res.q, qd=res.qd, u=res.u, u_commanded=res.u_commanded, z=res.z,
                      reference=res.reference, success=True, message="", task_frame="tool")


def test_continuous_task_run(robot_cache):
    robot = robot_cache("ur5")
    law = tl.control.OperationalSpace(robot, 100.0, 20.0, position_only=True)
    ref = _circle(robot)
    qd0 = np.linalg.solve(robot.jacobian(Q0, kind="geometric"), ref(0.0).velocity)  # start on the circle's speed
    res = tl.simulate(robot, law, ref, t_final=0.1, q0=Q0, qd0=qd0, control_period=None, output_period=0.01)
    assert res.success and res.pose.shape == (len(res.t), 4, 4)
    assert res.position_error.max() < 1e-6  # exact model, continuous: only the solver's error


def test_a_mismatched_reference_kind_is_refused_at_the_start(robot_cache):
    robot = robot_cache("ur5")
    with pytest.raises(ValueError, match="takes 'task' references, got a 'joint' reference"):
        tl.simulate(robot, tl.control.TaskSpaceInverseDynamics(robot, 1.0, 1.0), tl.trajectory.Setpoint(Q0),
                    t_final=0.01, q0=Q0)
    with pytest.raises(ValueError, match="takes 'joint' references, got a 'task' reference"):
        tl.simulate(robot, tl.control.ComputedTorque(robot, 1.0, 1.0), _circle(robot), t_final=0.01, q0=Q0)


def test_a_pose_outside_the_workspace_is_refused_before_the_run(robot_cache):
    robot = robot_cache("ur5")
    A = robot.frame_pose(Q0)
    far = A.copy()
    far[:3, 3] += [2.0, 0.0, 0.0]
    law = tl.control.TaskSpaceInverseDynamics(robot, 1.0, 1.0)
    with pytest.raises(ValueError, match=r"reference: at t = .* beyond its reach of 1\.24 m: the pose is outside the workspace"):
        tl.simulate(robot, law, tl.trajectory.line(A, far, 1.0), t_final=2.0, q0=Q0)


class _BentReference:
    kind = "task"
    duration = 1.0

    def __call__(self, t):
        pose = np.eye(4)
        pose[:3, 3] = [0.3, 0.1, 0.4]
        pose[0, 1] = 0.5 * t  # shears as time goes on
        return TaskReference(pose, np.zeros(6), np.zeros(6))


class _OwnTaskLaw(tl.control.Controller):
    reference_kind = "task"

    def controller(self, t, q, qd, ref, z):
        return -5.0 * qd, np.zeros(0)


def test_a_users_reference_that_is_not_rigid_is_refused(robot_cache):
    robot = robot_cache("ur5")
    with pytest.raises(ValueError, match=r"reference: at t = 0\.0\d+ s the pose is not a rigid transform"):
        tl.simulate(robot, _OwnTaskLaw(), _BentReference(), t_final=0.5, q0=Q0)


def test_a_users_task_law_gets_the_tool_frame_logged(robot_cache):
    robot = robot_cache("ur5")
    res = tl.simulate(robot, _OwnTaskLaw(), _circle(robot), t_final=0.01, q0=Q0)
    assert res.task_frame == robot.tool_frame and res.spec is None


def test_a_law_for_a_frame_the_plant_lacks_is_refused(robot_cache):
    law = tl.control.TaskSpaceInverseDynamics(robot_cache("panda"), 1.0, 1.0, frame="panda_link7")
    with pytest.raises(ValueError, match="controller: built for 7 joints"):
        tl.simulate(robot_cache("ur5"), law, _circle(robot_cache("ur5")), t_final=0.01, q0=Q0)
    law = _OwnTaskLaw()
    law.frame = "panda_link7"
    with pytest.raises(ValueError, match="controller: its frame 'panda_link7' is not a frame of the plant 'ur5'"):
        tl.simulate(robot_cache("ur5"), law, _circle(robot_cache("ur5")), t_final=0.01, q0=Q0)


def test_task_plots_return_figures(run):
    from matplotlib.figure import Figure

    _, res = run
    for fig in (tl.plot.task_path(res), tl.plot.task_errors({"a": res, "b": res}), tl.plot.singular_values(res)):
        assert isinstance(fig, Figure)
    with pytest.raises(ValueError, match="results: expected task-space runs"):
        tl.plot.task_errors(tl.simulate(tl.robots.load("planar2"), tl.control.PD(1.0, 1.0),
                                        tl.trajectory.Setpoint([0, 0]), t_final=0.01, q0=[0, 0]))
