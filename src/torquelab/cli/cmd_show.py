"""``torquelab show RESULT_OR_FOLDER``: re-plot and re-report a saved run.

Takes a ``result.npz`` (any file written by ``Result.save``) or the folder
``torquelab run`` wrote. With the folder's ``experiment.yaml`` the report has
everything a run's has (the Lyapunov function included); with a bare Result
file, what the Result itself carries.
"""

from __future__ import annotations

import argparse
import os

HELP = "re-plot and re-report a saved run (a result.npz or the folder torquelab run wrote)"

EXAMPLES = """examples:
  torquelab show runs/puma560_computed_torque-20260101-120000
  torquelab show out/result.npz -o replotted --animate"""


def add_arguments(parser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EXAMPLES
    parser.add_argument("path", metavar="RESULT_OR_FOLDER", help="a Result file or a run's output folder")
    parser.add_argument("-o", "--output", metavar="OUTDIR", help="where to write (default: the run's folder)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots (quicker; the report keeps "
                        "its tables)")
    parser.add_argument("--animate", action="store_true", help="also write animation.gif")


def run(args) -> int:
    from ..experiment import build, load
    from ..experiment._run import EXPERIMENT_FILE, RESULT_FILE, metric_columns, write_run
    from ..sim import Result
    from .cmd_demo import _output_folder
    from .cmd_run import format_table

    path = args.path
    if os.path.isdir(path):
        folder, file = path, os.path.join(path, RESULT_FILE)
        if not os.path.isfile(file):
            raise ValueError(f"{path}: no {RESULT_FILE} in this folder; expected a folder written by torquelab run")
    elif os.path.isfile(path):
        folder, file = os.path.dirname(path) or ".", path
    else:
        raise FileNotFoundError(2, "No such file or directory", path)
    result = Result.load(file)
    built = None
    experiment = os.path.join(folder, EXPERIMENT_FILE)
    if os.path.isfile(experiment):
        ex, _ = load(experiment)
        built = build(ex, source=experiment, source_dir=os.path.dirname(os.path.abspath(experiment)))
        if built.plant.n != result.n:
            raise ValueError(f"{experiment}: describes a robot with {built.plant.n} joints, but {file} has {result.n}")
    out = args.output or folder
    _output_folder(out)
    info = write_run(out, built, result, animate=args.animate, plots=not args.no_plots)
    columns = metric_columns(result)
    if info["metrics"]:
        print(format_table(columns, info["metrics"]))
    print(result.message if result.success else info["failure"])
    print(f"plots and report.html written to {os.path.abspath(out)}/")
    return 0
