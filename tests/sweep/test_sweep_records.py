"""Issue 20, sweeps: a resume reuses a record only when it is its run's complete record from this experiment.

A record overwritten with another run's, empty, half-written, ``{}`` or not a file is named, set aside as
``<run_id>.json.bad`` and its run done again; a record of another experiment (``sweep.json`` deleted and the file
edited) refuses the resume in one line and touches nothing."""

import json
import os

import pandas as pd
import pytest

from torquelab.cli.main import main

from sweep_helpers import trace_lines, write_sweep

BANDWIDTHS = [6.0, 7.0, 8.0, 9.0, 10.0, 11.0]


def _sweep(capsys, path, out):
    code = main(["sweep", str(path), "-o", str(out), "--workers", "1", "--no-report"])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return code, captured


@pytest.fixture
def swept(tmp_path, capsys, monkeypatch):
    """A finished 6-run sweep: its file, folder, trace and table."""
    trace = tmp_path / "trace"
    monkeypatch.setenv("TORQUELAB_SWEEP_TRACE", str(trace))  # spawned workers inherit it
    path = write_sweep(tmp_path, {"grid": {"controller.bandwidth": BANDWIDTHS}})
    out = tmp_path / "out"
    code, _ = _sweep(capsys, path, out)
    assert code == 0
    frame = pd.read_parquet(out / "results.parquet")
    return path, out, trace, frame


def _started(trace, after=0):
    return [e[1] for e in trace_lines(trace) if e[0] == "start"][after:]


def test_tampered_records_are_named_set_aside_and_rerun_and_the_rest_reused(swept, tmp_path, capsys):
    path, out, trace, first = swept
    ids = list(first["run_id"])
    runs = out / "runs"
    (runs / f"{ids[0]}.json").write_bytes((runs / f"{ids[1]}.json").read_bytes())  # another run's record
    (runs / f"{ids[2]}.json").write_bytes(b"")  # 0 bytes
    (runs / f"{ids[3]}.json").write_text("{}")
    whole = (runs / f"{ids[4]}.json").read_bytes()
    (runs / f"{ids[4]}.json").write_bytes(whole[: len(whole) // 2])  # half-written
    bad = [ids[0], ids[2], ids[3], ids[4]]
    before = len(_started(trace))
    stamps = {rid: (runs / f"{rid}.json").stat().st_mtime_ns for rid in (ids[1], ids[5])}

    code, captured = _sweep(capsys, path, out)
    assert code == 0, captured.err
    warnings = [line for line in captured.err.splitlines() if line.startswith("torquelab sweep: warning: ")]
    assert len(warnings) == 4, captured.err
    reasons = {rid: next(w for w in warnings if f"{rid}.json:" in w) for rid in bad}
    assert f"run_id: expected {ids[0]}" in reasons[ids[0]] and "another run's record" in reasons[ids[0]]
    assert "empty (0 bytes)" in reasons[ids[2]]
    assert "run_id: missing" in reasons[ids[3]]
    assert "not JSON" in reasons[ids[4]]
    assert all(f"set aside as {rid}.json.bad" in reasons[rid] for rid in bad)
    assert "4 run now, 2 found done" in captured.out

    assert sorted(_started(trace, before)) == sorted(set(bad))  # exactly the bad ones ran again, once each
    assert {rid: (runs / f"{rid}.json").stat().st_mtime_ns for rid in stamps} == stamps  # good ones untouched
    assert (runs / f"{ids[2]}.json.bad").read_bytes() == b""  # the evidence is kept
    assert (runs / f"{ids[3]}.json.bad").read_text() == "{}"
    frame = pd.read_parquet(out / "results.parquet")
    assert list(frame["run_id"]) == ids and list(frame["controller.bandwidth"]) == BANDWIDTHS
    pd.testing.assert_frame_equal(frame.drop(columns="wall_s"), first.drop(columns="wall_s"))
    for rid in ids:  # every record is its own run's again
        assert json.loads((runs / f"{rid}.json").read_text())["run_id"] == rid

    code, captured = _sweep(capsys, path, out)  # and now nothing is left to redo
    assert code == 0 and "0 run now, 6 found done" in captured.out and "warning" not in captured.err


@pytest.mark.parametrize("tamper, why", [
    (lambda r: {**r, "parameters": {"controller.bandwidth": 99.0}}, "parameters: not this run's"),
    (lambda r: {**r, "metrics": {}}, "metrics.rms_error: expected a number, got NoneType"),
    (lambda r: {**r, "index": "0"}, "index: expected int, got str"),
    (lambda r: {k: v for k, v in r.items() if k != "experiment"}, "experiment: missing"),  # an older format
    (lambda r: [r], "expected a JSON object, got list"),
    (lambda r: {**r, "status": "great"}, "status: expected one of"),
])
def test_a_record_with_a_field_wrong_is_set_aside(swept, tmp_path, capsys, tamper, why):
    path, out, trace, first = swept
    rid = first["run_id"][2]
    record = out / "runs" / f"{rid}.json"
    record.write_text(json.dumps(tamper(json.loads(record.read_text()))))
    before = len(_started(trace))
    code, captured = _sweep(capsys, path, out)
    assert code == 0 and why in captured.err, captured.err
    assert _started(trace, before) == [rid]
    assert pd.read_parquet(out / "results.parquet")["controller.bandwidth"][2] == BANDWIDTHS[2]


def test_a_record_that_is_not_a_regular_file_is_set_aside_without_being_read(swept, tmp_path, capsys):
    path, out, trace, first = swept
    fifo, link = (out / "runs" / f"{rid}.json" for rid in first["run_id"][:2])
    fifo.unlink()
    os.mkfifo(fifo)  # opening it to read would block forever without O_NONBLOCK
    link.unlink()
    link.symlink_to("/dev/zero")  # reading it whole would never end
    code, captured = _sweep(capsys, path, out)
    assert code == 0 and captured.err.count("unreadable") == 2, captured.err
    assert "2 run now" in captured.out


def test_with_sweep_json_deleted_an_edited_experiment_is_refused_and_an_unchanged_one_resumes(swept, tmp_path,
                                                                                            capsys):
    path, out, trace, _ = swept
    names = sorted(os.listdir(out / "runs"))
    (out / "sweep.json").unlink()
    code, captured = _sweep(capsys, path, out)  # the same file: its records are good
    assert code == 0 and "0 run now, 6 found done" in captured.out
    (out / "sweep.json").unlink()
    path.write_text(path.read_text().replace("duration: 0.25", "duration: 0.3"))
    before = len(_started(trace))
    code, captured = _sweep(capsys, path, out)
    assert code == 2
    err = captured.err.strip()
    assert len(err.splitlines()) == 1 and "recorded from another experiment" in err, err
    assert "holds another sweep's runs" in err
    assert _started(trace, before) == [] and sorted(os.listdir(out / "runs")) == names  # nothing touched
    assert not (out / "sweep.json").exists()
    # the metrics and success bounds are part of what a record is: changing them is another sweep too
    path.write_text(path.read_text().replace("duration: 0.3", "duration: 0.25"))
    text = path.read_text().replace("sweep:\n", "sweep:\n  metrics: [max_error]\n", 1)
    path.write_text(text)
    code, captured = _sweep(capsys, path, out)
    assert code == 2 and "recorded from another experiment" in captured.err


def test_many_bad_records_are_named_up_to_a_cap_then_counted(tmp_path, capsys):
    from torquelab.cli.cmd_sweep import WARNINGS_SHOWN

    n = WARNINGS_SHOWN + 2
    path = write_sweep(tmp_path, {"grid": {"controller.bandwidth": [6.0 + i for i in range(n)]}})
    out = tmp_path / "out"
    assert _sweep(capsys, path, out)[0] == 0
    for record in (out / "runs").glob("*.json"):
        record.write_text("{}")
    code, captured = _sweep(capsys, path, out)
    assert code == 0
    lines = captured.err.splitlines()
    assert len([ln for ln in lines if "set aside as" in ln]) == WARNINGS_SHOWN
    assert lines[-1] == (f"torquelab sweep: warning: and 2 more bad records set aside ({out}/runs/*.json.bad); "
                         "their runs were done again")
    assert len(list((out / "runs").glob("*.json.bad"))) == n and f"{n} run now, 0 found done" in captured.out
