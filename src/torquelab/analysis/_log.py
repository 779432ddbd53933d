"""A recorded run from a file: a CSV or Parquet log of t, q, qd, u (and optionally qdd).

The header convention (one row per sample, time-major):

    t, q_<j>, qd_<j>, u_<j> [, qdd_<j>]   for each joint j

with ``<j>`` either the robot's joint name (``q_joint1``, the order of the
columns is then free) or the joint's 1-based index (``q_1`` ... ``q_n``, in the
robot's joint order). Units: s, rad, rad/s, N m (rad/s^2). Other columns are
ignored. Every value must be a finite number and t strictly increasing.
"""

from __future__ import annotations

import io
import os

import numpy as np

from .._io import read_regular

__all__ = ["MAX_LOG_BYTES", "load_log"]

#: The largest log file read [bytes]: 256 MiB (about 10^6 samples of a 6-joint arm in CSV; the stacked
#: regressor of so many samples takes ~2.5 GB in identify: decimate long logs).
MAX_LOG_BYTES = 256 * 2**20

_KINDS = ("q", "qd", "u", "qdd")
_FORMATS = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}


def _frame(path: str):
    import pandas as pd

    suffix = os.path.splitext(path)[1].lower()
    if suffix not in _FORMATS:
        raise ValueError(f"{path}: expected a log file ending in .csv, .parquet or .pq, got {suffix or 'no suffix'!r}")
    raw = read_regular(path, MAX_LOG_BYTES, "log file")
    try:
        if _FORMATS[suffix] == "csv":
            return pd.read_csv(io.BytesIO(raw), skipinitialspace=True)
        return pd.read_parquet(io.BytesIO(raw))
    except Exception as exc:  # pandas and pyarrow raise many kinds for a malformed file
        raise ValueError(f"{path}: not a readable {_FORMATS[suffix]} file ({type(exc).__name__}: {exc})") from None


def _joint_labels(columns, joint_names) -> list[str]:
    """The column suffixes that name the joints, in the robot's order (checked)."""
    n = len(joint_names)
    by_name = all(f"q_{j}" in columns for j in joint_names)
    labels = list(joint_names) if by_name else [str(k + 1) for k in range(n)]
    if not by_name and not all(f"q_{s}" in columns for s in labels):
        raise ValueError(f"expected columns q_<joint> for the joints {', '.join(joint_names)} (or q_1 .. q_{n}), "
                         f"got columns {', '.join(map(str, columns))}")
    # a joint of the log is a suffix with all three of q_, qd_ and u_ (q_des_<j> has no u_des_<j>)
    logged = [c[2:] for c in columns if c.startswith("q_") and f"qd_{c[2:]}" in columns and f"u_{c[2:]}" in columns]
    extra = [j for j in logged if j not in labels]
    if extra:
        raise ValueError(f"the log has {len(logged)} joints ({', '.join(logged)}), the robot {n} "
                         f"({', '.join(joint_names)}): expected a log of this robot")
    return labels


def load_log(path, *, joint_names) -> dict:
    """Read a recorded run (CSV or Parquet) into the arrays :func:`identify` takes.

    Parameters
    ----------
    path : str or path-like
        A ``.csv``, ``.parquet`` or ``.pq`` file of at most
        :data:`MAX_LOG_BYTES` with the columns of the module docstring:
        ``t`` [s], and per joint ``q_<j>`` [rad], ``qd_<j>`` [rad/s],
        ``u_<j>`` [N m], optionally ``qdd_<j>`` [rad/s^2], ``<j>`` the joint's
        name or its 1-based index.
    joint_names : sequence of str
        The robot's joints (``robot.joint_names``), in its order.

    Returns
    -------
    dict
        ``"t"`` (T,), ``"q"``, ``"qd"``, ``"u"`` (T, n) and ``"qdd"`` (T, n)
        when the file has it, float64.

    Raises
    ------
    ValueError
        Naming the file and the column (and row) for an unknown suffix, a
        file that is too large or not readable, a missing column, a value
        that is not a finite number, or times that do not increase.
    OSError
        When the file cannot be opened (missing, a folder, a pipe).
    """
    path = os.fspath(path)
    joint_names = tuple(str(j) for j in joint_names)
    frame = _frame(path)
    if "t" not in [str(c) for c in frame.columns] and frame.index.name == "t":
        frame = frame.reset_index()  # torquelab's own timeseries.parquet keeps t as its index
    columns = [str(c) for c in frame.columns]
    if "t" not in columns:
        raise ValueError(f"{path}: expected a column 't' (time [s]), got columns {', '.join(columns)}")
    try:
        labels = _joint_labels(columns, joint_names)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    frame.columns = columns
    out = {}
    for kind in ("t", *_KINDS):
        names = ["t"] if kind == "t" else [f"{kind}_{s}" for s in labels]
        missing = [c for c in names if c not in columns]
        if kind == "qdd" and len(missing) == len(names):
            continue
        if missing:
            raise ValueError(f"{path}: missing column(s) {', '.join(missing)}")
        block = np.empty((len(frame), len(names)))
        for i, c in enumerate(names):
            values = frame[c].to_numpy()
            if values.dtype.kind not in "iuf":
                raise ValueError(f"{path}: column {c!r}: expected numbers, got {values.dtype} values "
                                 f"(first {values[:1].tolist()})")
            bad = ~np.isfinite(values.astype(float))
            if bad.any():
                row = int(np.argmax(bad))
                raise ValueError(f"{path}: column {c!r}, row {row}: expected a finite number, got {values[row]}")
            block[:, i] = values
        out[kind] = block[:, 0] if kind == "t" else block
    t = out["t"]
    if t.size < 3:
        raise ValueError(f"{path}: expected at least 3 samples, got {t.size}")
    steps = np.diff(t)
    if not np.all(steps > 0):
        row = int(np.argmax(~(steps > 0))) + 1
        raise ValueError(f"{path}: column 't': expected strictly increasing times, got t[{row}] = {t[row]} after "
                         f"t[{row - 1}] = {t[row - 1]}")
    return out
