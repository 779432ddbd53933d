"""Running sweeps: the same table on 1 and 2 local workers and on Dask; failures are rows; the folder."""

import json
import math

import numpy as np
import pandas as pd
import pytest

import torquelab as tl
from torquelab.cli.main import main

from sweep_helpers import write_sweep

GRID = {"controller.bandwidth": [6.0, 12.0], "controller.damping_ratio": [0.7, 1.0]}
MC = {"samples": 3, "seed": 5, "draws": {"robot.payload.mass": {"dist": "uniform", "low": 0.0, "high": 2.0}}}
METRICS = ["rms_error", "max_error", "final_error", "settling_time", "overshoot", "saturation", "effort", "energy",
           "peak_torque"]


def _sorted(frame: pd.DataFrame) -> pd.DataFrame:
    return frame.drop(columns=["wall_s"]).sort_values("run_id").reset_index(drop=True)


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep")
    return write_sweep(folder, {"grid": GRID, "random": MC, "metrics": METRICS, "success": {"max_error": 0.05}},
                       robot={"name": "planar2", "payload": {"mass": 0.0}})


@pytest.fixture(scope="module")
def one_worker(sweep_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("one") / "out"
    return out, tl.sweep(sweep_file, output=out, workers=1)


def test_one_row_per_run_with_parameters_metrics_and_the_files(one_worker):
    out, frame = one_worker
    assert len(frame) == 12 and frame["run_id"].is_unique and list(frame["index"]) == list(range(12))
    assert list(frame.columns[:4]) == ["run_id", "index", "status", "message"]
    assert set(GRID) | {"sample", "robot.payload.mass"} | set(METRICS) | {"success", "wall_s"} <= set(frame.columns)
    assert (frame["status"] == "ok").all()
    for name in ("results.parquet", "results.csv", "sweep.json"):
        assert (out / name).is_file()
    pd.testing.assert_frame_equal(pd.read_parquet(out / "results.parquet"), frame)
    csv = pd.read_csv(out / "results.csv")
    np.testing.assert_array_equal(csv["rms_error"].to_numpy(), frame["rms_error"].to_numpy())  # repr round-trips
    assert len(list((out / "runs").glob("*.json"))) == 12


def test_the_metrics_are_those_of_a_plain_simulate_of_the_same_run(one_worker, sweep_file):
    """An independent path: the run rebuilt by hand with --set and torquelab.simulate, measured here."""
    from torquelab.experiment import build, load

    _, frame = one_worker
    row = frame.iloc[7]
    sets = [f"{k}={float(row[k])!r}" for k in (*GRID, "robot.payload.mass")]
    ex, _ = load(sweep_file, sets)
    b = build(ex)
    res = tl.simulate(b.plant, b.controller, b.reference, **b.options)
    e = res.q - res.q_des
    assert row["max_error"] == np.abs(e).max()
    assert row["rms_error"] == np.sqrt((e ** 2).mean(axis=0)).max()
    dt = np.diff(res.t)
    assert math.isclose(row["effort"], float((res.u[:-1] ** 2 * dt[:, None]).sum()), rel_tol=1e-12)
    assert row["success"] == (row["max_error"] <= 0.05)


def test_the_same_table_on_two_workers_and_through_dask(one_worker, sweep_file, tmp_path):
    from distributed import Client, LocalCluster

    _, one = one_worker
    two = tl.sweep(sweep_file, output=tmp_path / "two", workers=2)
    pd.testing.assert_frame_equal(_sorted(one), _sorted(two), check_exact=True)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        dask = tl.sweep(sweep_file, workers=1, scheduler=client)
    pd.testing.assert_frame_equal(_sorted(one), _sorted(dask), check_exact=True)


def test_a_run_that_blows_up_or_cannot_be_built_is_a_row_with_its_message(tmp_path):
    # kp = 1e6 at a 20 ms period: the sampled loop is unstable (sampling_stability says so); a 3-vector
    # kp on a 2-joint arm cannot be built
    path = write_sweep(tmp_path, {"grid": {"controller.kp": [[30.0, 20.0], [1e6, 1e6], [1.0, 2.0, 3.0]]}},
                       controller={"name": "PD", "kd": [5.0, 3.0]}, control_period=0.02, duration=0.5)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "-o", str(out), "--workers", "1", "--no-report"]) == 0
    frame = pd.read_parquet(out / "results.parquet")
    assert list(frame["status"]) == ["ok", "failed", "error"]
    assert "blow-up" in frame["message"][1] or "non-finite" in frame["message"][1], frame["message"][1]
    assert "kp" in frame["message"][2]
    assert not frame["success"].any() or frame["success"].tolist() == [True, False, False]
    assert math.isfinite(frame["max_error"][1]) and math.isnan(frame["max_error"][2])
    assert json.loads(frame["controller.kp"][1]) == [1e6, 1e6]  # lists are JSON text in the table


def test_a_changed_definition_is_refused_and_the_same_one_resumes(tmp_path, capsys):
    path = write_sweep(tmp_path, {"grid": {"controller.bandwidth": [6.0, 9.0]}})
    out = tmp_path / "out"
    assert main(["sweep", str(path), "-o", str(out), "--workers", "1", "--no-report"]) == 0
    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()}
    assert main(["sweep", str(path), "-o", str(out), "--workers", "1", "--no-report"]) == 0
    assert "0 run now, 2 found done" in capsys.readouterr().out
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()} == stamps
    assert main(["sweep", str(path), "-o", str(out), "--set", "duration=0.3"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "holds a different sweep" in err
    path.write_text(path.read_text().replace("9.0", "10.0"))
    assert main(["sweep", str(path), "-o", str(out)]) == 2
    assert "definition hash" in capsys.readouterr().err
