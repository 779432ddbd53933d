"""Ctrl-C on a real `torquelab run` process: what was simulated is written, marked incomplete, exit 130.

The signal comes once the run is simulating: the test reads the progress bar (stderr on a pseudo-terminal) and
sends SIGINT when it shows t >= SIGNAL_AT_S, so a cold numba cache (the first run compiles its law, reference and
loop, a minute on a busy 2-core machine) or a loaded machine only makes it wait longer, never signal during the
compile (which ends a run at its first sample: another behaviour, not this test's).
"""

import json
import os
import pathlib
import re
import select
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

import torquelab as tl

from cli_helpers import cli

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXPERIMENT = ROOT / "examples" / "experiments" / "puma560_computed_torque.yaml"
DURATION_S = 1500.0  # 1.5 million samples planned (the log is reserved lazily: only what ran is touched)
SIGNAL_AT_S = 40.0  # simulated: 40,000 samples, more than CSV_MAX_SAMPLES
START_TIMEOUT_S = 600  # imports and a cold-cache compile on a loaded machine, before the first progress frame
EXIT_TIMEOUT_S = 300  # from the signal to the exit: seconds on a quiet machine (the CSV of issue 19.2 took minutes)
_FRAME = re.compile(rb"t = ([0-9.e+-]+)/")


def _read(fd, timeout: float) -> bytes:
    ready, _, _ = select.select([fd], [], [], timeout)
    if not ready:
        return b""
    try:
        return os.read(fd, 65536)
    except OSError:  # the child closed the terminal
        return b""


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs a pseudo-terminal for the progress bar")
def test_sigint_writes_the_partial_run_at_once_and_exits_130(tmp_path):
    from torquelab.experiment._run import CSV_MAX_SAMPLES

    out = tmp_path / "out"
    master, slave = os.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "torquelab.cli.main", "run", str(EXPERIMENT), "-o", str(out),
                             "--no-plots", "--set", f"duration={DURATION_S}"], stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=slave, env={**os.environ, "MPLBACKEND": "Agg"})
    os.close(slave)
    err = b""
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        shown = 0.0
        while shown < SIGNAL_AT_S:  # the loop runs: its progress reports come from the compiled loop itself
            assert proc.poll() is None, err.decode(errors="replace")[-3000:]
            assert time.monotonic() < deadline, f"no progress to t = {SIGNAL_AT_S} s: {err[-2000:]!r}"
            err += _read(master, 0.5)
            frames = _FRAME.findall(err[-4000:])
            shown = float(frames[-1]) if frames else 0.0
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        said = None
        while proc.poll() is None:
            assert time.monotonic() < sent + EXIT_TIMEOUT_S, err[-2000:]
            err += _read(master, 0.2)
            if said is None and b"Ctrl-C: stopping the run" in err:
                said = time.monotonic() - sent
        exited = time.monotonic() - sent
        while chunk := _read(master, 0.2):
            err += chunk
        stdout = proc.stdout.read().decode()
    finally:
        os.close(master)
        if proc.poll() is None:
            proc.kill()
    text = err.decode(errors="replace")
    assert proc.returncode == 130, text[-3000:]
    assert "Traceback" not in text
    res = tl.Result.load(out / "result.npz")
    assert res.status == 5 and not res.success and "interrupted (Ctrl-C)" in res.message
    assert res.path == "fast"  # the compiled loop, run in pieces between progress reports, heard the signal
    assert SIGNAL_AT_S <= res.t[-1] < DURATION_S and np.all(np.isfinite(res.u))
    # said at once, then what is written, then written: the time series as Parquet, and no CSV of a long run
    assert said is not None and "interrupted (Ctrl-C) at t =" in text, text[-2000:]
    assert f"writing {len(res.t):,} samples (result.npz, timeseries.parquet, report.html)" in text, text[-2000:]
    assert len(res.t) > CSV_MAX_SAMPLES and not (out / "timeseries.csv").exists()
    frame = pd.read_parquet(out / "timeseries.parquet")
    assert np.array_equal(frame.index.to_numpy(), res.t) and np.array_equal(frame["q_joint1"].to_numpy(),
                                                                             res.q[:, 0])
    info = json.loads((out / "metrics.json").read_text())
    assert info["complete"] is False and "interrupted" in info["failure"]
    assert "did not complete" in (out / "report.html").read_text()
    assert "interrupted" in stdout
    assert not [p for p in os.listdir(out) if p.startswith(".torquelab-tmp-")]  # no temp file left behind
    print(f"{len(res.t)} samples: notice after {said:.2f} s, exit {exited:.2f} s after the signal")


def test_a_long_run_says_what_it_writes_and_writes_the_csv_when_asked(tmp_path):
    from torquelab.experiment._run import CSV_MAX_SAMPLES

    long = f"duration={(CSV_MAX_SAMPLES + 5) / 1000}"  # 1 ms samples: just over the CSV's limit
    src = ROOT / "examples" / "experiments" / "planar2_pd.yaml"
    proc = cli("run", src, "-o", tmp_path / "a", "--no-plots", "--set", long)
    res = tl.Result.load(tmp_path / "a" / "result.npz")
    assert len(res.t) > CSV_MAX_SAMPLES and f"writing {len(res.t):,} samples" in proc.stderr
    assert (tmp_path / "a" / "timeseries.parquet").exists() and not (tmp_path / "a" / "timeseries.csv").exists()
    cli("run", src, "-o", tmp_path / "b", "--no-plots", "--set", long, "--csv")
    csv = pd.read_csv(tmp_path / "b" / "timeseries.csv", index_col="t")
    frame = pd.read_parquet(tmp_path / "b" / "timeseries.parquet")
    assert list(csv.columns) == list(frame.columns) and len(csv) == len(res.t)
    np.testing.assert_allclose(csv.to_numpy(), frame.to_numpy(), rtol=1e-15, atol=0)
    # a short run gets its CSV by default, and says nothing of writing
    short = cli("run", src, "-o", tmp_path / "c", "--no-plots", "--set", "duration=0.2")
    assert (tmp_path / "c" / "timeseries.csv").exists() and "writing" not in short.stderr
