"""Atomic writes (torquelab._io, behind Result.save and save_figure): modes, umask, errors, leftovers.

Issue 8, section 6: saving over a 0600 file left a 0644 file; the write read
the umask with ``os.umask(0)`` (a race: 10 of 20,000 files created meanwhile
by other threads got mode 0666); a kill during a save left a large temp file;
a missing folder was reported under the temp file's name.
"""

import os
import stat
import subprocess
import sys
import threading
import time

import pytest

from torquelab import _io
from torquelab._io import STALE_AFTER_S, TEMP_PREFIX, atomic_write

# A umask no default shell uses, so that a file that ignored it shows.
MASK = 0o027


def write_bytes(data=b"new"):
    return lambda fh: fh.write(data)


def mode(path):
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.fixture
def umask():
    """Set MASK for the test, then forbid any change of the process umask (os.umask raises)."""
    old = os.umask(MASK)
    mp = pytest.MonkeyPatch()

    def forbidden(*args):
        raise AssertionError("os.umask called: it changes the umask of every thread")

    mp.setattr(os, "umask", forbidden)
    try:
        yield MASK
    finally:
        mp.undo()
        os.umask(old)


def test_a_new_file_gets_the_mode_open_gives_and_the_umask_is_never_touched(tmp_path, umask):
    atomic_write(tmp_path / "new.bin", write_bytes())
    with open(tmp_path / "plain.bin", "wb") as fh:
        fh.write(b"new")
    assert mode(tmp_path / "new.bin") == mode(tmp_path / "plain.bin") == 0o666 & ~umask
    assert (tmp_path / "new.bin").read_bytes() == b"new"


@pytest.mark.parametrize("kept", [0o600, 0o640, 0o444, 0o755])
def test_replacing_a_file_keeps_its_mode(tmp_path, umask, kept):
    target = tmp_path / "run.npz"
    target.write_bytes(b"old")
    os.chmod(target, kept)
    atomic_write(target, write_bytes())
    assert mode(target) == kept
    assert target.read_bytes() == b"new"
    assert os.listdir(tmp_path) == ["run.npz"]


def test_save_figure_keeps_a_private_file_private(tmp_path, umask):
    from matplotlib.figure import Figure

    from torquelab.plot import save_figure

    target = tmp_path / "plot.png"
    target.write_bytes(b"old")
    os.chmod(target, 0o600)
    save_figure(Figure(figsize=(1, 1)), target)
    assert mode(target) == 0o600
    assert target.read_bytes()[:4] == b"\x89PNG"


def test_concurrent_writers_and_plain_opens_all_get_the_umask_mode(tmp_path, umask):
    # Threads saving atomically beside threads creating files with open():
    # with the umask set to 0 for a moment, some open()s gave 0666.
    per_thread, threads = 150, 8
    errors = []

    def work(k):
        try:
            for i in range(per_thread):
                if k % 2:
                    atomic_write(tmp_path / f"atomic-{k}-{i}.bin", write_bytes())
                else:
                    with open(tmp_path / f"plain-{k}-{i}.bin", "wb") as fh:
                        fh.write(b"new")
        except BaseException as exc:  # reported by the main thread
            errors.append(exc)

    pool = [threading.Thread(target=work, args=(k,)) for k in range(threads)]
    for t in pool:
        t.start()
    for t in pool:
        t.join()
    assert not errors, errors
    modes = {p.name: mode(p) for p in tmp_path.iterdir()}
    assert len(modes) == per_thread * threads  # no temp file left behind
    wrong = {name: oct(m) for name, m in modes.items() if m != 0o666 & ~umask}
    assert not wrong


def test_a_missing_folder_names_the_target(tmp_path):
    target = tmp_path / "no" / "such" / "run.npz"
    with pytest.raises(FileNotFoundError) as info:
        atomic_write(target, write_bytes())
    text = str(info.value)
    assert str(target) in text and str(tmp_path / "no" / "such") in text and "does not exist" in text
    assert TEMP_PREFIX not in text and ".tmp" not in text
    assert info.value.filename == str(target)


def test_a_parent_that_is_a_file_or_a_folder_target_names_the_target(tmp_path):
    (tmp_path / "file").write_bytes(b"x")
    target = tmp_path / "file" / "run.npz"
    with pytest.raises(NotADirectoryError) as info:
        atomic_write(target, write_bytes())
    assert info.value.filename == str(target) and TEMP_PREFIX not in str(info.value)
    (tmp_path / "folder").mkdir()
    with pytest.raises(IsADirectoryError) as info:
        atomic_write(tmp_path / "folder", write_bytes())
    assert info.value.filename == str(tmp_path / "folder")
    assert sorted(os.listdir(tmp_path)) == ["file", "folder"]


def test_a_pipe_or_device_is_never_replaced(tmp_path):
    # Renaming over /dev/null as root replaced it with a regular file. A FIFO
    # stands in for it here, so that a regression breaks nothing outside tmp_path.
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    before = os.stat(fifo)
    with pytest.raises(OSError, match=r"not a regular file") as info:
        atomic_write(fifo, write_bytes())
    assert info.value.filename == str(fifo)
    after = os.stat(fifo)
    assert stat.S_ISFIFO(after.st_mode) and after.st_ino == before.st_ino
    assert os.listdir(tmp_path) == ["pipe"]


def test_a_failing_write_keeps_the_old_file_and_leaves_no_temp(tmp_path):
    target = tmp_path / "run.npz"
    target.write_bytes(b"old")

    def fail(fh):
        fh.write(b"partial")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError, match="disk on fire"):
        atomic_write(target, fail)
    assert target.read_bytes() == b"old"
    assert os.listdir(tmp_path) == ["run.npz"]


def dead_pid():
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def leftover(folder, pid, *, host=None, age=10 * STALE_AFTER_S, suffix=".npz"):
    host = host or _io._host_tag()
    path = folder / f"{TEMP_PREFIX}{host}-{pid}-{os.urandom(8).hex()}{suffix}"
    path.write_bytes(b"\0" * 4096)
    stamp = time.time() - age
    os.utime(path, (stamp, stamp))
    return path


def test_leftovers_of_killed_writers_are_removed_and_nothing_else(tmp_path):
    dead = dead_pid()
    stale = leftover(tmp_path, dead)
    stale_other_suffix = leftover(tmp_path, dead, suffix=".png")
    fresh = leftover(tmp_path, dead, age=0.0)  # maybe a writer in another pid namespace
    live = leftover(tmp_path, os.getppid())  # the process that runs the tests: alive
    other_host = leftover(tmp_path, dead, host="0123abcd" if _io._host_tag() != "0123abcd" else "fedc4321")
    foreign = tmp_path / ".tmp-abc.npz"  # not our naming (older torquelab, another program)
    foreign.write_bytes(b"x")
    atomic_write(tmp_path / "run.npz", write_bytes())
    left = set(os.listdir(tmp_path))
    assert stale.name not in left and stale_other_suffix.name not in left
    assert {fresh.name, live.name, other_host.name, foreign.name, "run.npz"} == left


def test_a_killed_save_leaves_a_temp_that_the_next_save_removes(tmp_path):
    # A real kill: a child process stops inside write(fh), is SIGKILLed, and
    # its temp file is cleaned by the next save once it is old enough.
    script = (
        "import os, sys, time\n"
        "from torquelab._io import atomic_write\n"
        "def write(fh):\n"
        "    fh.write(b'x' * 1_000_000); fh.flush()\n"
        "    print('writing', flush=True); time.sleep(60)\n"
        "atomic_write(sys.argv[1], write)\n"
    )
    target = tmp_path / "run.npz"
    child = subprocess.Popen([sys.executable, "-c", script, str(target)], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "writing"
        (tmp,) = [p for p in tmp_path.iterdir() if p.name.startswith(TEMP_PREFIX)]
        assert str(child.pid) in tmp.name
    finally:
        child.kill()
        child.wait()
    assert not target.exists() and tmp.stat().st_size == 1_000_000
    stamp = time.time() - 2 * STALE_AFTER_S
    os.utime(tmp, (stamp, stamp))
    atomic_write(target, write_bytes())
    assert os.listdir(tmp_path) == ["run.npz"]


def test_the_source_never_calls_umask():
    import inspect

    assert "umask(" not in inspect.getsource(_io)
