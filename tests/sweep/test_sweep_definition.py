"""The sweep block: expansion, draws, ids, and bad input refused in one line with exit status 2."""

import json

import numpy as np
import pytest

from torquelab.cli.main import main
from torquelab.experiment._sweep import SweepBlock, expand, run_id
from torquelab.experiment._sweep_api import plan

from sweep_helpers import write_sweep


def test_a_grid_is_every_combination_in_row_major_order_with_stable_ids():
    block = SweepBlock.model_validate({"grid": {"a": [1.0, 2.0], "b": ["x", "y", "z"]}})
    runs = expand(block)
    assert [tuple(r.parameters.values()) for r in runs] == [(a, b) for a in (1.0, 2.0) for b in "xyz"]
    assert [r.index for r in runs] == list(range(6))
    assert len({r.run_id for r in runs}) == 6
    # the id is a hash of the parameters alone: key order and the run's place do not matter
    assert run_id({"b": "x", "a": 1.0}) == runs[0].run_id
    assert [r.run_id for r in expand(block)] == [r.run_id for r in runs]


def test_draws_follow_their_distributions_and_do_not_depend_on_the_sample_count():
    spec = {"random": {"samples": 4000, "seed": 3, "draws": {
        "u": {"dist": "uniform", "low": -1.0, "high": 3.0},
        "l": {"dist": "log_uniform", "low": 1e-4, "high": 1e-2},
        "n": {"dist": "normal", "mean": 2.0, "std": 0.5},
        "i": {"dist": "integer", "low": 2, "high": 4},
        "c": {"dist": "choice", "values": ["PD", [1, 2]]}}}}
    runs = expand(SweepBlock.model_validate(spec))
    col = lambda k: np.array([r.parameters[k] for r in runs])  # noqa: E731
    N = len(runs)
    # bounds of a uniform sample; means within 5 standard errors (a 1-in-a-million miss)
    u, l_, n = col("u"), col("l"), col("n")
    assert u.min() >= -1.0 and u.max() < 3.0 and abs(u.mean() - 1.0) < 5 * (4 / np.sqrt(12)) / np.sqrt(N)
    assert l_.min() >= 1e-4 and l_.max() < 1e-2
    logs = np.log10(l_)
    assert abs(logs.mean() - (-3.0)) < 5 * (2 / np.sqrt(12)) / np.sqrt(N)  # uniform in the exponent
    assert abs(n.mean() - 2.0) < 5 * 0.5 / np.sqrt(N) and abs(n.std() - 0.5) < 0.05
    assert set(col("i").tolist()) == {2, 3, 4}
    assert all(type(r.parameters["i"]) is int for r in runs)
    assert {json.dumps(r.parameters["c"]) for r in runs} == {'"PD"', "[1, 2]"}
    fewer = expand(SweepBlock.model_validate({**spec, "random": {**spec["random"], "samples": 5}}))
    assert [r.parameters for r in fewer] == [r.parameters for r in runs[:5]]


def test_grid_and_draws_combine_with_common_draws_per_grid_point():
    block = SweepBlock.model_validate({"grid": {"g": [1, 2]}, "random": {
        "samples": 3, "draws": {"x": {"dist": "normal", "mean": 0.0, "std": 1.0}}}})
    runs = expand(block)
    assert len(runs) == 6 and block.parameters == ["g", "sample", "x"]
    assert [r.parameters["x"] for r in runs[:3]] == [r.parameters["x"] for r in runs[3:]]


@pytest.mark.parametrize("sweep, needle", [
    ({"grid": {"controller.nope": [1.0]}}, "sweep.grid.controller.nope"),
    ({"grid": {"duration": ["long"]}}, "sweep.grid.duration"),
    ({"grid": {"reference.q_end": [[0.1, 0.2]], "duration": []}}, "sweep.grid.duration"),
    ({"grid": {"duration": [1.0, 1.0]}}, "given twice"),
    ({"random": {"samples": 3, "draws": {"duration": {"dist": "gamma", "low": 1}}}}, "sweep.random.draws"),
    ({"random": {"samples": 3, "draws": {"duration": {"dist": "uniform", "low": 2.0, "high": 1.0}}}}, "high"),
    ({"random": {"samples": 3, "draws": {"duration": {"dist": "log_uniform", "low": 0.0, "high": 1.0}}}}, "low"),
    ({"random": {"samples": 0, "draws": {"duration": {"dist": "normal", "mean": 1.0, "std": 0.1}}}}, "samples"),
    ({"random": {"samples": 2, "draws": {"nope.x": {"dist": "normal", "mean": 1.0, "std": 0.1}}}}, "nope"),
    ({"grid": {"duration": [0.2]}, "metrics": ["speed"]}, "metrics"),
    ({"grid": {"duration": [0.2]}, "success": {"max_error": "small"}}, "success"),
    ({}, "expected a grid, random draws, or both"),
    ({"grid": {"duration": [float("nan")]}}, "sweep.grid.duration"),
])
def test_bad_sweeps_are_one_line_errors_with_exit_status_2(tmp_path, capsys, sweep, needle):
    path = write_sweep(tmp_path, sweep)
    assert main(["sweep", str(path), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("torquelab sweep: error: "), err
    assert needle in err, err
    assert not (tmp_path / "out" / "runs").exists()  # nothing ran


def test_a_file_without_a_sweep_block_and_bad_options_are_refused(tmp_path, capsys):
    path = write_sweep(tmp_path, {"grid": {"duration": [0.2]}})
    text = path.read_text().split("sweep:")[0]
    path.write_text(text)
    assert main(["sweep", str(path)]) == 2
    assert "sweep: missing" in capsys.readouterr().err
    for bad in (["--workers", "0"], ["--workers", "two"], ["--scheduler", "somewhere"]):
        with pytest.raises(SystemExit) if bad[0] == "--workers" else _no_raise():
            assert main(["sweep", str(path), *bad]) == 2
    import torquelab as tl

    for kw in ({"workers": 0}, {"workers": 1.5}, {"workers": True}, {"scheduler": 3}, {"overrides": "duration=1"}):
        with pytest.raises(ValueError, match=next(iter(kw))):
            tl.sweep(path, **kw)


class _no_raise:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_plan_reads_set_overrides_first(tmp_path):
    path = write_sweep(tmp_path, {"grid": {"controller.bandwidth": [5.0, 8.0]}})
    p = plan(path, ["duration=0.3"])
    assert p.context.data["duration"] == 0.3 and len(p.runs) == 2
    assert plan(path).digest != p.digest  # --set is part of the definition
