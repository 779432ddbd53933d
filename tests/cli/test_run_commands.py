"""torquelab run / compare / show through the real entry point, on the shipped gallery."""

import json
import pathlib

import numpy as np
import pytest
import yaml

import torquelab as tl
from torquelab.cli.main import main

ROOT = pathlib.Path(__file__).resolve().parents[2]
GALLERY = sorted((ROOT / "examples" / "experiments").glob("*.yaml"))
BUILT_IN = {"PD", "PDGravity", "PID", "ComputedTorque", "VoltageDrive", "ConstantTorque"}


def laws_in(path):
    data = yaml.safe_load(path.read_text())
    blocks = [data["controller"]] + (data.get("compare") or [])
    names = set()
    for b in blocks:
        names.add(b["name"])
        if b.get("torque_controller"):
            names.add(b["torque_controller"]["name"])
    return names


def test_the_gallery_covers_every_built_in_law():
    covered = set().union(*(laws_in(p) for p in GALLERY))
    assert BUILT_IN <= covered, BUILT_IN - covered


@pytest.mark.parametrize("path", GALLERY, ids=[p.stem for p in GALLERY])
def test_every_gallery_experiment_runs(path, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(path), "-o", str(out), "--no-plots"]) == 0
    text = capsys.readouterr().out
    res = tl.Result.load(out / "result.npz")
    task = res.reference_kind == "task"  # rows: the tool's position and orientation errors
    assert ("rms e [m | rad]" if task else "rms e [rad]") in text and str(out) in text
    for name in ("experiment.yaml", "result.npz", "timeseries.parquet", "timeseries.csv", "metrics.json", "report.html"):
        assert (out / name).stat().st_size > 0, name
    info = json.loads((out / "metrics.json").read_text())
    assert res.success and info["complete"] and len(info["metrics"]) == (2 if task else res.n)
    frame = tl.Result.load(out / "result.npz").to_pandas()
    assert len(frame) == len(res.t)


def test_set_overrides_reach_the_run(tmp_path, capsys):
    src = ROOT / "examples" / "experiments" / "planar2_pd.yaml"
    assert main(["run", str(src), "-o", str(tmp_path), "--no-plots", "--set", "duration=0.25",
                 "--set", "controller.kp=[300, 150]"]) == 0
    res = tl.Result.load(tmp_path / "result.npz")
    assert res.t[-1] == pytest.approx(0.25)
    assert yaml.safe_load((tmp_path / "experiment.yaml").read_text())["controller"]["kp"] == [300.0, 150.0]


BLOW_UP = {"robot": {"name": "planar2"}, "initial": {"q": [0.0, 0.0]},
           "controller": {"name": "PD", "kp": [1e6, 1e6], "kd": [5e3, 5e3]},
           "reference": {"kind": "setpoint", "q": [0.5, 0.3]}, "duration": 1.0}


def test_a_failed_run_exits_1_and_writes_the_partial_result_and_where(tmp_path, capsys):
    exp = tmp_path / "bad.yaml"
    exp.write_text(yaml.safe_dump(BLOW_UP))
    out = tmp_path / "out"
    assert main(["run", str(exp), "-o", str(out), "--no-plots"]) == 1
    res = tl.Result.load(out / "result.npz")
    assert not res.success and res.status == 1 and res.t[-1] < 1.0
    info = json.loads((out / "metrics.json").read_text())
    assert info["complete"] is False and "The run stopped at t = " in info["failure"]
    assert "kd T / M" in info["failure"]  # the likely cause, from the sampling-stability check
    page = (out / "report.html").read_text()
    assert 'class="status failed"' in page and "The run stopped at t = " in page
    assert "The run stopped at t = " in capsys.readouterr().out


@pytest.mark.parametrize("args, expected", [
    (["run", "missing.yaml"], "missing.yaml: No such file or directory"),
    (["run", "{exp}", "--set", "controller.name=Nope"], "{exp}: controller.name: no control law 'Nope'; expected one of"),
    (["run", "{exp}", "--set", "duration=fast"], "{exp}: duration: Input should be a valid number"),
    (["run", "{exp}", "--set", "contoller.kp=1"], "{exp}: contoller: unknown field"),
    (["compare", "{exp}", "--controllers", "PD,Nope"], "compare[1].name: no control law 'Nope'"),
    (["compare", "{exp}", "--controllers", "PD,,PID"], "--controllers: expected comma-separated names"),
    (["show", "{tmp}"], "no result.npz in this folder"),
])
def test_bad_input_is_one_line_and_exit_2(args, expected, tmp_path, capsys):
    exp = tmp_path / "exp.yaml"
    exp.write_text(yaml.safe_dump({**BLOW_UP, "duration": 0.1}))
    args = [a.format(exp=exp, tmp=tmp_path) for a in args]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    assert expected.format(exp=exp) in err, err


def test_compare_runs_each_law_into_one_table_and_report(tmp_path, capsys):
    src = ROOT / "examples" / "experiments" / "planar2_compare.yaml"
    out = tmp_path / "cmp"
    assert main(["compare", str(src), "-o", str(out), "--controllers", "PD,ComputedTorque,PD", "--no-plots",
                 "--set", "duration=0.4"]) == 0
    text = capsys.readouterr().out
    for label in ("PD", "ComputedTorque", "PD-2"):
        assert f"\n{label} " in text
        assert tl.Result.load(out / label / "result.npz").success
    summary = json.loads((out / "summary.json").read_text())
    assert [r["controller"] for r in summary["runs"]] == ["PD", "ComputedTorque", "PD-2"]
    page = (out / "report.html").read_text()
    assert page.count("<tr>") == 1 + 3
    # the same law twice gives the same run
    np.testing.assert_array_equal(tl.Result.load(out / "PD" / "result.npz").q,
                                  tl.Result.load(out / "PD-2" / "result.npz").q)


def test_compare_uses_the_file_list_by_default(tmp_path, capsys):
    src = ROOT / "examples" / "experiments" / "planar2_compare.yaml"
    assert main(["compare", str(src), "-o", str(tmp_path), "--no-plots", "--set", "duration=0.2"]) == 0
    assert {p.name for p in tmp_path.iterdir() if p.is_dir()} == {"PD", "PDGravity", "PID", "ComputedTorque"}


def test_show_re_reports_a_folder_and_a_bare_result(tmp_path, capsys):
    src = ROOT / "examples" / "experiments" / "planar2_pd.yaml"
    run_dir = tmp_path / "run"
    assert main(["run", str(src), "-o", str(run_dir), "--no-plots", "--set", "duration=0.3"]) == 0
    assert main(["show", str(run_dir)]) == 0
    assert (run_dir / "tracking.png").stat().st_size > 1000 and (run_dir / "lyapunov.png").exists()
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "r.npz").write_bytes((run_dir / "result.npz").read_bytes())
    assert main(["show", str(bare / "r.npz"), "--no-plots"]) == 0
    assert "rms e [rad]" in capsys.readouterr().out and (bare / "report.html").exists()


@pytest.mark.parametrize("command", ["run", "compare", "show"])
def test_help_has_examples(command, capsys):
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    assert "examples:" in capsys.readouterr().out


def test_result_has_an_html_summary():
    r = tl.robots.load("planar2")
    res = tl.simulate(r, tl.control.PD(50, 10), tl.trajectory.Setpoint([0.2, 0.1]), t_final=0.05, q0=[0, 0])
    html = res._repr_html_()
    assert html.startswith("<div>") and "joint1" in html and "ok" in html and "<table>" in html


def test_compare_figures_overlay_every_run():
    from torquelab.experiment._run import figures

    r = tl.robots.load("planar2", actuators=True)
    ref = tl.trajectory.Setpoint([0.2, 0.1])
    runs = {name: tl.simulate(r, law, ref, t_final=0.05, q0=[0, 0])
            for name, law in (("PD", tl.control.PD(50, 10)), ("PDGravity", tl.control.PDGravity(r, 50, 10)))}
    items = dict((name, fig) for name, _, fig in figures(runs))
    assert set(items) == {"tracking.png", "torques.png", "voltages.png"}
    labels = [line.get_label() for line in items["tracking.png"].axes[0].get_lines()]
    assert {"PD", "PDGravity"} <= set(labels)
    for fig in items.values():
        for ax in fig.axes:
            if ax.get_visible() and ax.get_ylabel():
                assert "[" in ax.get_ylabel(), ax.get_ylabel()  # a unit on every axis


def test_state_plots_say_the_unit_of_every_parameter_estimate():
    from torquelab.plot._lyapunov import _unit

    for name in tl.robots.load("puma560").parameter_names:
        assert _unit(f"theta_hat[{name}]") in ("kg", "kg m", "kg m^2", "N m s/rad", "N m"), name
    r = tl.robots.load("planar2")
    res = tl.simulate(r, tl.control.PID(50, 20, 10), tl.trajectory.Setpoint([0.2, 0.1]), t_final=0.02, q0=[0, 0])
    labels = [ax.get_ylabel() for ax in tl.plot.controller_state(res, units="rad s").axes if ax.get_visible()]
    assert labels == ["z0 [rad s]", "z1 [rad s]"]
    assert all(label.endswith("[-]") for label in
               (ax.get_ylabel() for ax in tl.plot.controller_state(res).axes if ax.get_visible()))
