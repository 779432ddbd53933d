"""Task-space paths in experiment files (issue 11 with issue 9's references and laws)."""

import numpy as np
import pytest

import torquelab as tl
from torquelab.experiment import ExperimentError, build, validate
from torquelab.experiment._run import metrics_rows, simulate_built

UR5_Q0 = [0.3, -1.2, 1.5, -1.9, -0.8, 0.4]
ROUND_OFF = 1e-12  # poses built from the same transforms: equal to a few ulps of 1 m
TRACK_TOL = 1e-4   # m and rad: an exact model at omega = 20 rad/s tracks these paths to ~1e-5


def _ur5(reference, controller=None, **extra):
    data = {"robot": {"name": "ur5"}, "initial": {"q": UR5_Q0},
            "controller": controller or {"name": "TaskSpaceInverseDynamics", "bandwidth": 20.0},
            "reference": reference, "duration": 0.3, **extra}
    return build(validate(data))


def test_a_circle_starts_at_the_tool_and_on_its_speed():
    built = _ur5({"kind": "circle", "radius": 0.03, "period": 1.0})
    robot, q0, qd0 = built.plant, built.options["q0"], built.options["qd0"]
    start = built.reference(0.0)
    np.testing.assert_allclose(start.pose, robot.frame_pose(q0), atol=ROUND_OFF)
    np.testing.assert_allclose(robot.jacobian(q0, kind="geometric") @ qd0, start.velocity, atol=1e-10)
    # a circle of the radius asked, in the plane normal to z
    points = np.array([built.reference(t).pose[:3, 3] for t in np.linspace(0, 1, 9)])
    center = points[:-1].mean(axis=0)
    np.testing.assert_allclose(np.linalg.norm(points - center, axis=1), 0.03, rtol=1e-9)
    np.testing.assert_allclose(points[:, 2], points[0, 2], atol=ROUND_OFF)


def test_start_on_path_false_starts_at_rest():
    built = _ur5({"kind": "circle", "radius": 0.03, "period": 1.0, "start_on_path": False})
    np.testing.assert_array_equal(built.options["qd0"], np.zeros(6))


def test_a_line_ends_at_the_offset_and_turn_asked():
    built = _ur5({"kind": "line", "offset": [0.05, -0.02, 0.01], "rotation": [0.0, 0.0, 0.3], "duration": 0.25})
    start = built.plant.frame_pose(built.options["q0"])
    end = built.reference(0.25).pose
    np.testing.assert_allclose(end[:3, 3] - start[:3, 3], [0.05, -0.02, 0.01], atol=ROUND_OFF)
    turn = end[:3, :3] @ start[:3, :3].T
    np.testing.assert_allclose(turn, tl.robot.rotation_exp([0.0, 0.0, 0.3]), atol=ROUND_OFF)
    np.testing.assert_allclose(built.reference(0.25).velocity, 0.0, atol=1e-12)  # at rest at the end


@pytest.mark.parametrize("law", ["TaskSpaceInverseDynamics", "OperationalSpace"])
def test_task_experiments_track_and_report_tool_errors(law):
    built = _ur5({"kind": "circle", "radius": 0.03, "period": 1.0}, {"name": law, "bandwidth": 20.0})
    assert built.gains["kp"] == [400.0] * 6 and built.gains["kd"] == [40.0] * 6  # omega^2, 2 zeta omega
    result = simulate_built(built)
    assert result.success and result.reference_kind == "task"
    rows = metrics_rows(result)
    assert [r[0] for r in rows] == ["position [m]", "orientation [rad]"]
    np.testing.assert_allclose(rows[0][2], result.position_error.max())
    assert rows[0][2] < TRACK_TOL and rows[1][2] < TRACK_TOL


def test_a_joint_law_on_a_task_path_and_the_other_way_round_are_refused():
    with pytest.raises(ExperimentError, match=r"reference: PDGravity takes 'joint' references, got a 'task' one"):
        _ur5({"kind": "circle", "radius": 0.03, "period": 1.0}, {"name": "PDGravity", "kp": 100.0, "kd": 10.0})
    with pytest.raises(ExperimentError, match=r"TaskSpaceInverseDynamics takes 'task' references, got a 'joint'"):
        _ur5({"kind": "setpoint", "q": UR5_Q0})


@pytest.mark.parametrize("field, value, match", [
    ("normal", [0.0, 1.0], r"reference.normal: expected 3 finite numbers"),
    ("radius", -1.0, r"reference.*radius"),
])
def test_bad_task_paths_name_the_field(field, value, match):
    ref = {"kind": "circle", "radius": 0.03, "period": 1.0, field: value}
    with pytest.raises(ExperimentError, match=match):
        _ur5(ref)


@pytest.mark.parametrize("fast", [True, False])
def test_a_stopped_task_run_keeps_its_samples_and_tool_log(fast, monkeypatch):
    """Ctrl-C (a stop request) during a task-space run: status 5 and the samples, the tool's pose and sigma_min cut
    to the same length (issue 19.1 found them one sample longer), on the compiled and the general loop."""
    from torquelab.experiment._wrappers import StopRequest
    from torquelab.sim import _fast

    if not fast:
        monkeypatch.setattr(_fast, "_numba_available", lambda: False)
    b = _ur5({"kind": "circle", "radius": 0.02, "period": 1.0}, duration=0.5)
    stop = StopRequest()
    res = simulate_built(b, stop=stop, progress=lambda t: stop.request() if t >= 0.1 else None)
    assert res.path == ("fast" if fast else "general")
    assert res.status == 5 and 0.1 <= res.t[-1] < 0.2
    assert res.pose.shape == (len(res.t), 4, 4) and res.sigma_min.shape == (len(res.t),)
