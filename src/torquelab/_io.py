"""Atomic file writes: a temp file in the target folder, fsync, then rename.

The temp file is ``.torquelab-tmp-<host>-<pid>-<random><suffix>`` beside the
target (``<host>`` is a short hash of the host name, ``<pid>`` the writing
process). A process killed while it writes leaves that file behind; the next
:func:`atomic_write` into the same folder removes such leftovers when they
were written on this host by a process that no longer exists and have not
changed for :data:`STALE_AFTER_S` seconds (a folder is scanned at most once
per STALE_AFTER_S per process). Files of any other name, a running writer's
included, are never touched.
"""

from __future__ import annotations

import errno
import hashlib
import os
import re
import secrets
import socket
import stat
import time
from collections.abc import Callable
from typing import BinaryIO

__all__ = ["atomic_write", "open_regular", "read_regular", "TEMP_PREFIX", "STALE_AFTER_S"]

TEMP_PREFIX = ".torquelab-tmp-"

# How long a leftover temp file of a dead process must have been untouched
# before it is removed: a guard against a pid that looks dead from here but
# belongs to a live writer in another pid namespace sharing the host name
# (a container); a real writer touches its file far more often than this.
STALE_AFTER_S = 60.0

_TEMP_NAME = re.compile(re.escape(TEMP_PREFIX) + r"(?P<host>[0-9a-f]{8})-(?P<pid>[0-9]+)-[0-9a-f]{16}")


def open_regular(path: str | os.PathLike, what: str) -> tuple[BinaryIO, int]:
    """Open a regular file for reading, never blocking on a pipe or a device; return it and its size.

    A FIFO with no writer would block ``open`` forever, and a device
    (``/dev/zero``) never ends: every file torquelab reads by path
    (experiment files, URDFs, result files, system files) is opened here.
    The file is opened non-blocking and checked with ``fstat`` on the open
    descriptor, so a file swapped for a pipe after a check cannot slip by.

    Parameters
    ----------
    path : str or path-like
        The file.
    what : str
        What it should be, for messages (``"experiment file"``).

    Returns
    -------
    (file object, int)
        The open binary file (the caller closes it) and its size in bytes.

    Raises
    ------
    OSError
        ``FileNotFoundError``, ``IsADirectoryError``, ``PermissionError`` as the
        system gives them, or ``OSError(EINVAL)`` for a pipe, socket or device;
        each names ``path``.
    """
    path = os.fspath(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags)
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise IsADirectoryError(errno.EISDIR, f"expected a {what}, got a folder", path)
        if not stat.S_ISREG(info.st_mode):
            raise OSError(errno.EINVAL, f"expected a {what} (a regular file), got a pipe, socket or device", path)
        fh = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    return fh, info.st_size


def read_regular(path: str | os.PathLike, max_bytes: int, what: str) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``, refused before reading when larger.

    The size is checked twice: from ``fstat`` before anything is read, and by
    reading at most ``max_bytes + 1`` bytes (a file that grows meanwhile is
    refused too, never read whole).

    Parameters
    ----------
    path : str or path-like
        The file (see :func:`open_regular`: pipes and devices are refused).
    max_bytes : int
        The largest size accepted.
    what : str
        What it should be, for messages.

    Returns
    -------
    bytes

    Raises
    ------
    OSError
        As :func:`open_regular`.
    ValueError
        ``"<path>: expected a <what> of at most N bytes, got M"``.
    """
    path = os.fspath(path)
    fh, size = open_regular(path, what)
    with fh:
        if size > max_bytes:
            raise ValueError(f"{path}: expected a {what} of at most {max_bytes} bytes, got {size}")
        data = fh.read(max_bytes + 1)
    if len(data) > max_bytes:
        raise ValueError(f"{path}: expected a {what} of at most {max_bytes} bytes, got more (it grew while read)")
    return data


def _host_tag() -> str:
    return hashlib.sha256(socket.gethostname().encode("utf-8", "replace")).hexdigest()[:8]


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)  # signal 0: only asks whether the process exists
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True  # exists under another user, or not a pid we can judge: keep its file
    return True


def remove_stale_temporaries(folder: str) -> list[str]:
    """Remove leftover temp files of :func:`atomic_write` in ``folder``; return their paths.

    Only files named by :func:`atomic_write` on this host, whose process no
    longer exists and which are older than :data:`STALE_AFTER_S`, are removed;
    errors (a file gone meanwhile, no permission) are ignored.
    """
    removed = []
    host = _host_tag()
    now = time.time()
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        if not entry.name.startswith(TEMP_PREFIX):
            continue
        m = _TEMP_NAME.match(entry.name)
        if m is None or m["host"] != host or _alive(int(m["pid"])):
            continue
        try:
            info = entry.stat(follow_symlinks=False)
            if not stat.S_ISREG(info.st_mode) or now - info.st_mtime < STALE_AFTER_S:
                continue
            os.unlink(entry.path)
        except OSError:
            continue
        removed.append(entry.path)
    return removed


_SCANNED: dict[str, float] = {}  # folder -> monotonic time of this process's last scan for leftovers


def _scan_now_and_then(folder: str) -> None:
    """:func:`remove_stale_temporaries` at most once per :data:`STALE_AFTER_S` per folder and process.

    A leftover becomes removable only STALE_AFTER_S after its writer died, so a
    scan more often than that finds next to nothing, while its cost grows with
    the folder (a sweep's runs/ of 10^5 records: 27 ms a write).
    """
    key = os.path.abspath(folder)
    now = time.monotonic()
    last = _SCANNED.get(key)
    if last is not None and now - last < STALE_AFTER_S:
        return
    if len(_SCANNED) > 1024:
        _SCANNED.clear()
    _SCANNED[key] = now
    remove_stale_temporaries(folder)


def _target_error(exc: OSError, path: str, folder: str) -> OSError:
    """The same kind of error, naming the target instead of the temp file."""
    if isinstance(exc, FileNotFoundError) and not os.path.isdir(folder):
        return FileNotFoundError(errno.ENOENT, f"cannot write the file: its folder {folder!r} does not exist", path)
    err = exc.errno if exc.errno is not None else errno.EIO
    return type(exc)(err, exc.strerror or str(exc), path)


def atomic_write(path: str | os.PathLike, write: Callable[[BinaryIO], None]) -> str:
    """Call ``write(fh)`` on a temp file beside ``path``, then rename it onto ``path``.

    A reader never sees a half-written file, and a failure leaves any
    previous file at ``path`` untouched. A new file gets the mode a plain
    ``open(path, "wb")`` would give it (``0o666`` less the umask, applied by
    the kernel: the process umask is never changed); a file that is replaced
    keeps its permission bits. The temp file and the clean-up of leftovers
    of killed writers are described in the module docstring.

    Parameters
    ----------
    path : str or path-like
        Target file.
    write : callable
        ``write(fh)`` writes the content to the binary file object ``fh``.

    Returns
    -------
    str
        The path written.

    Raises
    ------
    OSError
        Of the kind the system gave (``FileNotFoundError`` for a missing
        folder, ``PermissionError``, ``IsADirectoryError``...), naming
        ``path``, never the temp file.
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    suffix = os.path.splitext(path)[1]
    try:
        info = os.stat(path)
    except FileNotFoundError:
        mode = None  # a new file: 0o666 less the umask, as open() does
    except OSError as exc:
        raise _target_error(exc, path, folder) from None
    else:
        if stat.S_ISDIR(info.st_mode):
            raise IsADirectoryError(errno.EISDIR, "cannot write a file over a folder", path)
        if not stat.S_ISREG(info.st_mode):  # a device or a pipe: renaming over it would replace it
            raise OSError(errno.EINVAL, "not a regular file, so it cannot be replaced atomically", path)
        mode = stat.S_IMODE(info.st_mode)
    _scan_now_and_then(folder)
    tmp = os.path.join(folder, f"{TEMP_PREFIX}{_host_tag()}-{os.getpid()}-{secrets.token_hex(8)}{suffix}")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
    except OSError as exc:
        raise _target_error(exc, path, folder) from None
    try:
        if mode is not None:
            os.fchmod(fd, mode)
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError) and exc.filename in (tmp, None) and exc.filename2 in (path, None):
            raise _target_error(exc, path, folder) from None
        raise
    return path
