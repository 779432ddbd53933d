"""How long symbolic.lagrange takes for 3 to 6 joints, and how far its numbers are from Pinocchio.

For the Puma 560 (the bare arm, standard DH) and random arms of 3-6 joints,
one process times ``lagrange(table)`` (the exact path up to 3 joints, the
Jacobian path beyond) and ``model.lambdify()``, then the largest error of
M, C and g against the Robot built by ``from_dh`` on the same table at 20
random states, relative to the largest entry.

    python benchmarks/symbolic_lagrange.py [--json symbolic_lagrange.json]

A figure, not a test: nothing asserts a time.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from torquelab.robot import DHLink, from_dh, library
from torquelab.symbolic import lagrange


def random_table(rng: np.random.Generator, n: int) -> list:
    rows = []
    for _ in range(n):
        A = rng.normal(size=(3, 3))
        rows.append(DHLink(a=rng.uniform(-0.8, 0.8), alpha=rng.choice([0.0, np.pi / 2, -np.pi / 2, rng.uniform(-3, 3)]),
                           d=rng.uniform(-0.5, 0.5), offset=rng.uniform(-1, 1), mass=rng.uniform(0.5, 3.0),
                           com=rng.uniform(-0.4, 0.4, 3), inertia=0.1 * A @ A.T))
    return rows


def measure(name: str, table: list, robot, rng: np.random.Generator) -> dict:
    t0 = time.perf_counter()
    model = lagrange(table)
    t1 = time.perf_counter()
    fast = model.lambdify()
    t2 = time.perf_counter()
    n = len(table)
    err = 0.0
    for _ in range(20):
        q, qd = rng.uniform(-np.pi, np.pi, n), rng.uniform(-2, 2, n)
        for got, want in ((fast.mass_matrix(q), robot.mass_matrix(q)),
                          (fast.coriolis_matrix(q, qd), robot.coriolis_matrix(q, qd)),
                          (fast.gravity_torque(q), robot.gravity_torque(q))):
            err = max(err, float(np.abs(got - want).max() / max(np.abs(want).max(), 1.0)))
    return {"arm": name, "joints": n, "path": "exact" if model.simplified else "jacobian",
            "definitions": len(model.definitions), "lagrange_s": round(t1 - t0, 3),
            "lambdify_s": round(t2 - t1, 3), "max_rel_error": err}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="write the rows to this file")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    rows = []
    puma = library.puma560(actuators=False)
    rows.append(measure("puma560", puma.spec()["source"]["dh"], puma, rng))
    for n in (3, 4, 5, 6):
        table = random_table(rng, n)
        rows.append(measure(f"random-{n}", table, from_dh(table), rng))
    for r in rows:
        print(f"{r['arm']:>10} n={r['joints']} {r['path']:>8}: lagrange {r['lagrange_s']:6.2f} s, "
              f"lambdify {r['lambdify_s']:6.2f} s, max relative error vs Pinocchio {r['max_rel_error']:.1e}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"machine": platform.platform(), "rows": rows}, fh, indent=2)


if __name__ == "__main__":
    main()
