"""Ctrl-C on a real `torquelab run` process: what was simulated is written, marked incomplete, exit 130."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import yaml

import torquelab as tl

START_TIMEOUT_S = 120  # python and torquelab's imports on a loaded machine
# 1.5 million samples of the panda (the compiled loop: ~12 s on a quiet 2-core machine, more when busy): far more
# than run before the signal, which comes SIGNAL_AFTER_S after "running" (room for numba to load the run's law, loop
# and reference from its cache on a busy machine: a signal before the first sample ends the run there, which is
# not what this test is about); the log is reserved lazily (~1 GB of address space, what ran is touched)
LONG = {"robot": {"name": "panda"}, "initial": {"q": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]},
        "controller": {"name": "ComputedTorque", "bandwidth": 10.0},
        "reference": {"kind": "sinusoid", "amplitude": [0.1] * 7, "frequency": [0.5] * 7},
        "duration": 1500.0}
SIGNAL_AFTER_S = 3.0


def _warm(tmp_path):
    """Run a short LONG once, so that the process below finds its law, loop and reference compiled on disk (a
    signal during the compile ends the run at its first sample, which this test is not about)."""
    from torquelab.experiment import build, load
    from torquelab.experiment._run import simulate_built

    short = tmp_path / "short.yaml"
    short.write_text(yaml.safe_dump({**LONG, "duration": 0.01}))
    assert simulate_built(build(load(short)[0])).path == "fast"


def test_sigint_writes_the_partial_run_and_exits_130(tmp_path):
    _warm(tmp_path)
    exp = tmp_path / "long.yaml"
    exp.write_text(yaml.safe_dump(LONG))
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "torquelab.cli.main", "run", str(exp), "-o", str(out), "--no-plots"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "MPLBACKEND": "Agg"})
    try:
        first = proc.stdout.readline()  # printed just before the simulation starts
        assert "running" in first, first + proc.stderr.read()
        time.sleep(SIGNAL_AFTER_S)
        proc.send_signal(signal.SIGINT)
        rest, err = proc.communicate(timeout=START_TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    res = tl.Result.load(out / "result.npz")
    assert res.status == 5 and not res.success and "interrupted (Ctrl-C)" in res.message
    assert res.path == "fast"  # the compiled loop, run in pieces between progress reports, heard the signal
    assert 0 < res.t[-1] < LONG["duration"] and np.all(np.isfinite(res.u))
    info = json.loads((out / "metrics.json").read_text())
    assert info["complete"] is False and "interrupted" in info["failure"]
    assert "did not complete" in (out / "report.html").read_text()
    assert "interrupted" in rest
    assert not [p for p in os.listdir(out) if p.startswith(".torquelab-tmp-")]  # no temp file left behind
