"""``torquelab compare EXPERIMENT``: the same experiment under several controllers, one table, one report.

The laws are ``--controllers a,b,c`` (names from ``torquelab controllers``,
with their default gains for the robot: see docs/experiments.md), else the
file's ``compare:`` list (with gains), else its one ``controller``. Each run
gets its own folder (as ``torquelab run`` writes it); the top folder has the
comparison's resolved ``experiment.yaml`` (``torquelab compare`` on it reruns
every law as it ran), the overlaid plots, ``summary.json`` and ``report.html``
(see :mod:`torquelab.experiment._compare`).
"""

from __future__ import annotations

import argparse
import os
import sys

HELP = "run one experiment under several controllers: one table, overlaid plots, one report"

EXAMPLES = """examples:
  torquelab compare examples/experiments/planar2_compare.yaml
  torquelab compare exp.yaml --controllers PD,PDGravity,PID,ComputedTorque
  torquelab compare exp.yaml --controllers PD,ComputedTorque --set controller.bandwidth=20 -o out

A law named without gains gets the documented defaults for the robot (from controller.bandwidth
and controller.damping_ratio). Exit status: 0 all ran, 1 a run failed, 2 bad input, 130 interrupted."""


def add_arguments(parser) -> None:
    from .cmd_run import add_csv_argument, add_overwrite_argument, add_set_argument

    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EXAMPLES
    parser.add_argument("experiment", metavar="EXPERIMENT", help="a YAML experiment file")
    parser.add_argument("--controllers", metavar="A,B,C",
                        help="comma-separated law names (default: the file's compare list, else its controller)")
    parser.add_argument("-o", "--output", metavar="OUTDIR", help="output folder (default ./runs/<name>-compare-<timestamp>)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots (quicker)")
    add_csv_argument(parser)
    add_set_argument(parser)
    add_overwrite_argument(parser)


def _blocks(args, data, ex):
    """The controller blocks to run, validated like the file (so a bad name lists the valid ones)."""
    from ..experiment import validate

    if args.controllers is None:
        return list(ex.compare or [ex.controller])
    names = [s.strip() for s in args.controllers.split(",")]
    if not all(names):
        raise ValueError(f"--controllers: expected comma-separated names like PD,PID, got {args.controllers!r}")
    base = {k: v for k, v in (data.get("controller") or {}).items() if k in ("bandwidth", "damping_ratio")}
    trial = dict(data)
    trial["compare"] = [{"name": n, **base} for n in names]
    folder = os.path.dirname(os.path.abspath(args.experiment))
    return list(validate(trial, f"{args.experiment} (--controllers)", folder=folder).compare)


def _labels(blocks) -> list[str]:
    """Each law's label, made unique by its folder name (two labels that give one folder would share files)."""
    from ..experiment._compare import run_folder

    labels, seen = [], set()
    for b in blocks:
        label, k = b.label or b.name, 1
        while run_folder(label).casefold() in seen:  # casefold: one folder on a case-insensitive file system too
            k += 1
            label = f"{b.label or b.name}-{k}"
        seen.add(run_folder(label).casefold())
        labels.append(label)
    return labels


def run(args) -> int:
    from .._io import atomic_write
    from ..experiment import build, load
    from ..experiment._compare import compared, copy_sources, run_folder, write_comparison
    from ..experiment._run import EXPERIMENT_FILE, _dump_yaml, write_run
    from ..experiment._wrappers import StopRequest
    from .cmd_run import (EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, interruptible, output_folder, progress_bar,
                          simulate_or_explain, stopping_notice)

    ex, data = load(args.experiment, args.overrides)
    name = ex.name or os.path.splitext(os.path.basename(args.experiment))[0]
    ex.name = name
    source_dir = os.path.dirname(os.path.abspath(args.experiment))
    blocks = _blocks(args, data, ex)
    labels = _labels(blocks)
    builts = []
    for block, label in zip(blocks, labels):
        block = block.model_copy(update={"label": label})
        builts.append(build(ex, source=args.experiment, source_dir=source_dir, controller=block))
        if builts[-1].design is not None:
            print(builts[-1].design.text(), flush=True)
    out, before = output_folder(args, f"{name}-compare")
    stop = StopRequest()
    results, failures, folders, summary = {}, {}, {}, []
    try:
        with interruptible(stop, stopping_notice("compare", out)):
            # the comparison as it runs (every law's block resolved): `torquelab compare` on it reruns it all
            text = _dump_yaml(compared(builts, urdf=copy_sources(out, builts)))
            atomic_write(os.path.join(out, EXPERIMENT_FILE), lambda fh: fh.write(text))
            for built in builts:
                if stop.requested:
                    break
                with progress_bar(ex.duration, f"{name} ({built.label})") as update:
                    res = simulate_or_explain(built, stop, update, args.experiment)
                folders[built.label] = run_folder(built.label)
                info = write_run(os.path.join(out, folders[built.label]), built, res, plots=not args.no_plots,
                                 csv=args.csv, notice=_notice)
                results[built.label] = res
                if info["failure"]:
                    failures[built.label] = info["failure"]
            summary = write_comparison(out, name, ex.description, results, folders, failures,
                                       experiment_yaml=text.decode(), plots=not args.no_plots)
    except KeyboardInterrupt:
        print(f"torquelab compare: interrupted again while writing {out}/; the files there are whole "
              "(each written atomically) but some may be missing", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        from .._outputs import record

        record(out, set(os.listdir(out)) - before)  # the comparison's files and run folders: --overwrite's to remove
    print_comparison(f"{name}: {len(results)} controllers on {builts[0].plant.name} (worst joint of each metric)",
                     summary, failures)
    print(f"results, plots and report.html written to {os.path.abspath(out)}/")
    if stop.requested:
        return EXIT_INTERRUPTED
    return EXIT_FAILED if failures else EXIT_OK


def _notice(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def print_comparison(title: str, summary: list[dict], failures: dict[str, str]) -> None:
    """The comparison's table (worst joint of each metric) under ``title``, then each failed run's reason."""
    from ..experiment._run import METRIC_COLUMNS
    from .cmd_run import format_table

    columns = ["controller", "status"] + [f"{c} [{u}]" for c, u in METRIC_COLUMNS[1:]]
    rows = [[s["controller"], s["status"]] + [s[c] for c, _ in METRIC_COLUMNS[1:]] for s in summary]
    print(title)
    print(format_table(columns, rows))
    for label, text in failures.items():
        print(f"{label}: {text}")
