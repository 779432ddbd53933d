"""Batched rollouts: ``simulate_batch`` at N = 1, 10, 100, 1000 beside the bare loop and ``simulate``, in one process.

Computed-torque tracking on the Panda (7 joints) at 1 kHz, one RK4 step per
control period (4 forward-dynamics evaluations and one inverse-dynamics
evaluation of the law per step), each rollout from its own perturbed initial
pose. Figures, in rollout-steps per second (N x control periods / wall time):

- ``bare``: the Pinocchio loop of ``simulate_panda.py`` (rnea/aba from Python), 10 s;
- ``simulate``: ``torquelab.simulate`` on its compiled fast path, 10 s;
- ``batch N``: ``simulate_batch`` with ``keep="metrics"`` (and ``keep="all"``
  where it fits), t_final shortened as N grows so each figure is ~1e5 steps;
- ``rollouts outer`` / ``time outer``: the loop-order question, answered by
  measurement: the same compiled step (reference, law, clipping, RK4, checks;
  no logging) over N = 100 rollouts with rollouts as the outer loop (what
  ``batch_loop`` does) or time as the outer loop (lock-step).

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
from numba import njit

import torquelab as tl
from torquelab._io import atomic_write
from torquelab.sim import _compiled as C
from torquelab.sim import _fast

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from simulate_panda import OMEGA, T, bare_loop  # noqa: E402

SIZES = ((1, 10.0), (10, 2.0), (100, 1.0), (1000, 0.1))  # (N, t_final [s]): ~1e4 to 1e5 rollout-steps


@njit(cache=False, nogil=True)
def _advance(plant, lmodel, pws, lws, code, gains, extra, ref_args, lo, hi, t, T, q, v, ref, u, zd, scratch, a,
             tau, wbuf, tws):
    """One control period of one rollout, in place (reference, law, clip, one RK4 step); False on blow-up."""
    kind, ref_q, breaks, stacked, hold, sine, task = ref_args
    n = q.shape[0]
    C._reference(kind, t, ref_q, breaks, stacked, hold, sine, task, ref)
    C._law(code, t, q, v, q[:0], ref, gains, extra, 0, False, lmodel, lws, u, zd, scratch, wbuf, tws)
    for j in range(n):
        u[j] = min(max(u[j], lo[j]), hi[j])
    a1, a2, a3, a4, q2, v2 = a[0], a[1], a[2], a[3], a[4], a[5]
    h2, h6 = 0.5 * T, T / 6.0
    C.forward(plant, pws, q, v, u, tau, a1)
    for j in range(n):
        q2[j], v2[j] = q[j] + h2 * v[j], v[j] + h2 * a1[j]
    C.forward(plant, pws, q2, v2, u, tau, a2)
    q3, v3 = a[6], a[7]
    for j in range(n):
        q3[j], v3[j] = q[j] + h2 * v2[j], v[j] + h2 * a2[j]
    C.forward(plant, pws, q3, v3, u, tau, a3)
    q4, v4 = a[8], a[9]
    for j in range(n):
        q4[j], v4[j] = q[j] + T * v3[j], v[j] + T * a3[j]
    C.forward(plant, pws, q4, v4, u, tau, a4)
    ok = True
    for j in range(n):
        q[j] += h6 * (v[j] + 2.0 * (v2[j] + v3[j]) + v4[j])
        v[j] += h6 * (a1[j] + 2.0 * (a2[j] + a3[j]) + a4[j])
        ok = ok and abs(v[j]) <= 1e3
    return ok


@njit(cache=False, nogil=True)
def rollouts_outer(plant, lmodel, code, gains, extra, ref_args, lo, hi, K, T, Q0):
    N, n = Q0.shape
    out = np.empty((N, n))
    pws, lws = C.workspace(n), C.workspace(n)
    ref, u, zd, scratch = np.empty((3, max(n, 16))), np.empty(n), np.empty(0), np.empty((8, n))
    a, tau = np.empty((10, n)), np.empty(n)
    wbuf, tws = np.empty((2, 13 * n)), C.task_workspace(n)  # the law's scratch, as sampled_loop's
    for i in range(N):
        q, v = Q0[i].copy(), np.zeros(n)
        for k in range(K):
            if not _advance(plant, lmodel, pws, lws, code, gains, extra, ref_args, lo, hi, k * T, T, q, v, ref, u,
                            zd, scratch, a, tau, wbuf, tws):
                break
        out[i] = q
    return out


@njit(cache=False, nogil=True)
def time_outer(plant, lmodel, code, gains, extra, ref_args, lo, hi, K, T, Q0):
    N, n = Q0.shape
    Q, V = Q0.copy(), np.zeros((N, n))
    alive = np.ones(N, dtype=np.bool_)
    pws, lws = C.workspace(n), C.workspace(n)
    ref, u, zd, scratch = np.empty((3, max(n, 16))), np.empty(n), np.empty(0), np.empty((8, n))
    a, tau = np.empty((10, n)), np.empty(n)
    wbuf, tws = np.empty((2, 13 * n)), C.task_workspace(n)  # the law's scratch, as sampled_loop's
    for k in range(K):
        for i in range(N):
            if alive[i]:
                alive[i] = _advance(plant, lmodel, pws, lws, code, gains, extra, ref_args, lo, hi, k * T, T, Q[i],
                                    V[i], ref, u, zd, scratch, a, tau, wbuf, tws)
    return Q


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

    # the loop order, same step code both ways
    plant = _fast.model_arrays(robot)
    code, gains, extra, _, _, _, lmodel = _fast._law_arrays(law, robot.n, plant)
    ref_args = _fast._reference_arrays(ref, robot.n, 1.0)
    lo, hi = -robot.torque_limits, robot.torque_limits
    q0s = q0 + 0.02 * rng.standard_normal((100, robot.n))
    K = 1000
    t0 = time.perf_counter()
    rollouts_outer(plant, lmodel, code, gains, extra, ref_args, lo, hi, 2, T, q0s[:1])
    time_outer(plant, lmodel, code, gains, extra, ref_args, lo, hi, 2, T, q0s[:1])
    order_compile_s = time.perf_counter() - t0
    s1, a = best_of(args.repeat, lambda: rollouts_outer(plant, lmodel, code, gains, extra, ref_args, lo, hi, K, T, q0s))
    s2, b = best_of(args.repeat, lambda: time_outer(plant, lmodel, code, gains, extra, ref_args, lo, hi, K, T, q0s))
    assert np.array_equal(a, b)  # the same arithmetic in another order of rollouts: identical states
    for label, sec in (("loop order: rollouts outer (no logging)", s1), ("loop order: time outer (no logging)", s2)):
        rows.append({"what": label, "N": 100, "t_final_s": K * T, "seconds": sec,
                     "rollout_steps_per_s": 100 * K / sec})

    bare = rows[0]["rollout_steps_per_s"]
    report = {"machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                          "cpus": os.cpu_count(), "python": platform.python_version(),
                          "load_average": list(os.getloadavg())},
              "run": f"panda computed torque at {1 / T:g} Hz, RK4 (4 aba + 1 rnea per step), best of {args.repeat}, "
                     "one thread",
              "first_batch_call_s": first_batch_s, "loop_order_compile_s": order_compile_s,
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
