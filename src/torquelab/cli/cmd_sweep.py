"""``torquelab sweep FILE``: many runs of one experiment (grids, random draws), a table and a report.

Exit status: 0 every run is recorded (runs that blew up are rows with their
message, not an error of the sweep); 2 bad input (one line: the file, the
field, what is wrong; also a folder that holds another sweep, or that another
sweep is writing into, and a scheduler address that is not Dask); 130
interrupted (the finished runs are kept: the same command resumes). A bad
record found on resuming is one warning line on stderr (at most
``WARNINGS_SHOWN``, then a count) and its run is done again.
"""

from __future__ import annotations

import argparse
import os
import re

HELP = "run a sweep or Monte Carlo of an experiment: a table of every run (Parquet, CSV) and report.html"

EXAMPLES = """examples:
  torquelab sweep examples/sweeps/planar2_gains.yaml
  torquelab sweep examples/sweeps/planar2_monte_carlo.yaml -o mc --workers 2
  torquelab sweep exp.yaml --scheduler local            # a Dask LocalCluster
  torquelab sweep exp.yaml --scheduler tcp://10.0.0.5:8786

The sweep: block (grid, random, metrics, success) is described in docs/sweeps.md. Run the same
command again with the same -o folder to resume an interrupted sweep (only the missing runs run).
Exit status: 0 all runs recorded, 2 bad input, 130 interrupted."""

EXIT_OK, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 2, 130
WARNINGS_SHOWN = 10  # bad records named one per line; the rest are counted (all are in runs/*.json.bad)


def _workers(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


def add_arguments(parser) -> None:
    from .cmd_run import add_set_argument

    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EXAMPLES
    parser.add_argument("experiment", metavar="FILE", help="an experiment file with a sweep: block")
    parser.add_argument("-o", "--output", metavar="OUTDIR", help="output folder (default ./sweeps/<name>; "
                        "an existing folder of the same sweep is resumed)")
    parser.add_argument("--workers", type=_workers, metavar="N", help="local worker processes, or the "
                        "LocalCluster's size with --scheduler local (default: the core count)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="run on Dask: 'local' (a LocalCluster) or "
                        "tcp://host:port of a running scheduler")
    parser.add_argument("--no-report", action="store_true", help="only the table (no plots, no report.html)")
    add_set_argument(parser)


def run(args) -> int:
    import sys

    from ..experiment._sweep_api import execute, plan
    from ..experiment._sweep_folder import SweepFolder

    if args.scheduler is not None and args.scheduler != "local" and not re.match(r"^[a-z]+://\S+$",
                                                                                  args.scheduler):
        raise ValueError(f"--scheduler: expected 'local' or an address like tcp://host:8786, got {args.scheduler!r}")
    p = plan(args.experiment, args.overrides)
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", p.name) or "sweep"
    out = args.output or os.path.join("sweeps", safe)
    where = f"Dask ({args.scheduler})" if args.scheduler else f"{args.workers or os.cpu_count()} local processes"
    print(f"{p.name}: {len(p.runs)} runs on {where}, into {out}/ (Ctrl-C stops; the same command resumes)",
          flush=True)
    shown = [0]

    def notify(line: str) -> None:
        shown[0] += 1
        if shown[0] <= WARNINGS_SHOWN:
            print(f"torquelab sweep: warning: {line}", file=sys.stderr, flush=True)

    try:
        info = execute(p, out, workers=args.workers, scheduler=args.scheduler, report=not args.no_report,
                       notify=notify)
    except KeyboardInterrupt:
        done = SweepFolder(out, p.digest, p.context.data).count()
        print(f"torquelab sweep: interrupted; {done} of {len(p.runs)} runs are recorded in {out}/runs/; "
              "run the same command again to finish", file=sys.stderr)
        return EXIT_INTERRUPTED
    if shown[0] > WARNINGS_SHOWN:
        print(f"torquelab sweep: warning: and {shown[0] - WARNINGS_SHOWN} more bad records set aside "
              f"({out}/runs/*.json.bad); their runs were done again", file=sys.stderr)
    frame = info["frame"]
    n_ok = int((frame["status"] == "ok").sum())
    print(f"{len(frame)} runs ({info['ran']} run now, {info['resumed']} found done): {n_ok} reached their end, "
          f"{len(frame) - n_ok} failed, {int(frame['success'].sum())} succeeded")
    print(f"results.parquet, results.csv{' and report.html' if not args.no_report else ''} written to "
          f"{os.path.abspath(out)}/")
    return EXIT_OK
