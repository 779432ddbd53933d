"""Real signals: the sweep process killed part-way and resumed; a worker process killed mid-run; the report
in a browser."""

import collections
import os
import re
import signal
import time

import pandas as pd
import pytest

from sweep_helpers import children, gone, process_state, start_cli, trace_lines, wait_for, write_sweep

# enough runs, each long enough, that a kill after the second record lands part-way: the compiled loop runs a
# planar2 run in milliseconds, so 8 runs of 0.6 s could all finish before the signal
RUNS = 24
# How soon the workers (and multiprocessing's resource tracker) must be gone once the sweep's process is
# SIGKILLed: the kernel kills them at once (PR_SET_PDEATHSIG); the tracker ends when its last writer does.
ORPHANS_GONE_S = 5.0


def _file(tmp_path):
    return write_sweep(tmp_path, {"random": {"samples": RUNS, "seed": 1, "draws": {
        "controller.bandwidth": {"dist": "uniform", "low": 6.0, "high": 12.0}}}}, duration=5.0)


def _records(runs):
    """The run records in ``runs`` (not an atomic write's temporary, which a SIGKILL can leave behind)."""
    return [p for p in runs.glob("*.json") if not p.name.startswith(".")] if runs.is_dir() else []


def test_a_sweep_killed_part_way_resumes_with_every_run_once_and_none_rerun(tmp_path):
    path, out, trace = _file(tmp_path), tmp_path / "out", tmp_path / "trace"
    proc = start_cli([path, "-o", out, "--workers", "1", "--no-report"], trace)
    runs = out / "runs"
    wait_for(lambda: len(_records(runs)) >= 2, "two recorded runs")
    os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its worker, with no chance to tidy up
    proc.communicate(timeout=60)
    before = {p.name: p.stat().st_mtime_ns for p in _records(runs)}
    assert 2 <= len(before) < RUNS
    started_before = len([e for e in trace_lines(trace) if e[0] == "start"])
    proc = start_cli([path, "-o", out, "--workers", "1", "--no-report"], trace)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    frame = pd.read_parquet(out / "results.parquet")
    assert len(frame) == RUNS and frame["run_id"].is_unique and (frame["status"] == "ok").all()
    assert {p.name: p.stat().st_mtime_ns for p in _records(runs) if p.name in before} == before
    resumed = [e for e in trace_lines(trace) if e[0] == "start"][started_before:]
    assert not ({e[1] for e in resumed} & {n[:-5] for n in before})  # no finished run ran again
    assert len(resumed) == RUNS - len(before), resumed
    assert f"{len(before)} found done" in stdout
    assert not [p for p in out.rglob(".torquelab-tmp-*")]


def test_a_sweep_killed_and_its_records_tampered_resumes_redoing_exactly_the_bad_ones(tmp_path):
    path, out, trace = _file(tmp_path), tmp_path / "out", tmp_path / "trace"
    proc = start_cli([path, "-o", out, "--workers", "1", "--no-report"], trace)
    runs = out / "runs"
    wait_for(lambda: len(_records(runs)) >= 6, "six recorded runs")
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    records = sorted(_records(runs))
    assert 6 <= len(records) < RUNS
    overwritten, empty, braces, half = records[:4]
    overwritten.write_bytes(records[4].read_bytes())  # another run's record
    empty.write_bytes(b"")
    braces.write_text("{}")
    half.write_bytes(half.read_bytes()[:40])
    bad = {p.name[:-5] for p in (overwritten, empty, braces, half)}
    good = {p.name[:-5] for p in records} - bad
    started_before = len([e for e in trace_lines(trace) if e[0] == "start"])

    proc = start_cli([path, "-o", out, "--workers", "1", "--no-report"], trace)
    stdout, stderr = proc.communicate(timeout=180)
    assert proc.returncode == 0, stderr
    assert stderr.count("torquelab sweep: warning: ") == 4 and all(f"{rid}.json: " in stderr for rid in bad), stderr
    resumed = [e[1] for e in trace_lines(trace) if e[0] == "start"][started_before:]
    assert bad <= set(resumed) and not (good & set(resumed))
    assert len(resumed) == len(set(resumed)) == RUNS - len(good)
    frame = pd.read_parquet(out / "results.parquet")
    assert len(frame) == RUNS and frame["run_id"].is_unique and (frame["status"] == "ok").all()
    assert sorted(p.name for p in runs.glob("*.bad")) == sorted(f"{rid}.json.bad" for rid in bad)
    assert not [p for p in out.rglob(".torquelab-tmp-*")] and not (out / "sweep.lock").exists()


def test_the_workers_end_when_the_sweeps_process_is_killed(tmp_path):
    path, out, trace = _file(tmp_path), tmp_path / "out", tmp_path / "trace"
    proc = start_cli([path, "-o", out, "--workers", "2", "--no-report"], trace)
    try:
        workers = wait_for(lambda: {e[2] for e in trace_lines(trace) if e[0] == "start"} if len(
            {e[2] for e in trace_lines(trace) if e[0] == "start"}) == 2 else None, "both workers running")
        spawned = set(children(proc.pid))
        assert workers <= spawned and len(spawned) >= 3, spawned  # the two workers and the resource tracker
        os.kill(proc.pid, signal.SIGKILL)  # the sweep's process alone: its children get no signal from us
        proc.wait(timeout=60)  # (not communicate: orphaned workers would hold its pipes open)
        deadline = time.monotonic() + ORPHANS_GONE_S
        while time.monotonic() < deadline and not all(gone(pid) for pid in spawned):
            time.sleep(0.05)
        assert all(gone(pid) for pid in spawned), {pid: process_state(pid) for pid in spawned}
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.communicate(timeout=60)
    proc = start_cli([path, "-o", out, "--workers", "2", "--no-report"], trace)  # and the lock is taken over
    stdout, stderr = proc.communicate(timeout=180)
    assert proc.returncode == 0, stderr
    assert len(pd.read_parquet(out / "results.parquet")) == RUNS


def test_a_worker_killed_mid_run_loses_and_duplicates_nothing(tmp_path):
    path, out, trace = _file(tmp_path), tmp_path / "out", tmp_path / "trace"
    proc = start_cli([path, "-o", out, "--workers", "2", "--no-report"], trace)

    def running():
        ends = {e[1] for e in trace_lines(trace) if e[0] == "end"}
        starts = [e for e in trace_lines(trace) if e[0] == "start" and e[1] not in ends]
        done = len(list((out / "runs").glob("*.json"))) if (out / "runs").is_dir() else 0
        return starts[-1] if starts and done >= 1 else None

    _, victim, pid = wait_for(running, "a run in progress")
    os.kill(pid, signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    frame = pd.read_parquet(out / "results.parquet")
    assert len(frame) == RUNS and frame["run_id"].is_unique
    starts = collections.Counter(e[1] for e in trace_lines(trace) if e[0] == "start")
    assert set(starts) == set(frame["run_id"])
    if victim in set(e[1] for e in trace_lines(trace) if e[0] == "end" and e[2] == pid):
        pytest.skip("the run finished before the signal landed")  # a race the test cannot close entirely
    assert starts[victim] >= 2 and frame.set_index("run_id").loc[victim, "status"] == "ok"


@pytest.mark.skipif(__import__("shutil").which("chromium") is None, reason="no chromium installed")
def test_the_sweep_report_loads_in_a_browser(tmp_path):
    import sys

    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "cli"))
    from test_run_report import browse  # the run report's harness

    from torquelab.cli.main import main

    path = write_sweep(tmp_path, {"grid": {"controller.bandwidth": [6.0, 12.0], "controller.damping_ratio":
                                           [0.7, 1.0]}, "metrics": ["max_error", "effort"]}, duration=0.3)
    assert main(["sweep", str(path), "-o", str(tmp_path / "out"), "--workers", "2"]) == 0
    page = tmp_path / "out" / "report.html"
    text = page.read_text()
    # nothing to fetch: the only URL is the XHTML namespace name in the 3-D viewer's script (a name, not a link)
    assert set(re.findall(r"https?://[^\s\"'<>&;]*", text)) <= {"http://www.w3.org/1999/xhtml"}
    assert "torquelab run " in text
    dom, console = browse(page)
    assert console == []
    assert dom.body.get("data-images") == "decoded" and dom.images == 2 + 2  # two parameters, two heat maps
    assert dom.body.get("data-views-ready") == "1"  # the worst runs' 3-D view built its scene
    assert (tmp_path / "out" / "view3d.html").is_file() and "The 3 worst runs by max_error" in text
    for name in os.listdir(tmp_path / "out" / "experiments"):
        assert (tmp_path / "out" / "runs" / name.replace(".yaml", ".json")).is_file()
