"""A sweep's output folder: its definition, its run records, and which of them a resume may reuse.

A record ``runs/<run_id>.json`` is reused only when it is a complete record
(every field, of its type, no larger than :data:`MAX_RECORD_BYTES`) of the
run its name says (its ``run_id`` and ``parameters`` are that run's), made
from this sweep's experiment (its ``experiment`` key is that run's: the same
file, the same fields set, measured the same way). Otherwise:

* a record that is not a complete record of its run (empty, half-written,
  ``{}``, another run's record copied over it) is *set aside*: renamed
  ``<run_id>.json.bad`` (the latest bad one of a run is kept) and its run done
  again;
* a complete record of the run made from another experiment means the folder
  holds another sweep's runs (its ``sweep.json`` deleted, the file edited): the
  resume is refused, as for a changed ``sweep.json``, and nothing is touched.

Reading a record never executes anything in it: it is JSON, read with
``O_NOFOLLOW | O_NONBLOCK`` from a regular file only.
"""

from __future__ import annotations

import json
import os
import re
from typing import Any

from .._io import atomic_write
from ._build import ExperimentError
from ._sweep import Run

__all__ = ["SweepFolder", "DEFINITION_FILE", "RUNS_DIR", "MAX_RECORD_BYTES", "BAD_SUFFIX", "record_problem"]

DEFINITION_FILE, RUNS_DIR = "sweep.json", "runs"
BAD_SUFFIX = ".bad"
# A record is ~350 bytes plus its parameters; 1 MiB leaves room for long list values and keeps a planted
# huge file from being read whole into memory.
MAX_RECORD_BYTES = 1 << 20
_RECORD_NAME = re.compile(r"^[0-9a-f]{12}\.json$")
_STATUSES = ("ok", "failed", "error")


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=True)


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def record_problem(record: Any, run: Run, experiment: str, metrics) -> tuple[bool, str] | None:
    """What keeps ``record`` from being ``run``'s record in this sweep, or None when it is.

    Parameters
    ----------
    record : object
        As parsed from the file.
    run : Run
        The run the file is named after.
    experiment : str
        ``run.experiment(key)`` for this sweep.
    metrics : sequence of str
        The metrics this sweep records.

    Returns
    -------
    (bool, str) or None
        ``(True, why)`` when it is a complete record of the run from another experiment (the caller refuses),
        ``(False, why)`` when it is not a complete record of this run (the caller sets it aside).
    """
    problem = _incomplete(record, run, metrics)
    if problem is not None:
        return False, problem
    if record["experiment"] != experiment:
        return True, (f"recorded from another experiment (key {record['experiment']:.16}, this run's "
                      f"{experiment})")
    return None


def _incomplete(record: Any, run: Run, metrics) -> str | None:
    if not isinstance(record, dict):
        return f"expected a JSON object, got {type(record).__name__}"
    fields = {"run_id": str, "experiment": str, "index": int, "parameters": dict, "status": str, "message": str,
              "metrics": dict, "success": bool}
    for name, kind in fields.items():
        if name not in record:
            return f"{name}: missing"
        if not isinstance(record[name], kind) or (kind is int and isinstance(record[name], bool)):
            return f"{name}: expected {kind.__name__}, got {type(record[name]).__name__}"
    if record["run_id"] != run.run_id:
        return f"run_id: expected {run.run_id} (the file's name), got {record['run_id']!r:.20} (another run's record)"
    if record["status"] not in _STATUSES:
        return f"status: expected one of {list(_STATUSES)}, got {record['status']!r:.20}"
    if not _number(record.get("wall_s")):
        return f"wall_s: expected a number, got {type(record.get('wall_s')).__name__}"
    for m in metrics:
        if not _number(record["metrics"].get(m)):
            return f"metrics.{m}: expected a number, got {type(record['metrics'].get(m)).__name__}"
    try:
        same = _canonical(record["parameters"]) == _canonical(run.parameters)
    except (TypeError, ValueError):
        same = False
    if not same:
        return "parameters: not this run's"
    return None


def _read_capped(path: str) -> bytes:
    """At most MAX_RECORD_BYTES + 1 bytes of a regular file (not a link, a pipe, a device or a folder)."""
    import stat

    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0))
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise OSError("not a regular file")
        chunks, size = [], 0
        while size <= MAX_RECORD_BYTES:
            chunk = os.read(fd, MAX_RECORD_BYTES + 1 - size)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        return b"".join(chunks)
    finally:
        os.close(fd)


def _parse(blob: bytes) -> tuple[Any, str | None]:
    if not blob:
        return None, "empty (0 bytes)"
    if len(blob) > MAX_RECORD_BYTES:
        return None, f"larger than {MAX_RECORD_BYTES} bytes"
    try:
        return json.loads(blob.decode("utf-8")), None
    except (UnicodeDecodeError, ValueError) as exc:
        return None, f"not JSON ({' '.join(str(exc).split())}; half-written?)"


class SweepFolder:
    """The output folder of one sweep definition: its records, what is missing.

    Parameters
    ----------
    path : str
        Created if missing.
    digest : str
        The definition hash.
    definition : dict
        The parsed file, written into ``sweep.json`` (by :meth:`claim`).
    """

    def __init__(self, path: str, digest: str, definition: dict[str, Any]):
        self.path = os.fspath(path)
        self.runs_dir = os.path.join(self.path, RUNS_DIR)
        self.digest = digest
        self.definition = definition
        os.makedirs(self.runs_dir, exist_ok=True)

    def check_definition(self) -> bool:
        """True when ``sweep.json`` holds this definition, False when there is none; refused when another."""
        meta = os.path.join(self.path, DEFINITION_FILE)
        if not os.path.exists(meta):
            return False
        try:
            blob = _read_capped(meta)
            old = json.loads(blob.decode("utf-8")).get("hash") if len(blob) <= MAX_RECORD_BYTES else None
        except (OSError, ValueError, AttributeError):
            old = None
        if old != self.digest:
            raise ExperimentError(
                f"{self.path}: holds a different sweep (definition hash {old}, this one {self.digest}); "
                "resuming would mix two sweeps: give a new -o folder, or delete this one")
        return True

    def write_definition(self) -> None:
        """Write ``sweep.json`` (atomically): the definition and its hash."""
        blob = json.dumps({"format": "torquelab.sweep/1", "hash": self.digest, "definition": self.definition},
                          indent=1).encode()
        atomic_write(os.path.join(self.path, DEFINITION_FILE), lambda fh: fh.write(blob))

    def record_path(self, run_id: str) -> str:
        """``runs/<run_id>.json`` in this folder."""
        return os.path.join(self.runs_dir, f"{run_id}.json")

    def recorded(self, runs: list[Run], key: str, metrics) -> tuple[dict[str, dict], list[tuple[Run, str]]]:
        """The records of ``runs`` that a resume reuses, and the bad ones (not yet set aside).

        Parameters
        ----------
        runs : list of Run
        key : str
            The sweep's experiment key.
        metrics : sequence of str

        Returns
        -------
        good : dict
            run_id -> record (its ``index`` is the run's place in this sweep).
        bad : list of (Run, str)
            Each run whose file is not its complete record, and why.

        Raises
        ------
        ExperimentError
            When a record is its run's, from another experiment.
        """
        try:
            names = {n for n in os.listdir(self.runs_dir) if _RECORD_NAME.match(n)}
        except FileNotFoundError:
            names = set()
        good: dict[str, dict] = {}
        bad: list[tuple[Run, str]] = []
        for run in runs:
            name = f"{run.run_id}.json"
            if name not in names:
                continue
            try:
                record, problem = _parse(_read_capped(self.record_path(run.run_id)))
            except FileNotFoundError:
                continue
            except OSError as exc:
                record, problem = None, f"unreadable ({exc.strerror or exc})"
            verdict = (False, problem) if problem is not None else \
                record_problem(record, run, run.experiment(key), metrics)
            if verdict is None:
                good[run.run_id] = {**record, "index": run.index}
            elif verdict[0]:
                raise ExperimentError(f"{self.record_path(run.run_id)}: {verdict[1]}; this folder holds another "
                                      "sweep's runs: give a new -o folder, or delete this one")
            else:
                bad.append((run, verdict[1]))
        return good, bad

    def set_aside(self, run: Run) -> str:
        """Rename the run's record to ``<run_id>.json.bad`` (replacing an older one); returns the new path."""
        target = self.record_path(run.run_id) + BAD_SUFFIX
        os.replace(self.record_path(run.run_id), target)
        return target

    def write(self, record: dict[str, Any]) -> None:
        """Write one run's record (atomically: it is whole, or the file is as it was)."""
        blob = json.dumps(record, allow_nan=True).encode()
        atomic_write(self.record_path(record["run_id"]), lambda fh: fh.write(blob))

    def count(self) -> int:
        """How many record files the folder holds (complete or not)."""
        try:
            return sum(1 for n in os.listdir(self.runs_dir) if _RECORD_NAME.match(n))
        except FileNotFoundError:
            return 0
