"""A comparison's folder: one experiment under several laws (``torquelab compare``, ``torquelab show``).

The folder holds, each file written atomically::

    experiment.yaml   the comparison resolved: the shared experiment, and
                      ``compare:`` with every law's block as it ran (gains,
                      labels); ``torquelab compare experiment.yaml`` reruns it
    <label>/          one run's folder, as ``torquelab run`` writes it (its
                      own experiment.yaml reruns that run alone)
    summary.json      the table: the worst joint of each metric per law, and
                      each run's folder
    *.png             the overlaid plots
    report.html       one page with the table and the plots

``torquelab show`` on such a folder (it has ``summary.json``) reads each
run's ``result.npz`` back and writes the table, the plots and the page again.
"""

from __future__ import annotations

import json
import os
import re
from typing import Any

from .._io import atomic_write
from ._build import Built, resolved
from ._rerun import copy_law_files

__all__ = ["SUMMARY_FILE", "run_folder", "compared", "copy_sources", "write_comparison", "read_comparison"]

SUMMARY_FILE = "summary.json"


def run_folder(label: str) -> str:
    """The folder name of the run labelled ``label`` inside a comparison's folder: one plain component, never
    '.' or '..', at most 100 characters."""
    name = re.sub(r"[^A-Za-z0-9_.+-]+", "_", label).strip(".") or "run"
    return name[:100]


def compared(builts: list[Built], *, urdf: str | None = None) -> dict[str, Any]:
    """The resolved experiment of a comparison: what reruns every one of its runs.

    Parameters
    ----------
    builts : list of Built
        The runs, in order; each built with its own controller block.
    urdf : str, optional
        Where the URDF now is, relative to the resolved file.

    Returns
    -------
    dict
        Plain data: the first run's resolved experiment, with ``compare:``
        the resolved controller block of every run (so ``controller`` is the
        first of them).
    """
    data = resolved(builts[0], urdf=urdf)
    data["compare"] = [resolved(b, urdf=urdf)["controller"] for b in builts]
    return data


def copy_sources(folder: str, builts: list[Built]) -> str | None:
    """Copy what the comparison's resolved experiment names beside itself: the URDF, the user's law files.

    Parameters
    ----------
    folder : str
        The comparison's folder (existing).
    builts : list of Built
        Its runs.

    Returns
    -------
    str or None
        The URDF's name in ``folder`` (``robot.urdf``), or None for a built-in robot.
    """
    for b in builts:
        copy_law_files(b, folder)
    built = builts[0]
    if built.experiment.robot.urdf is None:
        return None
    with open(os.path.join(built.source_dir, built.experiment.robot.urdf), "rb") as fh:
        data = fh.read()
    atomic_write(os.path.join(folder, "robot.urdf"), lambda fh: fh.write(data))
    return "robot.urdf"


def write_comparison(folder: str, name: str, description: str, results: dict[str, Any], folders: dict[str, str],
                     failures: dict[str, str], *, experiment_yaml: str, plots: bool = True) -> list[dict[str, Any]]:
    """Write a comparison's summary, overlaid plots and report into ``folder``.

    Parameters
    ----------
    folder : str
        The comparison's folder (existing).
    name, description : str
        The experiment's.
    results : dict
        Label to Result, in the table's order.
    folders : dict
        Label to the run's folder, relative to ``folder``.
    failures : dict
        Label to failure text, for the runs that failed.
    experiment_yaml : str
        The comparison's resolved experiment, shown in the report.
    plots : bool
        Write the overlaid PNG plots (runs of robots of different sizes get none) and ``view3d.html``: the
        runs' arms in one animation, the first solid, the others translucent.

    Returns
    -------
    list of dict
        The summary rows (:func:`torquelab.experiment._run.summary_row`).
    """
    from ._report import compare_report
    from ._run import figures, summary_row, write_figures

    summary = [summary_row(label, res) for label, res in results.items()]
    sizes = {r.n for r in results.values()}
    images = write_figures(folder, figures(results)) if results and len(sizes) == 1 and plots else []
    view = None
    if plots and results:
        from ._view import write_view

        view = write_view(folder, results, layout="ghost")
    page = compare_report(name, description, summary, failures, images, experiment_yaml, view=view)
    atomic_write(os.path.join(folder, "report.html"), lambda fh: fh.write(page.encode()))
    runs = [{**row, "folder": folders[row["controller"]]} for row in summary]
    blob = json.dumps({"name": name, "runs": runs, "failures": failures}, indent=1).encode()
    atomic_write(os.path.join(folder, SUMMARY_FILE), lambda fh: fh.write(blob))
    return summary


def read_comparison(folder: str) -> dict[str, Any]:
    """What a comparison's folder holds: its name, and each run's folder and label.

    Parameters
    ----------
    folder : str
        A folder written by ``torquelab compare`` (it has ``summary.json``).

    Returns
    -------
    dict
        ``{"name": str, "runs": [(label, run folder path), ...]}``.

    Raises
    ------
    ValueError
        When ``summary.json`` is not a comparison's summary, naming the file.
    """
    path = os.path.join(folder, SUMMARY_FILE)
    with open(path, encoding="utf-8") as fh:
        try:
            data = json.load(fh)
        except ValueError as exc:
            raise ValueError(f"{path}: not a comparison's summary (not JSON: {exc})") from None
    runs = data.get("runs") if isinstance(data, dict) else None
    if not isinstance(runs, list) or not runs or not all(isinstance(r, dict) and isinstance(r.get("controller"), str)
                                                        for r in runs):
        raise ValueError(f"{path}: not a comparison's summary (expected a list 'runs' of rows with a 'controller')")
    out = []
    for r in runs:
        sub = r.get("folder", run_folder(r["controller"]))  # folders written before 'folder' was recorded
        if not isinstance(sub, str) or os.path.isabs(sub) or ".." in sub.replace("\\", "/").split("/"):
            raise ValueError(f"{path}: runs: expected a run folder inside {folder!r}, got {sub!r:.60}")
        out.append((r["controller"], os.path.join(folder, sub)))
    name = data.get("name")
    return {"name": name if isinstance(name, str) else os.path.basename(os.path.abspath(folder)), "runs": out}
