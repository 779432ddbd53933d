"""Loops a small input could make endless are bounded, with a message naming the bound (issue 20)."""

import inspect
import time

import numpy as np
import pytest

import torquelab as tl
from torquelab.cli.main import main
from torquelab.control._base import MAX_TRIALS
from torquelab.symbolic import ControlAffineSystem, simulate
from torquelab.symbolic._simulate import MAX_STEPS


def test_check_controller_bounds_n_trials():
    robot = tl.robots.load("planar2")
    law = tl.control.PD(10.0, 1.0)
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=rf"n_trials: expected an int <= {MAX_TRIALS}, got 1000000000"):
        tl.control.check_controller(law, robot, n_trials=10**9)
    assert time.perf_counter() - t0 < 1.0
    tl.control.check_controller(law, robot, n_trials=3)


@pytest.fixture(scope="module")
def double_integrator():
    return ControlAffineSystem.from_strings(states=["x1", "x2"], inputs=["u"], f=["x2", "0"], g=["0", "1"], h=["x1"])


def test_a_stiff_law_stops_at_max_steps_with_a_message(double_integrator):
    t0 = time.perf_counter()
    res = simulate(double_integrator, "-1000000*x2 - x1", x0=[1.0, 0.0], t_final=0.01, n_samples=101, max_steps=300)
    assert time.perf_counter() - t0 < 20.0
    assert not res.success and res.t_escape is None
    assert res.message.startswith("gave up after max_steps = 300 solver steps at t = ")
    assert "Radau" in res.message
    assert 1e-4 <= res.t[-1] < 0.01 and np.all(np.isfinite(res.x))  # the samples up to there are kept


def test_the_default_step_bound_is_max_steps_and_radau_solves_it(double_integrator):
    assert inspect.signature(simulate).parameters["max_steps"].default == MAX_STEPS
    res = simulate(double_integrator, "-1000000*x2 - x1", x0=[1.0, 0.0], t_final=10.0, method="Radau")
    assert res.success and res.t[-1] == 10.0


def test_max_steps_is_checked(double_integrator):
    with pytest.raises(ValueError, match="max_steps: expected an int >= 1, got 0"):
        simulate(double_integrator, "-x1", x0=[1.0, 0.0], t_final=1.0, max_steps=0)


def test_linearize_stops_at_its_time_budget_with_one_line(tmp_path, capsys):
    path = tmp_path / "deg40.yaml"
    path.write_text('states: [x1, x2]\ninputs: [u]\nf: ["x2", "(x1+x2+1)**40"]\ng: ["0", "1"]\nh: ["x1"]\n')
    t0 = time.perf_counter()
    status = main(["linearize", str(path), "--time-budget", "1"])
    elapsed = time.perf_counter() - t0
    err = capsys.readouterr().err.strip()
    assert status == 2 and err.count("\n") == 0, err
    # whichever budget ends it first, the CLI's wall clock or the analysis's own between steps: one line, the file
    assert ("gave up after 1 s (--time-budget)" in err or "pass a larger time_budget" in err) and "deg40.yaml" in err
    assert elapsed < 15.0  # the analysis itself takes ~10-30 s on this system


def test_linearize_still_answers_a_small_system(tmp_path, capsys):
    path = tmp_path / "small.yaml"
    path.write_text('states: [x1, x2]\ninputs: [u]\nf: ["x2", "-x1"]\ng: ["0", "1"]\nh: ["x1"]\n')
    assert main(["linearize", str(path), "--time-budget", "60"]) == 0
    assert "relative degree" in capsys.readouterr().out


def test_linearize_time_budget_is_checked(tmp_path, capsys):
    path = tmp_path / "small.yaml"
    path.write_text('states: [x1]\ninputs: [u]\nf: ["-x1"]\ng: ["1"]\nh: ["x1"]\n')
    assert main(["linearize", str(path), "--time-budget", "-1"]) == 2
    assert "--time-budget: expected a number of seconds > 0" in capsys.readouterr().err
