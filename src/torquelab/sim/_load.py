"""Reading a saved Result without trusting the file.

An ``.npz`` is a zip of ``.npy`` members. Before any array is read, the JSON
header's types are checked, and each member's own ``.npy`` header (dtype and
shape) is read and compared with the shape the header declares, and with the
member's size in the zip directory: a file cannot make ``load`` allocate more
than it holds, nor hand back arrays of mismatched lengths.

Sizes are checked before any array is allocated: the bytes the header's shapes
declare, summed over every member to be read, may be at most
:data:`MAX_RESULT_BYTES` (4 GiB, the simulator's budget for a run's log, which
bounds what any Result holds) and at most :data:`MAX_EXPANSION` times the
file's own size (``Result.save`` writes uncompressed members, 1x; deflate gains
under 2x on float64 run data, a zip bomb about 1000x). Each member is read into
its preallocated array by a bounded reader that stops at the declared size,
so a zip directory that lies about a member's size gets a "truncated or too
long" error, never a larger allocation. Only regular files are opened (a FIFO
with no writer would block forever).
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from typing import Any

import numpy as np

__all__ = ["load_result", "MAX_RESULT_BYTES", "MAX_EXPANSION"]

#: The most bytes of arrays ``Result.load`` reads from one file: the simulator refuses a run whose log
#: would need more than 4 GiB (``sim._simulate._MAX_LOG_BYTES``), so no Result it made holds more.
MAX_RESULT_BYTES = 4 * 2**30
#: The most the arrays may take, as a multiple of the file's size on disk (see the module docstring).
MAX_EXPANSION = 10
_CHUNK = 1 << 24  # bytes per read of a member: the bounded reader's step (16 MiB)
_NPY_HEADER = 65_536  # bytes: the most a .npy member's own header may add to its data


class _Bad(Exception):
    pass


def _expect(header: dict, key: str, types, allow_none: bool = False):
    value = header.get(key)
    if value is None and allow_none:
        return None
    if isinstance(value, bool) and bool not in (types if isinstance(types, tuple) else (types,)):
        raise _Bad(f"header field {key!r} must be {types}, got {value!r}")
    if not isinstance(value, types):
        raise _Bad(f"header field {key!r} has the wrong type ({type(value).__name__})")
    return value


def _npy_header(fh, what: str):
    """(shape, fortran_order, dtype) from a .npy member's own header, before any data is read."""
    version = np.lib.format.read_magic(fh)
    readers = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}
    if version not in readers:
        raise _Bad(f"{what} has an unknown .npy version {version}")
    return readers[version](fh)


def _nbytes(shape: tuple[int, ...], dtype=np.float64) -> int:
    return math.prod(shape) * np.dtype(dtype).itemsize  # Python ints: no overflow for a crafted shape


def _check_sizes(zf: zipfile.ZipFile, members: dict[str, tuple[int, ...]], file_size: int) -> None:
    """Refuse, before anything is allocated, members whose declared sizes exceed the caps."""
    need = sum(_nbytes(shape) for shape in members.values())
    declared = 0
    for name, shape in members.items():
        try:
            info = zf.getinfo(name + ".npy")
        except KeyError:
            raise _Bad(f"missing array {name!r}") from None
        expected = _nbytes(shape)
        if info.file_size < expected or info.file_size > expected + _NPY_HEADER:
            raise _Bad(f"array {name!r} holds {info.file_size} bytes, expected {expected} and a header")
        declared += info.file_size
    limit = min(MAX_RESULT_BYTES, MAX_EXPANSION * file_size)
    if max(need, declared) > limit:
        raise _Bad(f"its arrays declare {max(need, declared) / 2**20:.4g} MiB, more than "
                   f"min(MAX_RESULT_BYTES = {MAX_RESULT_BYTES / 2**30:g} GiB, MAX_EXPANSION = {MAX_EXPANSION} "
                   f"x the file's {file_size / 2**20:.4g} MiB)")


def _read_member(zf: zipfile.ZipFile, name: str, shape: tuple[int, ...], dtype=np.float64) -> np.ndarray:
    info = zf.getinfo(name + ".npy")  # present and sized: _check_sizes ran first
    expected = _nbytes(shape, dtype)
    with zf.open(info) as fh:
        got_shape, fortran, got_dtype = _npy_header(fh, f"array {name!r}")
        if got_dtype != np.dtype(dtype) or tuple(got_shape) != tuple(shape) or got_dtype.hasobject:
            raise _Bad(f"array {name!r} is {got_dtype} {tuple(got_shape)}, expected {np.dtype(dtype)} {tuple(shape)}")
        arr = np.empty(math.prod(shape), dtype=dtype)
        view = memoryview(arr).cast("B")
        done = 0
        while done < expected:  # bounded: never more than the declared size, whatever the stream holds
            got = fh.readinto(view[done:min(done + _CHUNK, expected)])
            if not got:
                break
            done += got
        if done != expected or fh.read(1):
            raise _Bad(f"array {name!r} is truncated or too long")
    return arr.reshape(shape, order="F" if fortran else "C")


def load_result(cls, path: Any, fmt: str, arrays: tuple[str, ...], max_header: int):
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"path: expected a file path, got {type(path).__name__}")
    from .._io import open_regular

    path = os.fspath(path)
    if not os.path.lexists(path) or os.path.isdir(path):
        raise FileNotFoundError(f"path: no result file at {path!r}")
    try:
        fh_file, file_size = open_regular(path, "result file")
    except OSError as exc:
        raise ValueError(f"path: {path!r} is not a valid torquelab result file ({exc.strerror or exc})") from None
    try:
        with fh_file, zipfile.ZipFile(fh_file) as zf:
            try:
                info = zf.getinfo("header.npy")
            except KeyError:
                raise _Bad("no header (not a torquelab result)") from None
            if info.file_size > max_header:
                raise _Bad(f"header of {info.file_size} bytes is larger than {max_header}")
            with zf.open(info) as fh:
                shape, _, dtype = _npy_header(fh, "header")
                if shape != () or dtype.kind != "U":
                    raise _Bad("header is not a text scalar")
                raw = fh.read(max_header)
            header = json.loads(np.frombuffer(raw, dtype=dtype)[0] if raw else "")
            if not isinstance(header, dict):
                raise _Bad("header is not a JSON object")
            if header.get("format") != fmt:
                raise _Bad(f"expected format {fmt!r}, got {header.get('format')!r:.60}")
            shape = _expect(header, "shape", list)
            if len(shape) != 3 or not all(isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in shape):
                raise _Bad(f"header field 'shape' must be three counts, got {shape!r:.60}")
            K, n, n_z = shape
            if n < 1:
                raise _Bad("header field 'shape' has no joints")
            kind = _expect(header, "reference_kind", str)
            fields = _expect(header, "reference_fields", list)
            from ..trajectory import reference_fields

            try:
                expected_fields = dict(reference_fields(kind, n))
            except ValueError as exc:
                raise _Bad(str(exc)) from None
            if sorted(fields) != sorted(expected_fields):
                raise _Bad(f"reference fields {fields!r:.60} do not match a {kind!r} reference")
            shapes = {"t": (K,), "z": (K, n_z)}
            task_frame = _expect(header, "task_frame", str, allow_none=True)  # absent before task-space runs
            members = {name: shapes.get(name, (K, n)) for name in arrays}
            members.update({f"ref_{f}": (K, *expected_fields[f]) for f in fields})
            if task_frame is not None:
                members.update(pose=(K, 4, 4), sigma_min=(K,))
            flexible = header.get("flexible", False)  # absent before flexible-joint plants
            if not isinstance(flexible, bool):
                raise _Bad(f"header field 'flexible' must be true or false, got {flexible!r:.40}")
            if flexible:
                members.update(q_motor=(K, n), qd_motor=(K, n))
            _check_sizes(zf, members, file_size)
            data = {name: _read_member(zf, name, members[name]) for name in arrays}
            reference = {f: _read_member(zf, f"ref_{f}", members[f"ref_{f}"]) for f in fields}
            joint_names = _expect(header, "joint_names", list)
            limit_kinds = _expect(header, "limit_kinds", list)
            if not all(isinstance(x, str) for x in joint_names + limit_kinds):
                raise _Bad("joint_names and limit_kinds must be lists of str")

            def floats(key, none_is=None):
                value = _expect(header, key, list, allow_none=none_is == "allow")
                if value is None:
                    return None
                if len(value) != n or not all(x is None or isinstance(x, (int, float)) and not isinstance(x, bool)
                                              for x in value):
                    raise _Bad(f"header field {key!r} must hold {n} numbers")
                return np.array([np.inf if x is None else x for x in value], dtype=float)

            names = header.get("state_names", [])  # absent in files written before state names
            if not isinstance(names, list) or not all(isinstance(x, str) for x in names) or len(names) not in (0, n_z):
                raise _Bad(f"header field 'state_names' must be a list of {n_z} str")
            spec = header.get("spec")
            if spec is not None and not isinstance(spec, dict):
                raise _Bad("header field 'spec' must be an object or null")
            path_ran = header.get("path", "general")  # absent in files written before the fast path
            if path_ran not in ("general", "fast"):
                raise _Bad(f"header field 'path' must be 'general' or 'fast', got {path_ran!r:.40}")
            period = _expect(header, "control_period", (int, float), allow_none=True)
            substeps = _expect(header, "substeps", int, allow_none=True)
            task = {}
            if task_frame is not None:
                task = {"task_frame": task_frame, "pose": _read_member(zf, "pose", (K, 4, 4)),
                        "sigma_min": _read_member(zf, "sigma_min", (K,))}
            if flexible:
                task.update(q_motor=_read_member(zf, "q_motor", (K, n)), qd_motor=_read_member(zf, "qd_motor", (K, n)))
            return cls(
                **data, reference=reference,
                success=_expect(header, "success", bool), message=_expect(header, "message", str),
                status=_expect(header, "status", int), mode=_expect(header, "mode", str),
                control_period=period, substeps=substeps, nfev=_expect(header, "nfev", int),
                input=_expect(header, "input", str), reference_kind=kind,
                joint_names=tuple(joint_names), voltage_gain=floats("voltage_gain", "allow"),
                torque_limits=floats("torque_limits"), limit_kinds=tuple(limit_kinds),
                velocity_limits=floats("velocity_limits"), state_names=tuple(names), path=path_ran, spec=spec,
                **task,
            )
    except _Bad as exc:
        raise ValueError(f"path: {path!r} is not a valid torquelab result file ({exc})") from None
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError, IndexError, TypeError,
            UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise ValueError(f"path: {path!r} is not a valid torquelab result file ({type(exc).__name__}: {exc})") from None
