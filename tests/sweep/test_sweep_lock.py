"""Issue 20, sweeps: one sweep at a time in a folder (``sweep.lock``); a killed sweep's lock is taken over, with the
temporaries it left; a scheduler address that answers with something that is not Dask is one line."""

import json
import os
import signal
import socket
import subprocess
import threading

import pytest

from torquelab.cli.main import main
from torquelab.experiment._build import ExperimentError
from torquelab.experiment._sweep_lock import LOCK_FILE, SweepLock, _start_time

from sweep_helpers import PYTHON, dead_pid, start_cli, trace_lines, wait_for, write_sweep


def _lock(folder, pid, host=None, start="auto"):
    start = _start_time(pid) if start == "auto" else start
    (folder / LOCK_FILE).write_text(json.dumps({"pid": pid, "host": host or socket.gethostname(), "start": start}))


def _temporary(folder, pid):
    """A leftover of atomic_write in ``folder`` by process ``pid``, just written (younger than STALE_AFTER_S)."""
    from torquelab._io import TEMP_PREFIX, _host_tag

    path = folder / f"{TEMP_PREFIX}{_host_tag()}-{pid}-{'0' * 16}.json"
    path.write_text('{"run_id": "half')
    return path


@pytest.fixture
def sleeper():
    proc = subprocess.Popen([PYTHON, "-c", "import time; time.sleep(120)"])
    yield proc
    proc.kill()
    proc.wait()


def test_a_live_holder_refuses_in_one_line_and_a_dead_ones_lock_is_taken_over(tmp_path, sleeper):
    _lock(tmp_path, sleeper.pid)
    with pytest.raises(ExperimentError, match=rf"another sweep \(pid {sleeper.pid}\) is writing into this folder"):
        SweepLock(str(tmp_path)).__enter__()
    assert json.loads((tmp_path / LOCK_FILE).read_text())["pid"] == sleeper.pid  # not touched

    gone = dead_pid()
    _lock(tmp_path, gone, start=None)
    (tmp_path / "runs").mkdir()
    leftovers = [_temporary(tmp_path, gone), _temporary(tmp_path / "runs", gone)]
    other = _temporary(tmp_path / "runs", sleeper.pid)  # a live process's is not ours to remove
    with SweepLock(str(tmp_path)) as lock:
        assert json.loads((tmp_path / LOCK_FILE).read_text())["pid"] == os.getpid()
        assert sorted(lock.taken_over) == sorted(map(str, leftovers))
        assert not any(p.exists() for p in leftovers) and other.exists()
        with pytest.raises(ExperimentError, match="another sweep"):  # and now this process holds it
            SweepLock(str(tmp_path)).__enter__()
    assert not (tmp_path / LOCK_FILE).exists()  # released
    assert [p.name for p in tmp_path.iterdir() if "stale" in p.name] == []


def test_a_reused_pid_an_unreadable_lock_and_another_hosts_lock(tmp_path, sleeper):
    _lock(tmp_path, sleeper.pid, start=(_start_time(sleeper.pid) or 0) + 1)  # that pid, but a later process
    with SweepLock(str(tmp_path)):
        pass
    (tmp_path / LOCK_FILE).write_text("")  # created, not yet written: a sweep starting now
    with pytest.raises(ExperimentError, match="another sweep is starting in this folder"):
        SweepLock(str(tmp_path)).__enter__()
    os.utime(tmp_path / LOCK_FILE, (1.0, 1.0))  # ... and left so for a long time: a leftover
    with SweepLock(str(tmp_path)):
        pass
    _lock(tmp_path, sleeper.pid, host="elsewhere")
    with pytest.raises(ExperimentError, match="a sweep on host elsewhere .pid .* cannot tell"):
        SweepLock(str(tmp_path)).__enter__()


def test_two_sweeps_into_one_folder_the_second_is_refused_with_one_line(tmp_path, capsys):
    path = write_sweep(tmp_path, {"random": {"samples": 12, "seed": 2, "draws": {
        "controller.bandwidth": {"dist": "uniform", "low": 6.0, "high": 12.0}}}}, duration=3.0)
    out, trace = tmp_path / "out", tmp_path / "trace"
    first = start_cli([path, "-o", out, "--workers", "1", "--no-report"], trace)
    try:
        wait_for(lambda: any(e[0] == "start" for e in trace_lines(trace)), "the first sweep's first run")
        assert main(["sweep", str(path), "-o", str(out), "--workers", "1", "--no-report"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1, err
        assert f"another sweep (pid {first.pid}) is writing into this folder" in err
        stdout, stderr = first.communicate(timeout=300)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
            first.communicate()
    assert first.returncode == 0, stderr
    assert len({e[1] for e in trace_lines(trace) if e[0] == "start"}) == 12  # the second ran nothing
    assert not (out / LOCK_FILE).exists()


def test_a_sweep_killed_while_writing_a_record_leaves_no_temporary_after_its_resume(tmp_path, capsys):
    """The cause of the flaky kill-and-resume test: a record's temporary of the killed sweep is younger than
    atomic_write's STALE_AFTER_S, so nothing removed it; the resume that takes over the lock does."""
    path = write_sweep(tmp_path, {"grid": {"controller.bandwidth": [6.0, 9.0]}})
    out = tmp_path / "out"
    (out / "runs").mkdir(parents=True)
    killed = dead_pid()
    _lock(out, killed, start=None)
    leftover = _temporary(out / "runs", killed)
    assert main(["sweep", str(path), "-o", str(out), "--workers", "1", "--no-report"]) == 0
    assert not leftover.exists() and not list(out.rglob(".torquelab-tmp-*"))
    assert not (out / LOCK_FILE).exists()


class _Garbage:
    """A TCP server that answers every connection with an HTTP response: not Dask."""

    def __init__(self):
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.connections = 0
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.connections += 1
            try:
                conn.sendall(b"HTTP/1.1 200 OK\r\nContent-Length: 5\r\n\r\nhello" * 8)
                conn.recv(4096)
            except OSError:
                pass
            conn.close()


def test_a_scheduler_that_is_not_dask_is_one_line_with_exit_status_2(tmp_path, capsys):
    path = write_sweep(tmp_path, {"grid": {"controller.bandwidth": [6.0]}})
    server = _Garbage()
    try:
        code = main(["sweep", str(path), "-o", str(tmp_path / "out"), "--scheduler", f"tcp://127.0.0.1:{server.port}"])
    finally:
        server.sock.close()
    err = capsys.readouterr().err.strip()
    assert code == 2 and server.connections >= 1
    assert len(err.splitlines()) == 1, err
    assert f"--scheduler: 'tcp://127.0.0.1:{server.port}' answered, but not as a Dask scheduler" in err, err
    assert "Traceback" not in err
    closed = socket.create_server(("127.0.0.1", 0))
    port = closed.getsockname()[1]
    closed.close()  # nothing listens there now
    assert main(["sweep", str(path), "-o", str(tmp_path / "out"), "--scheduler", f"tcp://127.0.0.1:{port}"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--scheduler: cannot reach" in err, err
