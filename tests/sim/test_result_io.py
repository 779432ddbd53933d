"""Result files: round trip, atomic writes, no code execution on load."""

import os

import numpy as np
import pytest

import torquelab as tl


@pytest.fixture(scope="module")
def result():
    robot = tl.robots.load("planar2")
    return tl.simulate(robot, tl.control.PDGravity(robot, 40.0, 8.0), tl.trajectory.Setpoint([0.5, -0.2]), t_final=0.3, q0=[0.0, 0.0])


def test_round_trip_keeps_everything(result, tmp_path):
    path = tmp_path / "run.npz"
    result.save(path)
    back = tl.Result.load(path)
    for name in ("t", "q", "qd", "u", "u_commanded", "z", "q_des", "qd_des", "qdd_des", "torque_limits",
                 "velocity_limits"):
        np.testing.assert_array_equal(getattr(back, name), getattr(result, name))
    for name in ("success", "message", "status", "mode", "control_period", "substeps", "nfev", "input",
                 "reference_kind", "joint_names", "limit_kinds", "voltage_gain", "spec"):
        assert getattr(back, name) == getattr(result, name), name
    assert back.spec["robot"]["source"] == {"library": "planar2", "options": {}}
    assert sorted(os.listdir(tmp_path)) == ["run.npz"]  # no temp file left behind


def test_failed_write_leaves_the_old_file(result, tmp_path):
    path = tmp_path / "run.npz"
    result.save(path)
    before = path.read_bytes()
    bad = tl.Result(**{**result.__dict__, "spec": {"x": object()}})
    with pytest.raises(ValueError, match="spec"):
        bad.save(path)
    assert path.read_bytes() == before and sorted(os.listdir(tmp_path)) == ["run.npz"]


def test_loading_never_unpickles(tmp_path):
    """An npz holding a pickled object is refused (allow_pickle=False), so a
    shared file cannot run code on load."""
    path = tmp_path / "evil.npz"
    np.savez(path, header=np.array([{"format": "torquelab.Result/1"}], dtype=object))
    with pytest.raises(ValueError, match="not a valid torquelab result file"):
        tl.Result.load(path)
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(ValueError):
        tl.Result.load(tmp_path / "text.npz")
    with pytest.raises(FileNotFoundError):
        tl.Result.load(tmp_path / "missing.npz")


def test_metrics_are_the_error_statistics(result):
    e = result.q - result.q_des
    np.testing.assert_allclose(result.error, e)
    np.testing.assert_allclose(result.rms_error, np.sqrt((e**2).mean(axis=0)))
    np.testing.assert_allclose(result.max_error, np.abs(e).max(axis=0))
    np.testing.assert_allclose(result.final_error, e[-1])


def test_to_pandas(result):
    df = result.to_pandas()
    assert list(df.columns[:4]) == ["q_joint1", "q_joint2", "qd_joint1", "qd_joint2"]
    np.testing.assert_array_equal(df.index.values, result.t)
    np.testing.assert_array_equal(df["e_joint2"].values, result.error[:, 1])
    np.testing.assert_array_equal(df["u_commanded_joint1"].values, result.u_commanded[:, 0])


def test_to_pandas_has_the_voltages_of_a_motor_driven_plant():
    robot = tl.robots.load("pendulum", actuators=True)
    res = tl.simulate(robot, tl.control.PD(5.0, 1.0), tl.trajectory.Setpoint([0.2]), t_final=0.05, q0=[0.0])
    df = res.to_pandas()
    np.testing.assert_array_equal(df["V_joint1"].values, res.V[:, 0])
    np.testing.assert_array_equal(df["V_commanded_joint1"].values, res.V_commanded[:, 0])


def test_saved_files_get_the_usual_permissions(result, tmp_path):
    """Atomic writes go through mkstemp (0600); the final file must follow the umask like open() does."""
    mask = os.umask(0o022)
    try:
        result.save(tmp_path / "run.npz")
    finally:
        os.umask(mask)
    assert (tmp_path / "run.npz").stat().st_mode & 0o777 == 0o644


def test_settling_time_validates_its_tolerance(result):
    with pytest.raises(ValueError, match="tolerance: expected a number > 0"):
        result.settling_time(-1.0)
