"""Output folders: a run writes only into an empty folder or over an earlier run's own files.

Each folder torquelab writes a run or a comparison into gets a manifest,
``.torquelab-files.json``: the names of the entries that run wrote (plain
names; a run's subfolder in a comparison is listed and has its own). Running
again into a folder that is not empty is refused unless ``--overwrite`` is
given; then exactly the entries the earlier run listed are removed (never a
file it did not write: a forged or foreign manifest can name nothing outside
the folder, and a folder without one is refused, nothing deleted), so no
stale file (an old ``animation.gif``, a CSV) is left beside the new run's.
Reading a manifest never executes anything: it is JSON of at most 1 MB.
"""

from __future__ import annotations

import json
import os

from ._io import TEMP_PREFIX, atomic_write
from ._validation import check_plain_name

__all__ = ["MANIFEST", "claim", "record", "clear"]

MANIFEST = ".torquelab-files.json"
_MAX_MANIFEST = 2**20  # bytes: a run writes tens of names


def _entries(folder: str) -> set[str]:
    return {e for e in os.listdir(folder) if not e.startswith(TEMP_PREFIX)}


def read(folder: str) -> list[str] | None:
    """The entries the manifest of ``folder`` lists, or None when there is none.

    Raises
    ------
    ValueError
        For a manifest that is not a torquelab one (too large, not JSON, an
        entry that is not a plain name).
    """
    path = os.path.join(folder, MANIFEST)
    if not os.path.isfile(path):
        return None
    if os.path.getsize(path) > _MAX_MANIFEST:
        raise ValueError(f"{path}: not a torquelab manifest (over {_MAX_MANIFEST} bytes); nothing was deleted")
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
        entries = data["entries"]
        if not isinstance(entries, list):
            raise TypeError
        return [check_plain_name(e, "entry") for e in entries]
    except (ValueError, TypeError, KeyError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a torquelab manifest ({' '.join(str(exc).split())[:120]}); "
                         "nothing was deleted") from None


def record(folder: str, entries) -> None:
    """Write the manifest of ``folder``: ``entries`` (names inside it) and what an earlier manifest there listed
    that still exists (a run rewritten in place keeps owning its older files)."""
    names = {check_plain_name(e, "entry") for e in entries}
    try:
        names |= {e for e in (read(folder) or []) if os.path.lexists(os.path.join(folder, e))}
    except ValueError:
        pass
    names.discard(MANIFEST)
    blob = json.dumps({"format": 1, "entries": sorted(names)}, indent=1).encode()
    atomic_write(os.path.join(folder, MANIFEST), lambda fh: fh.write(blob))


def clear(folder: str) -> list[str]:
    """Remove what the manifest of ``folder`` lists (a listed subfolder by its own manifest, then itself when
    empty) and the manifest; return the names removed.

    Raises
    ------
    ValueError
        When ``folder`` has no manifest (nothing is deleted).
    """
    listed = read(folder)
    if listed is None:
        raise ValueError(f"{folder!r} has no {MANIFEST}: not a folder torquelab wrote a run into; nothing was deleted")
    removed = []
    for name in listed:
        path = os.path.join(folder, name)
        if os.path.islink(path) or os.path.isfile(path):
            os.remove(path)
            removed.append(name)
        elif os.path.isdir(path):
            if read(path) is not None:
                clear(path)
            if not os.listdir(path):
                os.rmdir(path)
                removed.append(name)
    os.remove(os.path.join(folder, MANIFEST))
    return removed


def claim(folder: str, overwrite: bool, option: str = "--output") -> set[str]:
    """Check that a run may write into the existing folder ``folder``: empty, or (``overwrite``) an earlier run's,
    whose files are then removed. Returns the entries left in it (not this run's).

    Raises
    ------
    ValueError
        Naming ``option``: a non-empty folder without ``overwrite``, or one that no torquelab run wrote.
    """
    entries = _entries(folder)
    if not entries:
        return entries
    if not overwrite:
        shown = ", ".join(repr(e) for e in sorted(entries)[:3]) + (", ..." if len(entries) > 3 else "")
        raise ValueError(f"{option}: {folder!r} is not empty ({len(entries)} entries: {shown}); a new run's files "
                         "would mix with what is there: choose a new folder, or pass --overwrite to replace an "
                         "earlier run's files")
    try:
        clear(folder)
    except ValueError as exc:
        raise ValueError(f"{option}: {exc}; choose a new folder") from None
    return _entries(folder)

