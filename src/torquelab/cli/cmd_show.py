"""``torquelab show RESULT_OR_FOLDER``: re-plot and re-report a saved run.

Takes a ``result.npz`` (any file written by ``Result.save``), the folder
``torquelab run`` wrote, or the folder ``torquelab compare`` wrote. With the
folder's ``experiment.yaml`` the report has everything a run's has (the
Lyapunov function included); with a bare Result file, what the Result itself
carries. A comparison's folder (it has ``summary.json``) gets its table, the
overlaid plots and its report again, from each run's ``result.npz``.

A folder whose ``experiment.yaml`` names a law of the user's
(``module:Class``, or an installed package's) imports that module to rebuild
the run, as ``torquelab run`` does: that runs its code. Show only folders
whose code you trust, or give the bare ``result.npz`` (nothing is executed).
"""

from __future__ import annotations

import argparse
import os

HELP = "re-plot and re-report a saved run (a result.npz, or the folder torquelab run or compare wrote)"

EXAMPLES = """examples:
  torquelab show runs/puma560_computed_torque-20260101-120000
  torquelab show runs/planar2_compare-compare-20260101-120000     # the table and the overlaid plots
  torquelab show out/result.npz -o replotted --animate
  torquelab show runs/panda_task_line-20260101-120000 --3d     # the arm in 3-D, in the browser

A folder whose experiment.yaml names a law of your own (module:Class) imports it, which runs its
code, as torquelab run does; a bare result.npz executes nothing."""


def add_arguments(parser) -> None:
    from .cmd_run import add_csv_argument, add_overwrite_argument

    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EXAMPLES
    parser.add_argument("path", metavar="RESULT_OR_FOLDER", help="a Result file, a run's output folder or a "
                        "comparison's")
    parser.add_argument("-o", "--output", metavar="OUTDIR", help="where to write (default: the run's folder)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots (quicker; the report keeps "
                        "its tables)")
    parser.add_argument("--animate", action="store_true", help="also write animation.gif (a single run)")
    parser.add_argument("--3d", action="store_true", dest="view3d", help="write view3d.html (the arm in 3-D, "
                        "animated; a comparison's runs together) and open it in the browser (headless: say where "
                        "it is)")
    add_csv_argument(parser)
    add_overwrite_argument(parser)


def run(args) -> int:
    from ..experiment._compare import SUMMARY_FILE
    from ..experiment._run import RESULT_FILE, metric_columns, write_run
    from .cmd_demo import _output_folder
    from .cmd_run import format_table

    path = args.path
    if os.path.isdir(path):
        folder, file = path, os.path.join(path, RESULT_FILE)
        if not os.path.isfile(file) and os.path.isfile(os.path.join(path, SUMMARY_FILE)):
            return _show_comparison(args, path)
        if not os.path.isfile(file):
            raise ValueError(f"{path}: no {RESULT_FILE} in this folder (nor a comparison's {SUMMARY_FILE}); expected "
                             "a folder written by torquelab run or torquelab compare")
    elif os.path.isfile(path):
        folder, file = os.path.dirname(path) or ".", path
    else:
        raise FileNotFoundError(2, "No such file or directory", path)
    result, built = _saved_run(folder, file)
    out = args.output or folder
    _output_folder(out)
    if out != folder:  # a new folder: empty, or an earlier run's with --overwrite (in place rewrites its own)
        from .._outputs import claim

        claim(out, bool(args.overwrite))
    info = write_run(out, built, result, animate=args.animate, plots=not args.no_plots, csv=args.csv)
    columns = metric_columns(result)
    if info["metrics"]:
        print(format_table(columns, info["metrics"]))
    print(result.message if result.success else info["failure"])
    print(f"plots and report.html written to {os.path.abspath(out)}/")
    if args.view3d:
        from ..experiment._view import VIEW_FILE

        _open_view(out, {built.label if built is not None else "run": result},
                   {} if built is None else {built.label: built.plant}, written=VIEW_FILE in info["files"])
    return 0


def _open_view(out: str, results: dict, robots: dict, *, written: bool) -> None:
    """--3d: view3d.html in ``out`` (written now unless this command's report just wrote it), opened in the browser."""
    from .._outputs import record
    from ..experiment._view import VIEW_FILE, write_view
    from ._browser import open_page

    path = os.path.join(out, VIEW_FILE)
    if not written or not os.path.isfile(path):
        if write_view(out, results, robots) is None:
            raise ValueError("--3d: no arm to draw (the Result has no spec to rebuild its robot from, or no sample "
                             "with finite joint positions)")
        record(out, [VIEW_FILE])
    open_page(path, "the 3-D view")


def _saved_run(folder: str, file: str):
    """(Result, Built or None) of a saved run: the Result file, and the folder's experiment.yaml where there is one."""
    from ..experiment import build, load
    from ..experiment._run import EXPERIMENT_FILE
    from ..sim import Result

    result = Result.load(file)
    built = None
    experiment = os.path.join(folder, EXPERIMENT_FILE)
    if os.path.isfile(experiment):
        ex, _ = load(experiment)
        built = build(ex, source=experiment, source_dir=os.path.dirname(os.path.abspath(experiment)))
        if built.plant.n != result.n:
            raise ValueError(f"{experiment}: describes a robot with {built.plant.n} joints, but {file} has {result.n}")
    return result, built


def _show_comparison(args, folder: str) -> int:
    """A comparison's folder: each run's result read back, the table, overlaid plots and report written again."""
    from ..experiment._compare import read_comparison, write_comparison
    from ..experiment._run import EXPERIMENT_FILE, RESULT_FILE, failure_text
    from .cmd_demo import _output_folder

    if args.animate:
        raise ValueError("--animate: a comparison has no one arm to animate; show one of its run folders")
    info = read_comparison(folder)
    results, folders, failures = {}, {}, {}
    description, text = "", ""
    for label, sub in info["runs"]:
        file = os.path.join(sub, RESULT_FILE)
        if not os.path.isfile(file):
            raise ValueError(f"{folder}: the run {label!r} has no {file} (the comparison was interrupted before it "
                             "ran?)")
        result, built = _saved_run(sub, file)
        results[label], folders[label] = result, os.path.relpath(sub, folder)
        if built is not None:
            description = description or built.experiment.description
        if not result.success:
            failures[label] = failure_text(built, result)
    for candidate in (os.path.join(folder, EXPERIMENT_FILE), os.path.join(info["runs"][0][1], EXPERIMENT_FILE)):
        if os.path.isfile(candidate):  # the comparison's own file; in older folders, the first run's
            with open(candidate, encoding="utf-8") as fh:
                text = fh.read()
            break
    out = args.output or folder
    _output_folder(out)
    from .._outputs import claim, record

    before = claim(out, bool(args.overwrite)) if out != folder else set(os.listdir(out))
    summary = write_comparison(out, info["name"], description, results, folders if out == folder else
                               {k: os.path.relpath(os.path.join(folder, v), out) for k, v in folders.items()},
                               failures, experiment_yaml=text, plots=not args.no_plots)
    from .cmd_compare import print_comparison

    print_comparison(f"{info['name']}: {len(results)} controllers (worst joint of each metric)", summary, failures)
    record(out, set(os.listdir(out)) - before)
    print(f"plots and report.html written to {os.path.abspath(out)}/")
    if args.view3d:
        _open_view(out, results, {}, written=not args.no_plots)
    return 0
