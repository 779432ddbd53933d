"""Batched rollouts: ``simulate_batch`` at N = 1, 10, 100, 1000 beside the bare loop and ``simulate``, in one process.

Computed-torque tracking on the Panda (7 joints) at 1 kHz, one RK4 step per
control period (4 forward-dynamics evaluations and one inverse-dynamics
evaluation of the law per step), each rollout from its own perturbed initial
pose. Figures, in rollout-steps per second (N x control periods / wall time):

- ``bare``: the Pinocchio loop of ``simulate_panda.py`` (rnea/aba from Python), 10 s;
- ``simulate``: ``torquelab.simulate`` on its compiled fast path, 10 s;
- ``batch N``: ``simulate_batch`` with ``keep="metrics"`` (and ``keep="all"``
  where it fits), t_final shortened as N grows so each figure is ~1e5 steps;

(The loop-order experiment of earlier versions, rollouts outer against time
outer, measured them equal; the batch now runs one compiled call per rollout,
rollouts outer by construction.)

    python benchmarks/batch.py [--repeat 3] [--json batch.json]

Prints a table and writes it as JSON. This is a figure, not a test.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time

import numpy as np
import torquelab as tl
from torquelab._io import atomic_write

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from simulate_panda import OMEGA, T, bare_loop  # noqa: E402

SIZES = ((1, 10.0), (10, 2.0), (100, 1.0), (1000, 0.1))  # (N, t_final [s]): ~1e4 to 1e5 rollout-steps


def best_of(repeat: int, fn) -> tuple[float, object]:
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", default="batch.json")
    args = parser.parse_args()

    robot = tl.robots.load("panda")
    q0 = np.array(robot.poses["ready"])
    law = tl.control.ComputedTorque.from_bandwidth(robot, OMEGA)
    ref = tl.trajectory.sinusoid(np.full(7, 0.2), 0.5, offset=q0)
    rng = np.random.default_rng(13)
    rows = []

    t0 = time.perf_counter()
    tl.sim.simulate_batch(robot, law, ref, q0s=q0[None], t_final=0.01)  # compiled, or loaded from the cache
    first_batch_s = time.perf_counter() - t0
    tl.simulate(robot, law, ref, t_final=0.01, q0=q0)

    class Sine:  # the bare loop's reference protocol: evaluate(t) -> (q, qd, qdd)
        def evaluate(self, t):
            r = ref(t)
            return r.q, r.qd, r.qdd

    s, _ = best_of(args.repeat, lambda: bare_loop(robot.pinocchio_model(), np.diag(robot.damping),
                                                   robot.torque_limits, q0, "computed-torque", Sine()))
    rows.append({"what": "bare Pinocchio loop (Python)", "N": 1, "t_final_s": 10.0, "seconds": s,
                 "rollout_steps_per_s": 10_000 / s})
    s, res = best_of(args.repeat, lambda: tl.simulate(robot, law, ref, t_final=10.0, q0=q0))
    assert res.path == "fast" and res.success
    rows.append({"what": "simulate (fast path)", "N": 1, "t_final_s": 10.0, "seconds": s,
                 "rollout_steps_per_s": 10_000 / s})
    for N, t_final in SIZES:
        q0s = q0 + 0.02 * rng.standard_normal((N, robot.n))
        for keep in ("metrics", "all"):
            s, b = best_of(args.repeat, lambda: tl.sim.simulate_batch(robot, law, ref, q0s=q0s, t_final=t_final,
                                                                       keep=keep))
            assert b.success.all()
            steps = N * (int(b.n_samples[0]) - 1)
            rows.append({"what": f"simulate_batch keep={keep}", "N": N, "t_final_s": t_final, "seconds": s,
                         "rollout_steps_per_s": steps / s})

    bare = rows[0]["rollout_steps_per_s"]
    report = {"machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                          "cpus": os.cpu_count(), "python": platform.python_version(),
                          "load_average": list(os.getloadavg())},
              "run": f"panda computed torque at {1 / T:g} Hz, RK4 (4 aba + 1 rnea per step), best of {args.repeat}, "
                     "one thread",
              "first_batch_call_s": first_batch_s,
              "rows": [{**r, "over_bare": r["rollout_steps_per_s"] / bare} for r in rows]}
    print(report["run"], f"(load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs)")
    print(f"{'what':42} {'N':>5} {'t_final':>8} {'rollout-steps/s':>16} {'x bare':>7}")
    for r in report["rows"]:
        print(f"{r['what']:42} {r['N']:5d} {r['t_final_s']:7g}s {r['rollout_steps_per_s']:16,.0f} "
              f"{r['over_bare']:6.2f}x")
    print(f"first simulate_batch call in this process: {first_batch_s:.2f} s (numba cache load or compile)")
    text = json.dumps(report, indent=2)
    atomic_write(args.json, lambda fh: fh.write(text.encode()))
    print(f"written: {args.json}")


if __name__ == "__main__":
    main()
