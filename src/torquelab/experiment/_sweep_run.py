"""One run of a sweep, as a worker process (or a Dask worker) executes it: build, simulate, measure.

Everything here is a module-level function of plain data, so it pickles to
process pools and Dask workers; torquelab is imported once per worker (the
pool's initializer), not per run.

``TORQUELAB_SWEEP_TRACE=FILE`` in the environment makes each run append the
lines ``start <run_id> <pid>`` and ``end <run_id> <pid>`` to FILE (one
``write`` each, opened for appending): which process ran what, for debugging
a sweep and for its tests.

A worker ends when the sweep's process dies, however it dies (SIGKILL
included): on Linux the kernel kills it (``PR_SET_PDEATHSIG``), elsewhere a
thread of the worker polls its parent pid every :data:`PARENT_POLL_S` seconds.
"""

from __future__ import annotations

import math
import os
import signal
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._sweep import Run, apply_run

__all__ = ["Context", "run_one", "measure", "init_worker", "TRACE_ENV", "PARENT_POLL_S"]

TRACE_ENV = "TORQUELAB_SWEEP_TRACE"
PARENT_POLL_S = 1.0  # where the kernel cannot be asked: how late an orphaned worker notices (it sleeps otherwise)
_PR_SET_PDEATHSIG = 1  # linux/prctl.h
_SETTLE_TOL = 0.02  # as `torquelab run`'s metrics table: 2 % of the move


@dataclass(frozen=True)
class Context:
    """What every run of one sweep shares (sent once per task; small plain data).

    Attributes
    ----------
    data : dict
        The parsed experiment file (after ``--set``).
    source, source_dir : str
        The file's name (messages) and folder (relative URDF paths).
    metrics : tuple of str
        Metric names (keys of ``METRICS``).
    success : dict
        Metric -> upper bound for a run to count as a success.
    key : str
        :func:`~torquelab.experiment._sweep.experiment_key` of these: each record carries its run's
        ``Run.experiment(key)``.
    """

    data: dict[str, Any]
    source: str
    source_dir: str
    metrics: tuple[str, ...]
    success: dict[str, float]
    key: str


def _die_with(parent: int) -> None:
    """End this process when ``parent`` (the process that started it) dies, SIGKILL included."""
    import sys

    if sys.platform.startswith("linux"):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        # relative to the thread that started us: the sweep starts its pools from the thread that runs it,
        # which outlives them
        if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0:
            if os.getppid() != parent:  # it died before the call: nobody will signal us
                os._exit(1)
            return
    import threading

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="torquelab-parent-watch", daemon=True).start()


def init_worker(parent: int | None = None) -> None:
    """Pool initializer: die with the sweep's process; import torquelab's simulation once; Ctrl-C is the parent's.

    Parameters
    ----------
    parent : int, optional
        The pid of the process that starts the pool (None: do not watch it).
    """
    if parent is not None:
        _die_with(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from .. import sim  # noqa: F401
    from . import _build  # noqa: F401


def _trace(event: str, run_id: str) -> None:
    path = os.environ.get(TRACE_ENV)
    if not path:
        return
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, f"{event} {run_id} {os.getpid()}\n".encode())
    finally:
        os.close(fd)


def _finite_head(result):
    """The samples before the first non-finite one (a blow-up's last sample is not measured)."""
    from ._run import _head

    finite = np.all(np.isfinite(result.u), axis=1) & np.all(np.isfinite(result.q), axis=1) \
        & np.all(np.isfinite(result.qd), axis=1)
    if finite.all():
        return result
    K = int(np.argmin(finite))
    return _head(result, K) if K > 0 else None


def measure(result, names) -> dict[str, float]:
    """The sweep metrics of one Result (see ``METRICS``); nan where a metric does not apply.

    Parameters
    ----------
    result : Result
        A run with a joint reference.
    names : sequence of str
        Which metrics.

    Returns
    -------
    dict
        Name -> float.
    """
    from ..analysis import tracking_metrics

    out = {name: math.nan for name in names}
    head = _finite_head(result) if result.reference_kind == "joint" and len(result.t) else None
    if head is None or len(head.t) == 0:
        return out
    with np.errstate(invalid="ignore"):
        m = tracking_metrics(head, tolerance=_SETTLE_TOL)
    settle = float(np.max(m.settling_time)) if np.all(np.isfinite(m.settling_time)) else math.nan
    values = {
        "rms_error": float(np.max(m.rms_error)),
        "max_error": float(np.max(m.max_error)),
        "final_error": float(np.max(np.abs(m.final_error))),
        "settling_time": settle,
        "overshoot": float(np.max(m.overshoot)),
        "saturation": float(np.mean(np.any(head.saturated, axis=1))),
        "effort": float(np.sum(m.effort)),
        "energy": float(np.sum(m.abs_work)),
        "peak_torque": float(np.max(m.peak_torque)),
    }
    return {name: values[name] for name in names}


def _success(status: str, metrics: dict[str, float], bounds: dict[str, float]) -> bool:
    if status != "ok":
        return False
    return all(math.isfinite(metrics[k]) and metrics[k] <= b for k, b in bounds.items())


def run_one(context: Context, run: Run) -> dict[str, Any]:
    """Build and simulate one run; its record (never raises for a bad run: the record says why).

    Parameters
    ----------
    context : Context
    run : Run

    Returns
    -------
    dict
        ``run_id``, ``experiment`` (its key), ``index``, ``parameters``,
        ``status`` ("ok": reached its end; "failed": the simulation stopped, e.g. a
        blow-up; "error": the run could not be built or raised), ``message``,
        ``metrics``, ``success``, ``wall_s``.
    """
    from ..sim import simulate
    from ._build import build, validate

    _trace("start", run.run_id)
    start = time.perf_counter()
    names = list(context.metrics)
    measured_names = sorted(set(names) | set(context.success))
    try:
        data = apply_run(context.data, run)
        built = build(validate(data, context.source, folder=context.source_dir), source=context.source,
                      source_dir=context.source_dir)
        result = simulate(built.plant, built.controller, built.reference, **built.options)
        status = "ok" if result.success else "failed"
        message = result.message
        metrics = measure(result, measured_names)
    except Exception as exc:  # a run that cannot be built or that raises is a row, not the end of the sweep
        status, message = "error", " ".join(f"{type(exc).__name__}: {exc}".split())
        metrics = {name: math.nan for name in measured_names}
    record = {"run_id": run.run_id, "experiment": run.experiment(context.key), "index": run.index,
              "parameters": run.parameters, "status": status,
              "message": message, "metrics": {k: metrics[k] for k in names},
              "success": _success(status, metrics, context.success), "wall_s": time.perf_counter() - start}
    _trace("end", run.run_id)
    return record

