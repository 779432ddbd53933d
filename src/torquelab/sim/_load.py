"""Reading a saved Result without trusting the file.

An ``.npz`` is a zip of ``.npy`` members. Before any array is read, the JSON
header's types are checked, and each member's own ``.npy`` header (dtype and
shape) is read and compared with the shape the header declares, and with the
member's size in the zip directory: a file cannot make ``load`` allocate more
than it holds, nor hand back arrays of mismatched lengths.
"""

from __future__ import annotations

import json
import os
import zipfile
from typing import Any

import numpy as np

__all__ = ["load_result"]

_MAX_MEMBER = 2**34  # bytes: no member of a result this size is plausible (16 GiB)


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


def _read_member(zf: zipfile.ZipFile, name: str, shape: tuple[int, ...], dtype=np.float64) -> np.ndarray:
    try:
        info = zf.getinfo(name + ".npy")
    except KeyError:
        raise _Bad(f"missing array {name!r}") from None
    expected = int(np.prod(shape)) * np.dtype(dtype).itemsize
    if info.file_size > _MAX_MEMBER or info.file_size < expected:
        raise _Bad(f"array {name!r} holds {info.file_size} bytes, expected {expected} and a header")
    with zf.open(info) as fh:
        got_shape, fortran, got_dtype = _npy_header(fh, f"array {name!r}")
        if got_dtype != np.dtype(dtype) or tuple(got_shape) != tuple(shape) or got_dtype.hasobject:
            raise _Bad(f"array {name!r} is {got_dtype} {tuple(got_shape)}, expected {np.dtype(dtype)} {tuple(shape)}")
        raw = fh.read(expected + 1)
    if len(raw) != expected:
        raise _Bad(f"array {name!r} is truncated or too long")
    arr = np.frombuffer(raw, dtype=dtype).copy()
    return arr.reshape(shape, order="F" if fortran else "C")


def load_result(cls, path: Any, fmt: str, arrays: tuple[str, ...], max_header: int):
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"path: expected a file path, got {type(path).__name__}")
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"path: no result file at {path!r}")
    try:
        with zipfile.ZipFile(path) as zf:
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
            data = {name: _read_member(zf, name, shapes.get(name, (K, n))) for name in arrays}
            reference = {f: _read_member(zf, f"ref_{f}", (K, *expected_fields[f])) for f in fields}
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
            task_frame = _expect(header, "task_frame", str, allow_none=True)  # absent before task-space runs
            task = {}
            if task_frame is not None:
                task = {"task_frame": task_frame, "pose": _read_member(zf, "pose", (K, 4, 4)),
                        "sigma_min": _read_member(zf, "sigma_min", (K,))}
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
