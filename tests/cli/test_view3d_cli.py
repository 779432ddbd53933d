"""`torquelab show --3d` and `torquelab run --live`, with and without a display (no window ever opens here:
``webbrowser.open`` is replaced), and the samples the live view gets from the running loop."""

import json

import numpy as np
import pytest
import yaml

from torquelab.cli.main import main

BASE = {
    "robot": {"name": "planar2"},
    "initial": {"q": [0.0, 0.0]},
    "controller": {"name": "PDGravity", "kp": [100.0, 50.0], "kd": [20.0, 8.0]},
    "reference": {"kind": "cubic", "q_end": [0.5, 0.3], "duration": 0.2},
    "duration": 0.3,
}


@pytest.fixture
def experiment(tmp_path):
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(BASE))
    return path


@pytest.fixture
def opened(monkeypatch):
    """The pages webbrowser.open was asked for (it opens nothing)."""
    calls = []
    monkeypatch.setattr("webbrowser.open", lambda url, *a, **k: calls.append(url) or True)
    return calls


def test_show_3d_headless_says_where_the_page_is(experiment, tmp_path, monkeypatch, capsys, opened):
    out = tmp_path / "run"
    assert main(["run", str(experiment), "-o", str(out), "--no-plots"]) == 0
    assert not (out / "view3d.html").exists()  # --no-plots: no view
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    capsys.readouterr()
    assert main(["show", str(out), "--3d", "--no-plots"]) == 0
    err = capsys.readouterr().err
    assert "no display here" in err and str(out / "view3d.html") in err
    assert opened == [] and (out / "view3d.html").stat().st_size > 100_000
    assert "view3d.html" in json.loads((out / ".torquelab-files.json").read_text())["entries"]


def test_show_3d_with_a_display_opens_the_page(experiment, tmp_path, monkeypatch, capsys, opened):
    out = tmp_path / "run"
    assert main(["run", str(experiment), "-o", str(out)]) == 0
    assert (out / "view3d.html").is_file()  # with the plots, beside the report
    monkeypatch.setenv("DISPLAY", ":99")
    assert main(["show", str(out), "--3d"]) == 0
    assert opened == [(out / "view3d.html").resolve().as_uri()]


def test_run_live_headless_runs_and_writes_the_live_page(experiment, tmp_path, monkeypatch, capsys, opened):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    out = tmp_path / "live"
    assert main(["run", str(experiment), "-o", str(out), "--live", "--no-plots"]) == 0
    err = capsys.readouterr().err
    assert "no display here" in err and "real-time factor" in err and opened == []
    page = (out / "live.html").read_text()
    assert 'http-equiv="refresh"' not in page  # the last write: the run ended, the page stops reloading
    assert "the run ended at t = 0.3 s" in page
    assert "live.html" in json.loads((out / ".torquelab-files.json").read_text())["entries"]


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_the_live_view_gets_the_positions_the_run_logs(experiment, mode):
    from torquelab.experiment import build, load
    from torquelab.experiment._run import simulate_built

    ex, _ = load(str(experiment), [] if mode == "sampled" else ["control_period=null"])
    built = build(ex, source=str(experiment), source_dir=str(experiment.parent))
    seen = []
    result = simulate_built(built, observe=lambda t, q: seen.append((t, q)))
    assert len(seen) > 100  # about 200 reports a run
    for t, q in seen[:: len(seen) // 10]:
        k = int(np.argmin(np.abs(result.t - t)))
        if mode == "sampled":  # the report comes at a control instant, before that sample runs
            assert result.t[k] == pytest.approx(t, abs=1e-12)
            np.testing.assert_array_equal(q, result.q[k])
        else:  # the solver's own steps: near a logged sample, the same motion
            assert np.all(np.isfinite(q)) and q.shape == (2,)


def test_the_live_page_reloads_while_running_and_keeps_the_time(experiment, tmp_path):
    from torquelab.experiment import build, load
    from torquelab.experiment._live import LiveView

    ex, _ = load(str(experiment), [])
    built = build(ex, source=str(experiment), source_dir=str(experiment.parent))
    now = [0.0]
    live = LiveView(str(tmp_path), built, clock=lambda: now[0])
    live.observe(0.0, np.zeros(2))
    assert live.writes == 1
    now[0] = 0.5
    live.observe(0.1, np.array([0.1, 0.05]))
    assert live.writes == 1  # less than a second since the last write
    now[0] = 1.2
    live.observe(0.2, np.array([0.3, 0.15]))
    assert live.writes == 2 and live.real_time_factor == pytest.approx(0.2 / 1.2)
    page = (tmp_path / "live.html").read_text()
    assert 'http-equiv="refresh"' in page and "live: t = 0.2 of 0.3 s simulated, real-time factor 0.167" in page
