"""Small sweep files for the sweep tests (a helper module: not conftest.py, whose name is taken)."""

import os
import pathlib
import subprocess
import sys
import time

import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]
PYTHON = sys.executable
POLL_S = 0.05  # how often a test looks at a running sweep
WAIT_S = 120  # the longest a test waits for a sweep on a loaded 2-core machine

BASE = {
    "name": "tiny",
    "robot": {"name": "planar2"},
    "initial": {"q": [0.0, 0.0]},
    "controller": {"name": "PDGravity", "bandwidth": 10.0},
    "reference": {"kind": "quintic", "q_end": [0.5, 0.3], "duration": 0.2},
    "duration": 0.25,
}


def write_sweep(folder, sweep, **fields) -> pathlib.Path:
    """An experiment file with this sweep block (and top-level fields replaced)."""
    data = {**BASE, **fields, "sweep": sweep}
    path = pathlib.Path(folder) / "sweep.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def start_cli(args, trace, **kw) -> subprocess.Popen:
    """`torquelab sweep ...` as a real process (its own session, so a signal reaches its workers too)."""
    env = {**os.environ, "TORQUELAB_SWEEP_TRACE": str(trace)}
    return subprocess.Popen([PYTHON, "-m", "torquelab.cli.main", "sweep", *map(str, args)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            cwd=ROOT, **kw)


def trace_lines(trace) -> list[tuple[str, str, int]]:
    """(event, run_id, pid) of each complete line of the trace file."""
    path = pathlib.Path(trace)
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        parts = line.split()
        if len(parts) == 3:
            out.append((parts[0], parts[1], int(parts[2])))
    return out


def wait_for(predicate, what: str):
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(POLL_S)
    raise AssertionError(f"timed out waiting for {what}")


def process_state(pid: int) -> str | None:
    """The state letter of a process (R, S, Z...) from /proc, or None when it is gone."""
    try:
        stat = pathlib.Path(f"/proc/{pid}/stat").read_bytes()
    except OSError:
        return None
    return stat[stat.rindex(b")") + 2:].split()[0].decode()


def gone(pid: int) -> bool:
    """True when the process has ended (a zombie has ended: it holds no memory, only its exit status)."""
    return process_state(pid) in (None, "Z")


def children(pid: int) -> list[int]:
    """The pids whose parent is ``pid`` (Linux /proc)."""
    out = []
    for entry in pathlib.Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_bytes()
        except OSError:
            continue
        if int(stat[stat.rindex(b")") + 2:].split()[1]) == pid:
            out.append(int(entry.name))
    return out


def dead_pid() -> int:
    """The pid of a process that has ended (and been reaped): a lock or a temporary of a killed sweep."""
    proc = subprocess.Popen([PYTHON, "-c", "pass"])
    proc.wait()
    return proc.pid
