"""What `torquelab compare` writes reruns what it ran, law by law and as a whole; `torquelab show` takes its folder.

Every file a run writes must rerun that run bit for bit: each law's experiment.yaml through `torquelab run`, the
comparison's own experiment.yaml through `torquelab compare`, for every law compare can run (the joint laws on a
planar arm with motors, the task-space laws on the UR5).
"""

import json

import numpy as np
import pytest
import yaml

import torquelab as tl

from cli_helpers import assert_same_run, cli

# the file's own controller differs from every entry of its compare list (name, bandwidth, gains): issue 19.3
# was each law's experiment.yaml taking name and bandwidth from it
JOINT = {
    "name": "every_joint_law", "description": "each law on one move, a wrong model",
    "robot": {"name": "planar2", "options": {"actuators": True}},
    "model": {"mass_error": 0.2}, "seed": 3,
    "initial": {"q": [0.0, 0.0]},
    "controller": {"name": "ComputedTorque", "bandwidth": 20.0},
    "compare": [
        {"name": "PD"},
        {"name": "PDGravity", "bandwidth": 8.0},
        {"name": "PID", "ki": [40.0, 10.0]},
        {"name": "ComputedTorque", "damping_ratio": 0.8},
        {"name": "ConstantTorque"},
        {"name": "VoltageDrive", "torque_controller": {"name": "PD", "kp": [200.0, 50.0], "kd": [30.0, 8.0]}},
        {"name": "RobustInverseDynamics", "kp": 100.0, "kd": 20.0, "rho": 1.0, "epsilon": 0.1},
        {"name": "PassivityBasedRobust", "lam": 5.0, "kd": 20.0, "rho": 0.01, "epsilon": 1.0},
        {"name": "SlotineLi", "lam": 5.0, "kd": 20.0, "gamma": 50.0},
        {"name": "SlotineLi", "label": "SlotineLi projected", "lam": 5.0, "kd": 20.0, "gamma": 50.0,
         "projection": True, "control_period": 0.001},
        {"name": "AdaptiveInverseDynamics", "kp": 100.0, "kd": 20.0, "gamma": 50.0},
    ],
    "reference": {"kind": "quintic", "q_end": [0.6, 0.3], "duration": 0.2},
    "duration": 0.25,
}
TASK = {
    "robot": {"name": "ur5"}, "initial": {"q": [0.0, -1.2, 1.5, -1.9, -1.57, 0.0]},
    "controller": {"name": "PD"},
    "compare": [{"name": "TaskSpaceInverseDynamics", "bandwidth": 20.0}, {"name": "OperationalSpace"}],
    "reference": {"kind": "circle", "radius": 0.05, "period": 2.0}, "duration": 0.1,
}


def _laws_compare_can_run():
    """Every listed law, by the kind of reference it takes."""
    return {name: cls.reference_kind for name, cls in tl.control.available().items()
            if getattr(cls, "measures", "output") != "state"}  # a flexible-joint law: flexible_joint_compare.yaml


def test_the_two_experiments_cover_every_law():
    covered = {b["name"] for b in JOINT["compare"] + TASK["compare"]}
    assert covered == set(_laws_compare_can_run()), set(_laws_compare_can_run()) ^ covered


@pytest.mark.parametrize("experiment", [JOINT, TASK], ids=["joint", "task"])
def test_every_file_compare_writes_reruns_its_run_bit_for_bit(experiment, tmp_path):
    src = tmp_path / "exp.yaml"
    src.write_text(yaml.safe_dump(experiment))
    out = tmp_path / "cmp"
    cli("compare", src, "-o", out, "--no-plots")
    summary = json.loads((out / "summary.json").read_text())
    labels = [r["controller"] for r in summary["runs"]]
    assert len(labels) == len(experiment["compare"]) and all(r["status"] == "ok" for r in summary["runs"]), summary
    # each law's own file: the law that ran, with its gains, and nothing of the file's top-level controller
    for row, block in zip(summary["runs"], experiment["compare"]):
        run_dir = out / row["folder"]
        written = yaml.safe_load((run_dir / "experiment.yaml").read_text())["controller"]
        assert written["name"] == block["name"]
        assert written["bandwidth"] == block.get("bandwidth", 10.0)
        assert tl.Result.load(run_dir / "result.npz").success
        again = tmp_path / "rerun" / row["folder"]
        cli("run", run_dir / "experiment.yaml", "-o", again, "--no-plots")
        assert_same_run(run_dir, again)
    # the comparison's own file reruns every law, into the same folders
    top = yaml.safe_load((out / "experiment.yaml").read_text())
    assert [b["label"] for b in top["compare"]] == labels
    again = tmp_path / "again"
    cli("compare", out / "experiment.yaml", "-o", again, "--no-plots")
    for row in summary["runs"]:
        assert_same_run(out / row["folder"], again / row["folder"])
    assert json.loads((again / "summary.json").read_text()) == summary
    # the report shows that file, not one law's block under another's name
    page = (out / "report.html").read_text()
    from html import escape

    assert escape((out / "experiment.yaml").read_text()) in page


def test_show_a_compare_folder_writes_its_table_and_overlaid_plots(tmp_path):
    src = tmp_path / "exp.yaml"
    src.write_text(yaml.safe_dump({**JOINT, "compare": JOINT["compare"][:3]}))
    out = tmp_path / "cmp"
    cli("compare", src, "-o", out, "--no-plots")
    shown = tmp_path / "shown"
    proc = cli("show", out, "-o", shown)
    expected = json.loads((out / "summary.json").read_text())
    for row in expected["runs"]:
        assert f"\n{row['controller']} " in proc.stdout, proc.stdout
    # the table is the runs' own, recomputed from their result.npz: the same numbers as compare's
    got = json.loads((shown / "summary.json").read_text())
    assert [{k: v for k, v in r.items() if k != "folder"} for r in got["runs"]] == \
        [{k: v for k, v in r.items() if k != "folder"} for r in expected["runs"]]
    for row in got["runs"]:  # the folders are found again from where the page was written
        assert tl.Result.load(shown / row["folder"] / "result.npz").success
    for name in ("tracking.png", "torques.png", "voltages.png"):
        assert (shown / name).stat().st_size > 5000, name
    page = (shown / "report.html").read_text()
    assert page.count("<tr>") == 1 + 3 and page.count("<img") == 3
    # in place, too
    cli("show", out)
    assert (out / "tracking.png").stat().st_size > 5000


def test_show_names_a_compare_folder_whose_run_is_missing(tmp_path):
    src = tmp_path / "exp.yaml"
    src.write_text(yaml.safe_dump({**JOINT, "compare": JOINT["compare"][:2]}))
    out = tmp_path / "cmp"
    cli("compare", src, "-o", out, "--no-plots")
    (out / "PDGravity" / "result.npz").unlink()
    proc = cli("show", out, expect=2)
    err = proc.stderr.strip()
    assert "\n" not in err and "'PDGravity' has no" in err and "result.npz" in err, err
    err = cli("show", out, "--animate", expect=2).stderr.strip()
    assert "\n" not in err and "--animate: a comparison has no one arm to animate" in err, err
    (out / "summary.json").write_text('{"runs": 3}')
    err = cli("show", out, expect=2).stderr.strip()
    assert "\n" not in err and "summary.json: not a comparison's summary" in err, err
    (out / "summary.json").write_text('{"runs": [{"controller": "PD", "folder": "../../etc"}]}')
    err = cli("show", out, expect=2).stderr.strip()
    assert "\n" not in err and "expected a run folder inside" in err, err


def test_the_run_and_the_time_series_files_agree(tmp_path):
    """timeseries.parquet is the Result's samples (and the disturbance) to the bit; the CSV of a small run too."""
    from torquelab.experiment import build, load
    from torquelab.experiment._run import timeseries

    data = {**JOINT, "compare": None, "disturbances": [{"kind": "step", "torque": [1.0, -2.0], "time": 0.1}]}
    src = tmp_path / "exp.yaml"
    src.write_text(yaml.safe_dump(data))
    out = tmp_path / "run"
    cli("run", src, "-o", out, "--no-plots")
    import pandas as pd

    res = tl.Result.load(out / "result.npz")
    frame = pd.read_parquet(out / "timeseries.parquet")
    expected = timeseries(build(load(src)[0]), res)
    pd.testing.assert_frame_equal(frame, expected, check_exact=True)
    assert np.array_equal(frame["d_joint2"].to_numpy(), np.where(res.t >= 0.1, -2.0, 0.0))
    csv = pd.read_csv(out / "timeseries.csv", index_col="t")
    np.testing.assert_allclose(csv.to_numpy(), frame.to_numpy(), rtol=1e-15, atol=0)
