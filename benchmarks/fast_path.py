"""The fast path against the general loop and a bare Pinocchio loop, side by side, in one process.

10 s of closed-loop tracking on the Panda (7 joints) at 1 kHz, one RK4 step
per control period (4 forward-dynamics evaluations), for PD + gravity and
computed torque, timed three ways in the same process:

- ``bare``: the loop of ``simulate_panda.py``, written directly against
  Pinocchio (rnea/aba per call from Python), same law, limits and logging;
- ``general``: ``torquelab.simulate`` on the general loop (the same law as a
  subclass that overrides ``controller``, a law of Python's own);
- ``fast``: ``torquelab.simulate`` on the built-in law, which takes the
  compiled loop (``Result.path == "fast"``).

Also measured: the first call's compile time (a fresh process with an empty
numba cache) and the first call with the cache on disk (a fresh process, as
every later one), both as wall time of the process's first ``simulate``.

    python benchmarks/fast_path.py [--repeat 5] [--json fast_path.json]

Prints a table of steps per second and ratios, and writes it as JSON. This
is a figure, not a test: nothing asserts a time.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time

import numpy as np

import torquelab as tl
from torquelab._io import atomic_write

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from simulate_panda import KD, KP, OMEGA, T, T_FINAL, bare_loop  # noqa: E402

def first_call(cache_dir: str) -> float:
    """Wall time [s] of a fresh process's first (tiny) simulate, with numba's cache in ``cache_dir``."""
    from run_all import first_call as fresh_process

    info = fresh_process(cache_dir)
    assert info["path"] == "fast", info
    return float(info["simulate_s"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--json", default="fast_path.json")
    parser.add_argument("--no-compile-time", action="store_true", help="skip the two fresh processes")
    args = parser.parse_args()

    robot = tl.robots.load("panda")
    model = robot.pinocchio_model()
    q0 = np.array(robot.poses["ready"])
    ref = tl.trajectory.sinusoid(np.full(7, 0.2), 0.5, offset=q0)
    laws = {"pd-gravity": tl.control.PDGravity(robot, KP, KD),
            "computed-torque": tl.control.ComputedTorque.from_bandwidth(robot, OMEGA)}
    steps = int(round(T_FINAL / T))
    rows = []
    for name, law in laws.items():
        parent = type(law)  # a subclass overriding controller: a law of Python's own, the general loop
        user = type(f"User{parent.__name__}", (parent,), {"controller": lambda self, *a: parent.controller(self, *a)})
        general = user.__new__(user)
        general.__dict__.update(law.__dict__)
        tl.simulate(robot, law, ref, t_final=0.01, q0=q0)  # compiled (or loaded from the cache) before timing
        best = {"bare": np.inf, "general": np.inf, "fast": np.inf}
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            bare_loop(model, np.diag(robot.damping), robot.torque_limits, q0, name, ref)
            best["bare"] = min(best["bare"], time.perf_counter() - t0)
            t0 = time.perf_counter()
            slow = tl.simulate(robot, general, ref, t_final=T_FINAL, q0=q0, control_period=T)
            best["general"] = min(best["general"], time.perf_counter() - t0)
            t0 = time.perf_counter()
            fast = tl.simulate(robot, law, ref, t_final=T_FINAL, q0=q0, control_period=T)
            best["fast"] = min(best["fast"], time.perf_counter() - t0)
        assert fast.path == "fast" and slow.path == "general" and fast.success and slow.success
        diff = float(np.abs(fast.q - slow.q).max())
        rows.append({"law": name, **{f"{k}_s": v for k, v in best.items()},
                     **{f"{k}_steps_per_s": steps / v for k, v in best.items()},
                     "general_over_bare": best["general"] / best["bare"],
                     "bare_over_fast": best["bare"] / best["fast"], "max_abs_q_fast_minus_general": diff})
    compile_s = cached_s = None
    if not args.no_compile_time:
        with tempfile.TemporaryDirectory() as cache:
            compile_s = first_call(cache)
            cached_s = first_call(cache)
    report = {"machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                          "cpus": os.cpu_count(), "python": platform.python_version()},
              "run": f"panda, {T_FINAL:g} s at {1 / T:g} Hz, RK4 (4 aba per step), best of {args.repeat}",
              "rows": rows, "first_call_compile_s": compile_s, "first_call_cached_s": cached_s}
    print(report["run"])
    print(f"{'law':16} {'bare steps/s':>13} {'general':>10} {'fast':>10} {'general/bare':>13} {'fast speed-up':>14}")
    for r in rows:
        print(f"{r['law']:16} {r['bare_steps_per_s']:13,.0f} {r['general_steps_per_s']:10,.0f} "
              f"{r['fast_steps_per_s']:10,.0f} {r['general_over_bare']:13.2f} {r['bare_over_fast']:13.2f}x")
    if compile_s is not None:
        print(f"first call in a fresh process: {compile_s:.1f} s with an empty numba cache (compiling), "
              f"{cached_s:.2f} s with the cache on disk")
    text = json.dumps(report, indent=2)
    atomic_write(args.json, lambda fh: fh.write(text.encode()))
    print(f"written: {args.json}")


if __name__ == "__main__":
    main()
