"""How much does the sweep machinery cost over simulate in a loop?

The Monte Carlo of issue 12: computed torque on planar2 with an unmodelled payload of 0 to 3 kg
and a 20 % perturbed model (examples/sweeps/planar2_monte_carlo.yaml), each run 5 s at 1 kHz.
It times

* the loop: the same experiment built once per run and ``simulate``-d in a plain Python loop in
  this process (``--loop`` runs), the rate a user's own script would get on one core;
* the loop on every worker at once: ``--workers`` spawned processes each running that loop at
  the same time, the machine's own ceiling for parallel runs (two vCPUs of a virtual machine can
  slow each other down without any sweep code involved);
* the sweep: ``torquelab.sweep`` of ``--runs`` runs on ``--workers`` local processes (workers
  started, torquelab imported once per worker, records written atomically, the table built).

and prints runs per second per core for each, the sweep's ratio to the loop (target >= 0.9: the
machinery costs under 10 %) and to the parallel loops (what is left once the machine's own
parallel slowdown is taken out), and the per-run memory (the bytes of a run's record, and the workers' peak resident
memory). Worker start-up is included in the sweep's time, so small sweeps look worse.

    python benchmarks/sweep_montecarlo.py [--runs 1000] [--workers 2] [--loop 20] [--duration 5]

This is a figure, not a test: nothing asserts a time.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import resource
import tempfile
import time

import yaml

import torquelab as tl
from torquelab.experiment import build, load

ROOT = pathlib.Path(__file__).resolve().parent.parent
SOURCE = ROOT / "examples" / "sweeps" / "planar2_monte_carlo.yaml"


def _loop(path: str, runs: int) -> float:
    """Runs per second of the plain build-and-simulate loop (in whatever process calls it)."""
    tmp = os.path.dirname(path)
    experiment, _ = load(path, overrides=["robot.payload.mass=1.5"])
    built = build(experiment, source=path, source_dir=tmp)
    tl.simulate(built.plant, built.controller, built.reference, **built.options)  # warm (numba cache)
    t0 = time.perf_counter()
    for k in range(runs):
        experiment, _ = load(path, overrides=["robot.payload.mass=1.5", f"seed={k}"])
        built = build(experiment, source=path, source_dir=tmp)
        tl.simulate(built.plant, built.controller, built.reference, **built.options)
    return runs / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--loop", type=int, default=20, help="runs of the plain loop (the baseline)")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds per run")
    args = parser.parse_args()

    data = yaml.safe_load(SOURCE.read_text())
    data["duration"] = args.duration
    data["reference"]["duration"] = min(data["reference"]["duration"], args.duration)
    data["sweep"]["random"]["samples"] = args.runs
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / "monte_carlo.yaml"
        path.write_text(yaml.safe_dump(data))

        # the loop: build and simulate, one run after another, in this process
        loop_rate = _loop(str(path), args.loop)
        # the same loop in every worker at once: the machine's parallel ceiling
        import multiprocessing

        with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
            parallel = pool.starmap(_loop, [(str(path), args.loop)] * args.workers)
        parallel_rate = sum(parallel) / args.workers

        out = pathlib.Path(tmp) / "sweep"
        t0 = time.perf_counter()
        table = tl.sweep(path, output=out, workers=args.workers)
        wall = time.perf_counter() - t0
        records = list((out / "runs").glob("*.json"))
        record_bytes = sum(p.stat().st_size for p in records) / max(len(records), 1)
    peak_kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    sweep_rate = len(table) / wall / args.workers
    ok = int((table["status"] == "ok").sum())
    print(f"planar2 Monte Carlo, {args.duration:g} s at 1 kHz per run, {os.cpu_count()} cores here")
    print(f"  loop : {args.loop} runs, {loop_rate:.2f} runs/s on one core; "
          f"{parallel_rate:.2f} runs/s per core with {args.workers} such loops at once")
    print(f"  sweep: {len(table)} runs ({ok} ok) on {args.workers} workers in {wall:.1f} s, "
          f"{sweep_rate:.2f} runs/s per core")
    print(f"  ratio: {sweep_rate / loop_rate:.2f} of the loop's rate per core (target >= 0.9); "
          f"{sweep_rate / parallel_rate:.2f} of the parallel loops' rate")
    print(f"  memory: {record_bytes:.0f} bytes of record per run; workers' peak resident memory "
          f"{peak_kib / 1024:.0f} MiB")


if __name__ == "__main__":
    main()
