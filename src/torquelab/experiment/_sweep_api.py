"""A sweep from its file to its folder: plan (check every swept path first), run, table, report."""

from __future__ import annotations

import copy
import os
import sys
from dataclasses import dataclass
from typing import Any, Callable

from .._io import atomic_write
from ._build import ExperimentError, apply_override, validate
from ._sweep import SweepBlock, Run, apply_run, definition_hash, expand, experiment_key
from ._sweep_folder import BAD_SUFFIX
from ._sweep_run import Context

__all__ = ["Plan", "plan", "execute", "sweep", "WORST_LISTED", "WORST_VIEWED"]

WORST_LISTED = 10  # runs in the report's worst-runs table (each with its resolved experiment written)
WORST_VIEWED = 3  # of those, the worst simulated again for the report's 3-D view (a sweep keeps no samples)


@dataclass(frozen=True)
class Plan:
    """A checked sweep: its runs and what they share.

    Attributes
    ----------
    name : str
    source : str
    block : SweepBlock
    runs : list of Run
    context : Context
    digest : str
        The definition hash.
    """

    name: str
    source: str
    block: SweepBlock
    runs: list[Run]
    context: Context
    digest: str


def _check_value(data, path: str, value, source: str, where: str) -> None:
    trial = copy.deepcopy(data)
    trial.pop("sweep", None)
    try:
        apply_override(trial, f"{path}={_json(value)}")
        validate(trial, source, folder=os.path.dirname(os.path.abspath(source)))
    except ExperimentError as exc:
        text = str(exc).removeprefix(f"{source}: ").removeprefix("--set ")
        raise ExperimentError(f"{source}: sweep.{where}.{path} = {value!r:.40}: {text}") from None


def _json(value) -> str:
    import json

    return json.dumps(value, allow_nan=False)


def plan(path: str | os.PathLike, overrides=()) -> Plan:
    """Read a sweep file and check every swept path and value against the schema.

    Parameters
    ----------
    path : str or path-like
        An experiment file with a ``sweep:`` block.
    overrides : sequence of str
        ``PATH=VALUE`` (``--set``), applied before the sweep.

    Returns
    -------
    Plan
    """
    from ._build import load

    path = os.fspath(path)
    ex, data = load(path, overrides)
    if ex.sweep is None:
        raise ExperimentError(f"{path}: sweep: missing; `torquelab sweep` needs a sweep block "
                              "(grid, random, metrics: docs/sweeps.md)")
    block = ex.sweep
    for p, values in block.grid.items():
        for v in values:
            _check_value(data, p, v, path, "grid")
    first = None
    if block.random is not None:
        from ._sweep import draws

        first = draws(block.model_copy(update={"random": block.random.model_copy(update={"samples": 1})}))[0]
        for p, spec in block.random.draws.items():
            for v in (spec.values if spec.dist == "choice" else [first[p]]):
                _check_value(data, p, v, path, "random.draws")
    runs = expand(block)
    name = ex.name or os.path.splitext(os.path.basename(path))[0]
    context = Context(data=data, source=path, source_dir=os.path.dirname(os.path.abspath(path)),
                      metrics=tuple(block.metrics), success=dict(block.success),
                      key=experiment_key(data, block.metrics, block.success))
    return Plan(name=name, source=path, block=block, runs=runs, context=context, digest=definition_hash(data))


def _progress(total: int, initial: int, name: str, enabled):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", desc=name, file=sys.stderr, leave=False,
                disable=None if enabled is None else not enabled, dynamic_ncols=True)


def execute(p: Plan, output: str, *, workers: int | None = None, scheduler: Any = None, progress=None,
            report: bool = True, notify: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run what is missing of a planned sweep in ``output``, then write its table (and report).

    The folder is locked while this runs (``sweep.lock``: a second sweep into it is refused). Its records are
    checked first: a record that is not its run's complete record is set aside as ``*.json.bad`` and its run
    done again; a record of another experiment refuses the resume (docs/sweeps.md, Resume).

    Parameters
    ----------
    p : Plan
    output : str
        The sweep's folder (resumed when it holds the same definition).
    workers : int, optional
        Local processes (default: the core count), or the LocalCluster size.
    scheduler : str or distributed.Client, optional
        None: local processes; ``"local"``: a Dask LocalCluster; ``"tcp://host:port"``: a running Dask
        scheduler; or a Client.
    progress : bool, optional
        Show a progress bar on stderr (None: when stderr is a terminal).
    report : bool
        Write report.html (and the worst runs' experiments).
    notify : callable, optional
        ``notify(line)`` for each record set aside (default: ``warnings.warn``).

    Returns
    -------
    dict
        ``frame`` (DataFrame), ``ran`` (runs done now), ``resumed`` (runs found recorded), ``set_aside``
        (list of (path, why) of the bad records renamed), ``files``.

    Raises
    ------
    ExperimentError
        The folder holds another sweep, or another sweep is writing into it.
    """
    from ._sweep_exec import run_dask, run_local, table, write_table
    from ._sweep_folder import SweepFolder
    from ._sweep_lock import SweepLock

    if notify is None:
        import warnings

        def notify(line: str) -> None:
            warnings.warn(line, stacklevel=3)

    workers = workers or os.cpu_count() or 1
    folder = SweepFolder(output, p.digest, p.context.data)
    with SweepLock(output):
        has_definition = folder.check_definition()
        records, bad = folder.recorded(p.runs, p.context.key, p.block.metrics)
        if not has_definition:
            folder.write_definition()
        set_aside = []
        for run, why in bad:
            set_aside.append((folder.set_aside(run), why))
            notify(f"{folder.record_path(run.run_id)}: {why}; set aside as {run.run_id}.json{BAD_SUFFIX}, "
                   "and the run is done again")
        resumed = len(records)
        todo = [r for r in p.runs if r.run_id not in records]
        bar = _progress(len(p.runs), resumed, p.name, progress)
        failures = [0]

        def on_record(record: dict) -> None:
            folder.write(record)
            records[record["run_id"]] = record
            if record["status"] != "ok":
                failures[0] += 1
                bar.set_postfix_str(f"{failures[0]} failed", refresh=False)
            bar.update(1)

        try:
            if todo:
                if scheduler is None:
                    run_local(p.context, todo, min(workers, len(todo)), on_record)
                else:
                    run_dask(p.context, todo, scheduler, workers, on_record)
        finally:
            bar.close()
        missing = [r.run_id for r in p.runs if r.run_id not in records]
        if missing:  # pragma: no cover - every run ends in a record; a bug if not
            raise RuntimeError(f"{len(missing)} runs have no record (first: {missing[0]})")
        frame = table([records[r.run_id] for r in p.runs], p.block.parameters, list(p.block.metrics))
        files = write_table(output, frame)
        if report:
            from ._sweep_report import write_report

            files += write_report(output, p, frame)
    return {"frame": frame, "ran": len(p.runs) - resumed, "resumed": resumed, "set_aside": set_aside,
            "files": files}


def write_experiment(output: str, p: Plan, run: Run) -> str:
    """The resolved experiment of one run, as ``experiments/<run_id>.yaml``; returns its path."""
    import yaml

    from ._build import build, resolved
    from ._rerun import copy_law_files

    data = apply_run(p.context.data, run)
    built = build(validate(data, p.source, folder=p.context.source_dir), source=p.source,
                  source_dir=p.context.source_dir)
    folder = os.path.join(output, "experiments")
    os.makedirs(folder, exist_ok=True)
    copy_law_files(built, folder)  # a law of the user's beside the sweep's file: beside this file too
    urdf = None
    if built.experiment.robot.urdf is not None:
        urdf = os.path.relpath(os.path.join(p.context.source_dir, built.experiment.robot.urdf), folder)
    out = resolved(built, urdf=urdf)
    out["name"] = f"{p.name}-{run.run_id}"
    text = yaml.safe_dump(out, sort_keys=False, allow_unicode=True).encode()
    target = os.path.join(folder, f"{run.run_id}.yaml")
    atomic_write(target, lambda fh: fh.write(text))
    return target


def sweep(experiment: str | os.PathLike, *, output: str | os.PathLike | None = None, workers: int | None = None,
          scheduler: Any = None, overrides=(), progress: bool = False, report: bool = False):
    """Run a sweep file and return its table (one row per run) as a pandas DataFrame.

    Parameters
    ----------
    experiment : str or path-like
        An experiment file with a ``sweep:`` block (docs/sweeps.md).
    output : str or path-like, optional
        The sweep's folder: records, results.parquet/csv (and report.html with
        ``report``). A folder holding the same sweep is resumed: only the missing
        runs run. Default: a temporary folder, removed afterwards.
    workers : int, optional
        Local worker processes (default: the core count); with
        ``scheduler="local"``, the LocalCluster's size.
    scheduler : str or distributed.Client, optional
        None: local processes; ``"local"``: a Dask LocalCluster;
        ``"tcp://host:port"``: an existing Dask scheduler; or a Client.
    overrides : sequence of str
        ``PATH=VALUE`` assignments applied to the file first (as ``--set``).
    progress : bool
        A progress bar on stderr.
    report : bool
        Also write report.html (needs ``output``).

    Returns
    -------
    pandas.DataFrame
        Columns ``run_id``, ``index``, ``status`` ("ok", "failed", "error"),
        ``message``, one per swept field path (and ``sample`` for draws), one
        per metric (units in docs/sweeps.md), ``success``, ``wall_s`` [s].
    """
    import tempfile

    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers: expected an integer >= 1, got {workers!r}")
    if scheduler is not None and not isinstance(scheduler, str) and type(scheduler).__name__ != "Client":
        raise ValueError(f"scheduler: expected None, 'local', 'tcp://host:port' or a distributed.Client, "
                         f"got {type(scheduler).__name__}")
    if isinstance(overrides, str):
        raise ValueError(f"overrides: expected a list of PATH=VALUE strings, got the string {overrides!r}")
    p = plan(experiment, list(overrides))
    if output is None:
        if report:
            raise ValueError("report: True needs an output folder")
        with tempfile.TemporaryDirectory(prefix="torquelab-sweep-") as tmp:
            return execute(p, tmp, workers=workers, scheduler=scheduler, progress=progress, report=False)["frame"]
    return execute(p, os.fspath(output), workers=workers, scheduler=scheduler, progress=progress,
                   report=report)["frame"]

