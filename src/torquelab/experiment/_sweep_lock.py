"""One sweep at a time in a folder: ``sweep.lock``, created exclusively, naming the process that holds it.

The lock is a small JSON file ``{"pid", "host", "start"}`` (``start``: the
process's start time in clock ticks since boot on Linux, so a pid reused by
another process is not taken for the holder; null elsewhere), created with
``O_CREAT | O_EXCL``: of two sweeps started at once, one creates it and the
other is refused. The holder removes it when it ends, however it ends short of
being killed; a lock left by a killed sweep (its host is this one and its
process is gone) is taken over by the next sweep, which also removes the
atomic-write temporaries that process left in the folder. A lock of another
host cannot be judged from here and is never taken over: the message says
which host and pid hold it.

Loading the lock reads at most :data:`MAX_LOCK_BYTES` of JSON; nothing in it
is executed.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import socket
import time

from .._io import TEMP_PREFIX
from ._build import ExperimentError

__all__ = ["SweepLock", "LOCK_FILE", "MAX_LOCK_BYTES", "UNWRITTEN_GRACE_S"]

LOCK_FILE = "sweep.lock"
MAX_LOCK_BYTES = 4096  # a lock is ~80 bytes; more is not ours
# A lock that is empty or unreadable may be one whose holder has created it and not yet written it (a
# few microseconds); one that stays so this long is a leftover and is taken over.
UNWRITTEN_GRACE_S = 10.0
_TAKEOVER_TRIES = 5  # each try loses only to another sweep that took the lock meanwhile


def _start_time(pid: int) -> int | None:
    """Clock ticks from boot to the start of ``pid`` (Linux ``/proc``), or None where unknown."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            stat = fh.read()
    except OSError:
        return None
    try:  # the command name (field 2) may hold spaces and parentheses: count from the last ")"
        return int(stat[stat.rindex(b")") + 2:].split()[19])
    except (ValueError, IndexError):
        return None


def _alive(pid: int, start: int | None) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)  # signal 0: only asks whether the process exists
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # exists, under another user
    except (OverflowError, ValueError):
        return False
    now = _start_time(pid)
    return start is None or now is None or now == start


def _read(path: str) -> bytes | None:
    """The lock's bytes (at most MAX_LOCK_BYTES + 1), or None when it is gone."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        return None
    except OSError:
        return b""  # a link or something we cannot open: judged as unreadable
    try:
        return os.read(fd, MAX_LOCK_BYTES + 1)
    except OSError:
        return b""
    finally:
        os.close(fd)


def _holder(blob: bytes) -> dict | None:
    """The lock's content when it is a well-formed lock, else None."""
    if len(blob) > MAX_LOCK_BYTES:
        return None
    try:
        data = json.loads(blob.decode("utf-8"))
    except (UnicodeDecodeError, ValueError):
        return None
    if not isinstance(data, dict):
        return None
    pid, host, start = data.get("pid"), data.get("host"), data.get("start")
    if type(pid) is not int or not isinstance(host, str) or not (start is None or type(start) is int):
        return None
    return {"pid": pid, "host": host, "start": start}


class SweepLock:
    """Hold ``<folder>/sweep.lock`` while a sweep writes into ``folder`` (a context manager).

    Parameters
    ----------
    folder : str
        The sweep's output folder (it must exist).

    Raises
    ------
    ExperimentError
        On entering, when another live sweep holds the folder (one line: which
        process, on which host, and what to do).
    """

    def __init__(self, folder: str):
        self.folder = os.fspath(folder)
        self.path = os.path.join(self.folder, LOCK_FILE)
        me = {"pid": os.getpid(), "host": socket.gethostname(), "start": _start_time(os.getpid())}
        self._mine = json.dumps(me).encode()
        self.taken_over: list[str] = []  # the temporaries a dead holder left, removed on taking over

    def __enter__(self) -> SweepLock:
        for _ in range(_TAKEOVER_TRIES):
            try:
                fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o644)
            except FileExistsError:
                self._take_over_or_refuse()
                continue
            try:
                os.write(fd, self._mine)
                os.fsync(fd)
            finally:
                os.close(fd)
            return self
        raise ExperimentError(f"{self.path}: other sweeps keep taking this folder's lock; "
                              "run one sweep at a time into it")

    def _take_over_or_refuse(self) -> None:
        blob = _read(self.path)
        if blob is None:
            return  # released meanwhile: try again
        holder = _holder(blob)
        if holder is None:
            try:
                age = time.time() - os.stat(self.path, follow_symlinks=False).st_mtime
            except FileNotFoundError:
                return
            if age < UNWRITTEN_GRACE_S:
                raise ExperimentError(f"{self.path}: another sweep is starting in this folder (its lock is not "
                                      f"written yet); run one sweep at a time into it, or try again in "
                                      f"{UNWRITTEN_GRACE_S:g} s")
        elif holder["host"] != socket.gethostname():
            raise ExperimentError(f"{self.path}: a sweep on host {holder['host']} (pid {holder['pid']}) writes "
                                  "into this folder; this host cannot tell whether it still runs: wait for it, "
                                  "give another -o folder, or delete the lock if that sweep is gone")
        elif _alive(holder["pid"], holder["start"]):
            raise ExperimentError(f"{self.path}: another sweep (pid {holder['pid']}) is writing into this "
                                  "folder; wait for it to end, or give another -o folder")
        # stale: move it aside under a name of our own, and make sure what we moved is what we judged
        aside = f"{self.path}.stale-{os.getpid()}-{secrets.token_hex(4)}"
        try:
            os.rename(self.path, aside)
        except FileNotFoundError:
            return
        moved = _read(aside)
        if moved != blob:  # another sweep took it over between our read and our rename: give it back
            try:
                os.link(aside, self.path)
            except OSError:
                pass
            os.unlink(aside)
            return
        os.unlink(aside)
        if holder is not None:
            self.taken_over += _remove_temporaries(self.folder, holder["pid"])

    def __exit__(self, *exc) -> None:
        if _read(self.path) == self._mine:
            try:
                os.unlink(self.path)
            except FileNotFoundError:
                pass


def _remove_temporaries(folder: str, pid: int) -> list[str]:
    """The atomic-write temporaries of process ``pid`` in the sweep folder and its subfolders, removed.

    Only the sweep's own process writes into its folder, and only while it holds the lock: once the lock of
    a dead ``pid`` is ours, its temporaries are leftovers, whatever their age (``atomic_write`` alone waits a
    minute before it removes another process's, as it cannot know that).
    """
    name = re.compile(re.escape(TEMP_PREFIX) + rf"[0-9a-f]{{8}}-{pid}-[0-9a-f]{{16}}")
    removed = []
    for sub in ("", "runs", "experiments"):
        where = os.path.join(folder, sub)
        try:
            entries = list(os.scandir(where))
        except OSError:
            continue
        for entry in entries:
            if name.match(entry.name) and entry.is_file(follow_symlinks=False):
                try:
                    os.unlink(entry.path)
                except OSError:
                    continue
                removed.append(entry.path)
    return removed
