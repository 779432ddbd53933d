"""Issue 20, sweeps: a sweep too large to plan, or a draw a float64 / int64 cannot hold, is refused in one line
(exit status 2) before anything is built."""

import time

import pytest

from torquelab.cli.main import main
from torquelab.experiment import _sweep
from torquelab.experiment._sweep import MAX_CHECKED_VALUES, MAX_RUNS, SweepBlock, expand

from sweep_helpers import write_sweep

# The refusal counts runs from the axis lengths: it must not take the seconds to minutes of expanding them.
# Generous for a loaded 2-core machine (it takes ~50 ms here; expanding 9e6 runs takes minutes).
REFUSE_WITHIN_S = 5.0


def _one_line_error(capsys, args) -> str:
    assert main(args) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("torquelab sweep: error: "), err
    assert "Traceback" not in captured.err
    return err


@pytest.fixture
def no_expansion(monkeypatch):
    """Planning must refuse before it expands a single run."""
    def refuse(*args, **kwargs):
        raise AssertionError("the sweep was expanded before its size was checked")

    monkeypatch.setattr(_sweep, "expand", refuse)
    monkeypatch.setattr(_sweep, "draws", refuse)
    monkeypatch.setattr("torquelab.experiment._sweep_api.expand", refuse)


@pytest.mark.parametrize("sweep, needle", [
    ({"grid": {"controller.bandwidth": [float(i + 1) for i in range(3000)],
               "controller.damping_ratio": [0.5 + i / 3000 for i in range(3000)]}},
     f"expected at most {MAX_RUNS} runs (docs/sweeps.md: split a larger study into several sweeps), "
     "got 9000000 (3000 x 3000)"),
    ({"random": {"samples": 10_000_000, "draws": {"seed": {"dist": "integer", "low": 0, "high": 9}}}},
     f"sweep.random.samples: Input should be less than or equal to {MAX_RUNS}, got 10000000"),
    ({"grid": {"controller.bandwidth": [float(i + 1) for i in range(10)]},
      "random": {"samples": MAX_RUNS // 10 + 1, "draws": {"seed": {"dist": "integer", "low": 0, "high": 9}}}},
     f"got {10 * (MAX_RUNS // 10 + 1)} (10 grid points x {MAX_RUNS // 10 + 1} draws)"),
    ({"grid": {"controller.bandwidth": [float(i + 1) for i in range(MAX_CHECKED_VALUES + 1)]}},
     f"expected at most {MAX_CHECKED_VALUES} grid and choice values in all"),
    ({"grid": {"controller.bandwidth": [float(i + 1) for i in range(MAX_CHECKED_VALUES // 2)]},
      "random": {"samples": 1, "draws": {"seed": {"dist": "choice", "values": list(range(MAX_CHECKED_VALUES))}}}},
     f"got {MAX_CHECKED_VALUES // 2 + MAX_CHECKED_VALUES}"),
])
def test_a_sweep_past_the_limits_is_refused_in_one_line_before_anything_is_built(tmp_path, capsys, no_expansion,
                                                                                sweep, needle):
    path = write_sweep(tmp_path, sweep)
    start = time.perf_counter()
    err = _one_line_error(capsys, ["sweep", str(path), "-o", str(tmp_path / "out")])
    assert time.perf_counter() - start < REFUSE_WITHIN_S
    assert needle in err, err
    assert not (tmp_path / "out").exists()


def test_sweeps_at_the_limits_are_accepted():
    draw = {"seed": {"dist": "integer", "low": 0, "high": 9}}
    assert SweepBlock.model_validate({"random": {"samples": MAX_RUNS, "draws": draw}}).size == MAX_RUNS
    grid = SweepBlock.model_validate({"grid": {"a": list(range(100)), "b": list(range(MAX_RUNS // 100))}})
    assert grid.size == MAX_RUNS
    assert SweepBlock.model_validate({"grid": {"a": list(range(MAX_CHECKED_VALUES))}}).size == MAX_CHECKED_VALUES


@pytest.mark.parametrize("draw, needle", [
    ({"dist": "uniform", "low": -1e308, "high": 1e308},
     "sweep.random.draws.controller.bandwidth.uniform.high: expected high - low to be a float64"),
    ({"dist": "normal", "mean": 1e308, "std": 1e307},
     "sweep.random.draws.controller.bandwidth.normal.std: expected |mean| + 100 std to be a float64"),
    ({"dist": "integer", "low": 0, "high": 2 ** 70},
     "sweep.random.draws.controller.bandwidth.integer.high: expected an integer numpy can draw (int64"),
    ({"dist": "integer", "low": -(2 ** 70), "high": 3},
     "sweep.random.draws.controller.bandwidth.integer.low: expected an integer numpy can draw (int64"),
])
def test_a_draw_a_float64_or_int64_cannot_hold_is_a_one_line_error_naming_it(tmp_path, capsys, draw, needle):
    path = write_sweep(tmp_path, {"random": {"samples": 2, "draws": {"controller.bandwidth": draw}}})
    err = _one_line_error(capsys, ["sweep", str(path), "-o", str(tmp_path / "out")])
    assert needle in err, err


def test_draws_at_the_edges_of_what_is_allowed_are_drawn():
    """The limits refuse only what numpy cannot draw: the widest integer range and a huge finite one work."""
    runs = expand(SweepBlock.model_validate({"random": {"samples": 50, "draws": {
        "i": {"dist": "integer", "low": -(2 ** 63), "high": 2 ** 63 - 1},
        "u": {"dist": "uniform", "low": -8e307, "high": 8e307},
        "n": {"dist": "normal", "mean": 0.0, "std": 1e305}}}}))
    i = [r.parameters["i"] for r in runs]
    assert all(-(2 ** 63) <= v <= 2 ** 63 - 1 for v in i) and len(set(i)) == 50
    assert all(abs(r.parameters["u"]) <= 8e307 and abs(r.parameters["n"]) < 1e308 for r in runs)
