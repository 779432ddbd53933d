"""Recorded logs (CSV, Parquet) for identification, and `torquelab identify FILE --robot NAME` (issue 21)."""

import json

import numpy as np
import pandas as pd
import pytest

import torquelab as tl
from torquelab import analysis as A
from torquelab import control as C
from torquelab.cli.main import main

EXACT = 1e-6  # fresh torques of the identified robot vs the plant's, noise-free (as in test_identify_physical)


@pytest.fixture(scope="module")
def run():
    plant = tl.robots.load("planar2")
    ref = tl.trajectory.fourier([0.2, 0.3], 1.0, qd_max=2.0, qdd_max=5.0, seed=3, base_frequency=0.2)
    r0 = ref(0.0)
    # a sampled run; the tests that identify give the plant's own acceleration (qdd columns): noise-free data
    res = tl.simulate(plant, C.ComputedTorque(plant, 100, 20), ref, t_final=4, q0=r0.q, qd0=r0.qd,
                      control_period=1e-3)
    return plant, res


def _frame(res, names=("joint1", "joint2"), qdd=None):
    cols = {"t": res.t}
    for kind, values in (("q", res.q), ("qd", res.qd), ("u", res.u)) + ((("qdd", qdd),) if qdd is not None else ()):
        for k, name in enumerate(names):
            cols[f"{kind}_{name}"] = values[:, k]
    return pd.DataFrame(cols)


def _exact_qdd(plant, res):
    return np.array([plant.forward_dynamics(q, qd, u) for q, qd, u in zip(res.q, res.qd, res.u)])


def test_a_log_reads_back_the_arrays_by_name_in_any_order_or_by_index(run, tmp_path):
    plant, res = run
    frame = _frame(res)
    frame[list(frame.columns[::-1])].to_csv(tmp_path / "log.csv", index=False)  # columns in reverse order
    _frame(res, names=("1", "2")).to_parquet(tmp_path / "log.parquet")
    for path in (tmp_path / "log.csv", tmp_path / "log.parquet"):
        log = A.load_log(path, joint_names=plant.joint_names)
        assert sorted(log) == ["q", "qd", "t", "u"]
        for key in ("t", "q", "qd", "u"):
            np.testing.assert_allclose(log[key], getattr(res, key), rtol=1e-15, atol=0)  # CSV keeps 17 digits


def test_a_runs_own_timeseries_file_is_a_log(run, tmp_path):
    """torquelab run writes timeseries.parquet and .csv with t as the index: identify reads them as they are."""
    from torquelab.experiment._run import write_timeseries

    plant, res = run
    write_timeseries(str(tmp_path), None, res, csv=True)
    for name in ("timeseries.parquet", "timeseries.csv"):
        log = A.load_log(tmp_path / name, joint_names=plant.joint_names)
        for key in ("t", "q", "qd", "u"):
            np.testing.assert_allclose(log[key], getattr(res, key), rtol=1e-15, atol=0)


def test_a_log_of_another_robot_is_refused(run, tmp_path):
    """A log with more joints than the robot (a Puma's log given as planar2's) is not read as its first joints."""
    plant, res = run
    frame = _frame(res)
    for kind in ("q", "qd", "u"):
        frame[f"{kind}_joint3"] = 0.0
    frame.to_csv(tmp_path / "log.csv", index=False)
    with pytest.raises(ValueError, match="the log has 3 joints.*the robot 2"):
        A.load_log(tmp_path / "log.csv", joint_names=plant.joint_names)


def test_identify_from_a_file_gives_the_physical_plant(run, tmp_path):
    plant, res = run
    _frame(res, qdd=_exact_qdd(plant, res)).to_parquet(tmp_path / "log.parquet")
    fit = A.identify(plant.perturbed(0.3, seed=1), str(tmp_path / "log.parquet"))
    rng = np.random.default_rng(4)
    err, ref = [], []
    for _ in range(100):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, 2), rng.normal(size=2), rng.normal(size=2)
        ref.append(plant.inverse_dynamics(q, qd, qdd))
        err.append(fit.robot.inverse_dynamics(q, qd, qdd) - ref[-1])
    assert np.linalg.norm(err) / np.linalg.norm(ref) <= EXACT


@pytest.mark.parametrize("edit, needle", [
    (lambda f: f.drop(columns="t"), "column 't'"),
    (lambda f: f.drop(columns="qd_joint2"), "missing column.*qd_joint2"),
    (lambda f: f.rename(columns={"q_joint1": "q_elbow"}), "q_<joint>"),
    (lambda f: f.assign(u_joint1=np.where(np.arange(len(f)) == 7, np.nan, f.u_joint1)), "'u_joint1', row 7"),
    (lambda f: f.assign(t=np.where(np.arange(len(f)) == 5, 0.0, f.t)), "increasing.*t\\[5\\]"),
    (lambda f: f.assign(q_joint2="x"), "'q_joint2': expected numbers"),
    (lambda f: f.iloc[:2], "at least 3 samples"),
])
def test_a_bad_log_is_refused_naming_the_column(run, tmp_path, edit, needle):
    plant, res = run
    edit(_frame(res)).to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(ValueError, match=needle):
        A.load_log(tmp_path / "bad.csv", joint_names=plant.joint_names)


def test_a_bad_file_is_refused(run, tmp_path, monkeypatch):
    plant, res = run
    (tmp_path / "log.txt").write_text("t,q_1\n")
    with pytest.raises(ValueError, match="ending in .csv"):
        A.load_log(tmp_path / "log.txt", joint_names=plant.joint_names)
    (tmp_path / "log.parquet").write_text("not parquet")
    with pytest.raises(ValueError, match="not a readable parquet"):
        A.load_log(tmp_path / "log.parquet", joint_names=plant.joint_names)
    with pytest.raises(FileNotFoundError):
        A.load_log(tmp_path / "missing.csv", joint_names=plant.joint_names)
    _frame(res).to_csv(tmp_path / "big.csv", index=False)
    from torquelab.analysis import _log

    monkeypatch.setattr(_log, "MAX_LOG_BYTES", 1000)
    with pytest.raises(ValueError, match="at most 1000 bytes"):
        A.load_log(tmp_path / "big.csv", joint_names=plant.joint_names)


def test_the_command_prints_the_table_and_writes_a_robot_that_rebuilds(run, tmp_path, capsys):
    plant, res = run
    _frame(res, qdd=_exact_qdd(plant, res)).to_csv(tmp_path / "log.csv", index=False)
    assert main(["identify", str(tmp_path / "log.csv"), "--robot", "planar2", "--out", str(tmp_path / "out")]) == 0
    text = capsys.readouterr().out
    fit = A.identify(plant, str(tmp_path / "log.csv"))
    assert "physical fit" in text and "std error" in text and "standard errors" in text
    assert fit.base_names[0][:40] in text
    record = json.loads((tmp_path / "out" / "identified_robot.json").read_text())
    again = tl.Robot.from_spec(record["robot"])
    np.testing.assert_allclose(again.parameters, fit.robot.parameters, rtol=1e-12, atol=1e-15)
    assert list(record["parameters"]) == list(plant.parameter_names)


def test_the_command_reports_a_bad_log_in_one_line(run, tmp_path, capsys):
    plant, res = run
    _frame(res).drop(columns="u_joint1").to_csv(tmp_path / "log.csv", index=False)
    assert main(["identify", str(tmp_path / "log.csv"), "--robot", "planar2"]) == 2
    err = capsys.readouterr().err
    assert "u_joint1" in err and "Traceback" not in err
    assert main(["identify", str(tmp_path / "log.csv"), "--robot", "planar2", "--torque-noise", "lots"]) == 2
    assert "--torque-noise" in capsys.readouterr().err


def test_a_held_log_is_read_as_its_sampled_result(run, tmp_path):
    # held=True applies the midpoint rule to a log, as identify does for a sampled Result
    plant, res = run
    _frame(res).to_csv(tmp_path / "log.csv", index=False)
    from_file = A.identify(plant, str(tmp_path / "log.csv"), held=True, physical=False)
    from_result = A.identify(plant, res, physical=False)
    np.testing.assert_allclose(from_file.base_parameters, from_result.base_parameters, rtol=1e-12, atol=1e-14)
    with pytest.raises(ValueError, match="held"):
        A.identify(plant, res, held="yes")


def test_the_command_takes_weights_and_the_held_rule(run, tmp_path, capsys):
    plant, res = run
    _frame(res).to_csv(tmp_path / "log.csv", index=False)
    assert main(["identify", str(tmp_path / "log.csv"), "--robot", "planar2", "--held", "--torque-noise",
                 "0.1,0.2"]) == 0
    fit = A.identify(plant, str(tmp_path / "log.csv"), held=True, torque_noise=[0.1, 0.2])
    assert f"relative residual {fit.relative_residual:.3g}" in capsys.readouterr().out
