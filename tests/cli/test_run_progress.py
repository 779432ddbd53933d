"""The progress bar of `torquelab run`, in a real terminal (a pty): percent done, simulated time, time left."""

import os
import pty
import subprocess
import sys

import pytest

TIMEOUT_S = 120


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs a pseudo-terminal")
def test_run_shows_a_progress_bar_with_time_left_in_a_terminal(tmp_path):
    exp = tmp_path / "e.yaml"
    exp.write_text("robot: {name: planar2}\ncontroller: {name: PD}\nreference: {kind: setpoint, q: [0.3, 0.2]}\n"
                   "duration: 6.0\n")
    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "torquelab.cli.main", "run", str(exp), "-o", str(tmp_path / "o"),
                             "--no-plots"], stdin=slave, stdout=subprocess.DEVNULL, stderr=slave,
                            env={**os.environ, "MPLBACKEND": "Agg"})
    os.close(slave)
    out = b""
    try:
        while True:
            try:
                chunk = os.read(master, 4096)
            except OSError:  # the child closed the terminal
                break
            if not chunk:
                break
            out += chunk
        assert proc.wait(timeout=TIMEOUT_S) == 0
    finally:
        os.close(master)
        if proc.poll() is None:
            proc.kill()
    frames = [f for f in out.decode(errors="replace").replace("\n", "\r").split("\r") if "%|" in f]
    assert frames, out[-500:]
    assert any("t = " in f and "/6 s" in f and "<" in f for f in frames), frames[-3:]  # [elapsed<remaining]
