"""``torquelab run EXPERIMENT``: run an experiment file, print its metrics, write its output folder.

Exit status: 0 the run reached its end; 1 it failed (a blow-up, a non-finite
output: the partial result and a report saying where are still written);
2 bad input (one line naming the file, the field and what is wrong);
130 interrupted by Ctrl-C (what was simulated so far is written, marked
incomplete).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import math
import os
import re
import signal
import sys
from contextlib import contextmanager

HELP = "run an experiment file: progress, a metrics table, and a folder with the result, plots and report.html"

EXAMPLES = """examples:
  torquelab run examples/experiments/puma560_computed_torque.yaml
  torquelab run exp.yaml -o out --animate
  torquelab run exp.yaml --set duration=5 --set controller.kp=200 --set controller.name=PID
  torquelab run exp.yaml --set duration=600 --csv        # timeseries.csv too for a long run
  torquelab run examples/experiments/panda_task_line.yaml --live   # the arm in 3-D as it simulates

Every field of an experiment file, with its unit and default, is in docs/experiments.md.
Exit status: 0 ok, 1 the run failed (partial result written), 2 bad input, 130 interrupted."""

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


def add_arguments(parser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EXAMPLES
    parser.add_argument("experiment", metavar="EXPERIMENT", help="a YAML experiment file")
    parser.add_argument("-o", "--output", metavar="OUTDIR",
                        help="output folder (default ./runs/<name>-<timestamp>)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots (quicker; the report keeps "
                        "its tables)")
    parser.add_argument("--animate", action="store_true", help="also write animation.gif (and show it in the report)")
    parser.add_argument("--live", action="store_true", help="watch the arm in 3-D as it simulates: live.html in the "
                        "output folder, rewritten every second (with the real-time factor) and reloaded by the "
                        "browser it opens in (headless: say where it is)")
    add_csv_argument(parser)
    add_set_argument(parser)
    add_overwrite_argument(parser)


def add_csv_argument(parser) -> None:
    from ..experiment._run import CSV_MAX_SAMPLES

    parser.add_argument("--csv", action="store_true", default=None,
                        help=f"also write timeseries.csv for runs of more than {CSV_MAX_SAMPLES:,} samples "
                             "(timeseries.parquet is always written; a CSV of a million samples takes a minute or two)")


def add_set_argument(parser) -> None:
    parser.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", dest="overrides",
                        help="override one field of the file, e.g. --set duration=5 --set controller.kp=[100,50] "
                             "(VALUE is YAML; validated like the file); repeatable")


def output_folder(args, name: str) -> tuple[str, set[str]]:
    """The output folder, created and checked for writing before anything runs: empty, or with ``--overwrite``
    an earlier run's, whose files are removed (``torquelab._outputs``). Returns it and the entries left there."""
    from .._outputs import claim
    from .cmd_demo import _output_folder

    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", name) or "experiment"
    out = args.output
    if out is None:  # a new folder per run: a second run in the same second gets -2, -3, ...
        stem = os.path.join("runs", f"{safe}-{_dt.datetime.now():%Y%m%d-%H%M%S}")
        out, k = stem, 1
        while os.path.exists(out):
            k += 1
            out = f"{stem}-{k}"
    _output_folder(out)
    return out, claim(out, bool(getattr(args, "overwrite", False)))


def add_overwrite_argument(parser) -> None:
    parser.add_argument("--overwrite", action="store_true",
                        help="write into a non-empty -o folder that an earlier torquelab run wrote, removing that "
                             "run's files first (a folder torquelab did not write is refused, nothing deleted)")


def stopping_notice(command: str, out: str):
    """What the first Ctrl-C prints at once: the run stops, and what is kept where."""
    def say() -> None:
        print(f"\ntorquelab {command}: Ctrl-C: stopping the run at its next sample; what was simulated is written "
              f"to {out}/ (Ctrl-C again quits without finishing the files)", file=sys.stderr, flush=True)

    return say


@contextmanager
def interruptible(stop, on_stop=None):
    """Ctrl-C (SIGINT) asks ``stop`` to end the run (and calls ``on_stop()``); a second Ctrl-C raises
    KeyboardInterrupt as usual."""
    def handler(signum, frame):
        if stop.requested:
            raise KeyboardInterrupt
        stop.request()
        if on_stop is not None:
            on_stop()

    try:
        previous = signal.signal(signal.SIGINT, handler)
    except ValueError:  # not the main thread: no handler, the run cannot be interrupted cleanly
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextmanager
def progress_bar(duration: float, label: str):
    """A tqdm bar over simulated time, with the time left; a no-op callback when stderr is not a terminal."""
    import shutil

    from tqdm import tqdm

    # the terminal's size (80 x 20 where it reports none, as a bare pty does: tqdm would then print
    # nothing); disable=None: no bar unless stderr is a terminal
    size = shutil.get_terminal_size((80, 20))
    bar = tqdm(total=duration, unit="s", unit_scale=False, desc=label, file=sys.stderr, leave=False,
               disable=None, ncols=min(size.columns, 120), nrows=size.lines, bar_format="{desc}: {percentage:3.0f}%|{bar}| t = {n:.3g}/{total:g} s "
                                        "[{elapsed}<{remaining}]")
    seen = [0.0]

    def update(t: float) -> None:
        step = min(t, duration) - seen[0]
        if step > 0:
            bar.update(step)
            seen[0] += step

    try:
        yield update
    finally:
        bar.close()


def format_table(columns, rows) -> str:
    """A plain-text table: numbers to 3 significant digits, nan as '-'."""
    def cell(v):
        if isinstance(v, float):
            return "-" if not math.isfinite(v) else f"{v:.3g}"
        return str(v)

    body = [[cell(v) for v in row] for row in rows]
    widths = [max(len(c), *(len(r[i]) for r in body)) if body else len(c) for i, c in enumerate(columns)]
    line = lambda cells: "  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in enumerate(zip(cells, widths)))  # noqa: E731
    return "\n".join([line(columns), line(["-" * w for w in widths])] + [line(r) for r in body])


def simulate_or_explain(built, stop, update, source: str, name: str = "", observe=None):
    """simulate_built, with a refusal of the simulator (a log too large for memory) naming the file."""
    from ..experiment import ExperimentError
    from ..experiment._run import simulate_built

    def notice(text: str) -> None:
        print(f"{name}: {text}" if name else text, file=sys.stderr, flush=True)

    try:
        return simulate_built(built, stop=stop, progress=update, notice=notice, observe=observe)
    except ExperimentError:
        raise
    except ValueError as exc:
        raise ExperimentError(f"{source}: {' '.join(str(exc).split())}") from None


def _start_live(out: str, built):
    """--live: the page of the arm at its start, opened in the browser (headless: a line saying where it is)."""
    import numpy as np

    from ..experiment._live import LiveView
    from ._browser import open_page

    live = LiveView(out, built)
    live.observe(0.0, np.asarray(built.options["q0"], dtype=float))
    open_page(live.path, "the live view")
    return live


def run(args) -> int:
    from ..experiment import build, load
    from ..experiment._run import metric_columns, write_run
    from ..experiment._wrappers import StopRequest

    ex, _ = load(args.experiment, args.overrides)
    built = build(ex, source=args.experiment, source_dir=os.path.dirname(os.path.abspath(args.experiment)))
    name = ex.name or os.path.splitext(os.path.basename(args.experiment))[0]
    if ex.name is None:
        ex.name = name
    out, _ = output_folder(args, name)
    print(f"{name}: running {built.label} on {built.plant.name} for {ex.duration:g} s (Ctrl-C stops and keeps "
          "what was simulated)", flush=True)
    if built.design is not None:
        print(built.design.text(), flush=True)
    stop = StopRequest()
    live = _start_live(out, built) if args.live else None
    try:
        with interruptible(stop, stopping_notice("run", out)):
            with progress_bar(ex.duration, f"{name} ({built.label})") as update:
                try:
                    result = simulate_or_explain(built, stop, update, args.experiment, name,
                                                 observe=live.observe if live is not None else None)
                except BaseException:
                    if live is not None:  # the page stops reloading: it shows what was simulated
                        live.close()
                    raise
            if live is not None:
                rtf = live.real_time_factor
                live.close(result)
                print(f"{name}: live view: {len(result.t)} samples, real-time factor {rtf:.3g} (simulated s per "
                      f"wall-clock s), {live.writes} updates of {live.path}", file=sys.stderr, flush=True)
            if result.status == 5:
                print(f"{name}: {result.message}", file=sys.stderr, flush=True)
            info = write_run(out, built, result, animate=args.animate, plots=not args.no_plots, csv=args.csv,
                             notice=lambda text: print(f"{name}: {text}", file=sys.stderr, flush=True))
            if live is not None:
                from .._outputs import record
                from ..experiment._live import LIVE_FILE

                record(out, [LIVE_FILE])
    except KeyboardInterrupt:
        print(f"torquelab run: interrupted again while writing {out}/; the files there are whole "
              "(each written atomically) but some may be missing", file=sys.stderr)
        return EXIT_INTERRUPTED
    columns = metric_columns(result)
    print(f"{len(result.t)} samples of t = 0 to {result.t[-1]:g} s" if len(result.t) else "no samples")
    if info["metrics"]:
        print(format_table(columns, info["metrics"]))
    if info["pd_offset"]:
        print(info["pd_offset"])
    print(result.message if result.success else info["failure"])
    print(f"results, plots and report.html written to {os.path.abspath(out)}/")
    if result.status == 5:
        return EXIT_INTERRUPTED
    return EXIT_OK if result.success else EXIT_FAILED
