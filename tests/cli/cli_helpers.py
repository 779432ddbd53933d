"""Driving the real `torquelab` command in a subprocess, and comparing what two runs wrote, bit for bit."""

import os
import subprocess
import sys

import numpy as np
import pandas as pd

# a fresh process's imports, and numba compiling each law once on an empty cache, on a busy 2-core machine
CLI_TIMEOUT_S = 900


def cli(*args, cwd=None, env=None, expect=0):
    """Run ``torquelab ARGS`` (python -m torquelab.cli.main) and return the CompletedProcess; check its exit status."""
    proc = subprocess.run([sys.executable, "-m", "torquelab.cli.main", *map(str, args)], capture_output=True,
                          text=True, timeout=CLI_TIMEOUT_S, cwd=cwd,
                          env={**os.environ, "MPLBACKEND": "Agg", **(env or {})})
    assert proc.returncode == expect, (args, proc.returncode, proc.stdout[-2000:], proc.stderr[-4000:])
    assert "Traceback" not in proc.stderr, proc.stderr[-4000:]
    return proc


def assert_same_run(a, b):
    """The run folders ``a`` and ``b`` hold the same run: every array of result.npz and the time series, to the bit."""
    with np.load(a / "result.npz", allow_pickle=False) as x, np.load(b / "result.npz", allow_pickle=False) as y:
        assert sorted(x.files) == sorted(y.files)
        for key in x.files:
            assert np.array_equal(x[key], y[key], equal_nan=x[key].dtype.kind == "f"), (a, b, key)
    pd.testing.assert_frame_equal(pd.read_parquet(a / "timeseries.parquet"), pd.read_parquet(b / "timeseries.parquet"),
                                  check_exact=True)
