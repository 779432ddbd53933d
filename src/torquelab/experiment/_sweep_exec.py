"""Running a sweep: its folder, resume, local worker processes or a Dask cluster, the results table.

The output folder::

    sweep.json            the definition (the whole file after --set) and its hash
    runs/<run_id>.json    one record per finished run, written atomically when it is
                          complete: a run is recorded once, or not at all
    results.parquet       one row per run (pyarrow), and the same as results.csv
    experiments/*.yaml    the resolved experiment of the worst and the failed runs
    report.html           the summary

    sweep.lock            while a sweep runs: its pid (_sweep_lock)

Resume: a folder that already has ``sweep.json`` is resumed when its hash is
this sweep's (only the runs without a good record are run; _sweep_folder says
which records are reused) and refused otherwise. Only the parent process
writes records; a worker that dies mid-run (killed, out of memory) loses
nothing but that run, which is retried alone; a worker whose parent dies ends
(_sweep_run).
"""

from __future__ import annotations

import collections
import json
import math
import os
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable

from .._io import atomic_write
from ._build import ExperimentError
from ._sweep import Run
from ._sweep_folder import SweepFolder
from ._sweep_run import Context, init_worker, run_one

__all__ = ["SweepFolder", "run_local", "run_dask", "table", "write_table", "MAX_DEATHS", "DASK_CONNECT_S"]

MAX_DEATHS = 2  # a run whose worker dies this many times, alone, is recorded as an error
DASK_CONNECT_S = 10.0  # how long a scheduler address may take to answer as a Dask scheduler
_WINDOW = 2  # runs in flight per worker: enough to keep it busy, few to retry after a crash


def _death_record(run: Run, context: Context, deaths: int) -> dict[str, Any]:
    return {"run_id": run.run_id, "experiment": run.experiment(context.key), "index": run.index,
            "parameters": run.parameters, "status": "error",
            "message": f"its worker process died {deaths} times while running it (killed, or out of memory)",
            "metrics": {k: math.nan for k in context.metrics}, "success": False, "wall_s": math.nan}


def _pool(workers: int) -> ProcessPoolExecutor:
    import multiprocessing

    # spawn: a clean interpreter per worker (no inherited threads or locks), torquelab imported once there;
    # each worker ends when this process dies
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=init_worker, initargs=(os.getpid(),))


def _stop(pool: ProcessPoolExecutor) -> None:
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in list((getattr(pool, "_processes", None) or {}).values()):  # a run in progress is abandoned
        try:
            proc.terminate()
        except (OSError, AttributeError):
            pass


def run_local(context: Context, runs: list[Run], workers: int, on_record: Callable[[dict], None]) -> None:
    """Run on ``workers`` local processes, calling ``on_record`` in this process as each run completes.

    A worker that dies breaks the pool: the runs then in flight are rerun one at
    a time in a fresh one-worker pool (so the run that kills its worker is found
    and the others complete), then the sweep goes on in a new pool.

    Parameters
    ----------
    context : Context
    runs : list of Run
        The runs to do.
    workers : int
        Processes, >= 1.
    on_record : callable
        ``on_record(record)`` for each finished run.
    """
    queue = collections.deque(runs)
    while queue:
        pool = _pool(workers)
        in_flight: dict[Any, Run] = {}
        suspects: list[Run] = []
        broken = False
        try:
            while (queue or in_flight) and not (suspects or broken):
                while queue and len(in_flight) < _WINDOW * workers:
                    run = queue.popleft()
                    try:
                        in_flight[pool.submit(run_one, context, run)] = run
                    except BrokenProcessPool:  # a worker died while idle
                        queue.appendleft(run)
                        broken = True
                        break
                done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
                for future in done:
                    run = in_flight.pop(future)
                    try:
                        record = future.result()
                    except BrokenProcessPool:
                        suspects.append(run)
                        continue
                    on_record(record)
            suspects += in_flight.values()  # the pool is broken: the rest of what was in flight is lost too
        finally:
            _stop(pool)
        if suspects:
            _isolated(context, sorted(suspects, key=lambda r: r.index), on_record)


def _isolated(context: Context, suspects: list[Run], on_record) -> None:
    """Each run alone in a one-worker pool; a run whose worker dies MAX_DEATHS times is recorded as an error."""
    pool = _pool(1)
    try:
        for run in suspects:
            deaths = 0  # alone: a death here is this run's
            while True:
                try:
                    on_record(pool.submit(run_one, context, run).result())
                    break
                except BrokenProcessPool:
                    _stop(pool)
                    pool = _pool(1)
                    deaths += 1
                    if deaths >= MAX_DEATHS:
                        on_record(_death_record(run, context, deaths))
                        break
    finally:
        _stop(pool)


def run_dask(context: Context, runs: list[Run], scheduler: Any, workers: int | None,
             on_record: Callable[[dict], None]) -> None:
    """Run on a Dask distributed cluster, calling ``on_record`` here as each run completes.

    Parameters
    ----------
    context : Context
    runs : list of Run
    scheduler : str or distributed.Client
        ``"tcp://host:port"`` of a running scheduler, ``"local"`` (a LocalCluster
        of ``workers`` processes, one thread each), or a Client to use as it is.
    workers : int or None
        LocalCluster size (default: the core count).
    on_record : callable
    """
    try:
        from distributed import Client, LocalCluster, as_completed
        from distributed.client import FutureCancelledError
        from distributed.scheduler import KilledWorker
    except ImportError as exc:  # pragma: no cover - a dependency
        raise ExperimentError(f"--scheduler: needs dask.distributed ({exc})") from None
    cluster = None
    own = not isinstance(scheduler, Client)
    if not own:
        client = scheduler
    elif scheduler == "local":
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        client = _connect(Client, scheduler)
    try:
        threads = max(1, sum(client.nthreads().values()))
        shared = client.scatter(context, broadcast=True)
        queue = collections.deque(runs)
        by_key: dict[str, Run] = {}
        pending = as_completed()

        def submit(run: Run) -> None:
            future = client.submit(run_one, shared, run, key=f"torquelab-run-{run.run_id}", pure=False,
                                   retries=MAX_DEATHS - 1)
            by_key[future.key] = run
            pending.add(future)

        for _ in range(min(len(queue), 4 * threads)):
            submit(queue.popleft())
        for future in pending:
            run = by_key.pop(future.key)
            try:
                on_record(future.result())
            except (KilledWorker, FutureCancelledError):
                on_record(_death_record(run, context, MAX_DEATHS))
            future.release()
            if queue:
                submit(queue.popleft())
    finally:
        if own:
            client.close()
        if cluster is not None:
            cluster.close()


def _connect(Client, address: str):
    """A Client of the scheduler at ``address``, or one line saying why not (nothing there, or not Dask)."""

    def why(exc: BaseException) -> str:
        text = " ".join(str(exc).split())
        return f"{type(exc).__name__}: {text:.120}" if text else type(exc).__name__

    try:
        return Client(address, timeout=DASK_CONNECT_S)
    except (OSError, TimeoutError) as exc:
        raise ExperimentError(f"--scheduler: cannot reach {address!r} ({why(exc)})") from None
    except Exception as exc:  # noqa: BLE001 - what a non-Dask answer makes Dask raise (a MemoryError for a
        # garbage frame length of exabytes, a msgpack error, ...): the address is not a Dask scheduler
        raise ExperimentError(f"--scheduler: {address!r} answered, but not as a Dask scheduler ({why(exc)})") \
            from None


def _column(values: list[Any]) -> list[Any]:
    """A parameter column Parquet can hold: one scalar type, else JSON text for every entry."""
    kinds = {type(v) for v in values}
    if kinds <= {bool} or kinds <= {str} or kinds <= {int}:
        return values
    if kinds <= {int, float}:
        return [float(v) for v in values]
    return [json.dumps(v, sort_keys=True) for v in values]


def table(records: list[dict[str, Any]], parameters: list[str], metrics: list[str]):
    """The results as a DataFrame: one row per run, in sweep order.

    Columns: ``run_id``, ``index``, ``status``, ``message``, one per swept
    parameter (its path), one per metric, ``success``, ``wall_s``.

    Parameters
    ----------
    records : list of dict
    parameters : list of str
    metrics : list of str

    Returns
    -------
    pandas.DataFrame
    """
    import pandas as pd

    records = sorted(records, key=lambda r: r["index"])
    cols: dict[str, list[Any]] = {
        "run_id": [r["run_id"] for r in records],
        "index": [int(r["index"]) for r in records],
        "status": [r["status"] for r in records],
        "message": [r["message"] for r in records],
    }
    for p in parameters:
        cols[p] = _column([r["parameters"][p] for r in records])
    for m in metrics:
        cols[m] = [float(r["metrics"][m]) for r in records]
    cols["success"] = [bool(r["success"]) for r in records]
    cols["wall_s"] = [float(r["wall_s"]) for r in records]
    frame = pd.DataFrame(cols)
    for m in metrics:
        frame[m] = frame[m].astype("float64")
    return frame


def write_table(folder: str, frame) -> list[str]:
    """results.parquet and results.csv, each written atomically; returns their names."""
    import io

    buf = io.BytesIO()
    frame.to_parquet(buf, engine="pyarrow", index=False)
    data = buf.getvalue()
    atomic_write(os.path.join(folder, "results.parquet"), lambda fh: fh.write(data))
    csv = frame.to_csv(index=False).encode()
    atomic_write(os.path.join(folder, "results.csv"), lambda fh: fh.write(csv))
    return ["results.parquet", "results.csv"]
