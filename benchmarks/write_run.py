"""What writing a long run's folder costs: a million samples of the Puma 560 under computed torque.

Runs ``examples/experiments/puma560_computed_torque.yaml`` for ``--duration``
seconds (1000 s at 1 ms: a million samples), then times each file that
``torquelab run`` writes for it (the Result, the time series as Parquet and,
with ``--csv``, as CSV, the metrics, the plots, the report) and the whole
``write_run`` as the command calls it, in one process.

    python benchmarks/write_run.py [--duration 1000] [--csv] [--json write_run.json]

A figure, not a test: nothing asserts a time.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import shutil
import tempfile
import time

HERE = pathlib.Path(__file__).resolve().parent
EXPERIMENT = HERE.parent / "examples" / "experiments" / "puma560_computed_torque.yaml"


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=1000.0, help="simulated time [s] (1 ms samples)")
    parser.add_argument("--csv", action="store_true", help="also time timeseries.csv (about a minute and a half)")
    parser.add_argument("--json", help="write the figures to this file")
    args = parser.parse_args()

    from torquelab.experiment import build, load
    from torquelab.experiment._run import (figures, metrics_rows, simulate_built, timeseries, write_figures,
                                           write_run)

    ex, _ = load(EXPERIMENT, [f"duration={args.duration}"])
    built = build(ex, source=str(EXPERIMENT), source_dir=str(EXPERIMENT.parent))
    wall, res = _timed(lambda: simulate_built(built))
    rows = {"samples": len(res.t), "simulate_s": wall, "path": res.path}
    folder = tempfile.mkdtemp(prefix="torquelab-write-")
    try:
        rows["result_npz_s"], _ = _timed(lambda: res.save(os.path.join(folder, "result.npz")))
        rows["to_pandas_s"], frame = _timed(lambda: timeseries(built, res))
        rows["parquet_s"], _ = _timed(lambda: frame.to_parquet(os.path.join(folder, "t.parquet"), engine="pyarrow",
                                                               compression="zstd"))
        rows["parquet_MB"] = os.path.getsize(os.path.join(folder, "t.parquet")) / 1e6
        if args.csv:
            rows["csv_s"], _ = _timed(lambda: frame.to_csv(os.path.join(folder, "t.csv")))
            rows["csv_MB"] = os.path.getsize(os.path.join(folder, "t.csv")) / 1e6
        rows["metrics_s"], _ = _timed(lambda: metrics_rows(res))
        rows["plots_s"], _ = _timed(lambda: write_figures(folder, figures({built.label: res})))
        for name in ("whole_no_plots", "whole"):
            out = os.path.join(folder, name)
            rows[f"write_run_{name}_s"], _ = _timed(lambda: write_run(out, built, res, plots=name == "whole"))
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    rows.update(machine=platform.processor() or platform.machine(), cpus=os.cpu_count(),
                load=os.getloadavg()[0] if hasattr(os, "getloadavg") else None)
    for key, value in rows.items():
        print(f"{key:28s} {value:.2f}" if isinstance(value, float) else f"{key:28s} {value}")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
