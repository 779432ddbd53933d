"""What the first call of each law costs: a fresh process, an empty numba cache, one short simulate.

For each built-in law (and a user's CompiledLaw from benchmarks/user_laws.py),
a new Python process with ``NUMBA_CACHE_DIR`` pointing at an empty folder runs
one 10 ms ``simulate`` on the Puma 560 and reports the wall time of that call
(numba compiling the loop for the law's parameter layout, the law's step, the
reference's evaluator and the rigid-body kernels they call); a second process
on the same folder reports the call with everything on disk. The README's
first command (``torquelab run`` of the Puma experiment) is timed the same way,
whole. Each law's first call compiles only what that law uses.

    python benchmarks/first_call.py [--json first_call.json] [--laws PD,ComputedTorque]

A figure, not a test: nothing asserts a time.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import subprocess
import sys
import tempfile
import time

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent

LAWS = {
    "PD": "C.PD(kp=100.0, kd=20.0)",
    "PDGravity": "C.PDGravity(r, kp=100.0, kd=20.0)",
    "PID": "C.PID(100.0, 50.0, 20.0, u_max=30.0)",
    "ComputedTorque": "C.ComputedTorque.from_bandwidth(r, 10.0)",
    "ConstantTorque": "C.ConstantTorque(r.gravity_torque(q0))",
    "VoltageDrive(PDGravity)": "C.VoltageDrive(C.PDGravity(r, kp=100.0, kd=20.0), r.actuators)",
    "RobustInverseDynamics": "C.RobustInverseDynamics(r, kp=100.0, kd=20.0, rho=1.0, epsilon=0.1)",
    "PassivityBasedRobust": "C.PassivityBasedRobust(r, lam=5.0, kd=20.0, rho=0.01, epsilon=1.0)",
    "SlotineLi": "C.SlotineLi(r, lam=5.0, kd=20.0, gamma=500.0)",
    "AdaptiveInverseDynamics": "C.AdaptiveInverseDynamics(r, kp=100.0, kd=20.0, gamma=500.0)",
    "TaskSpaceInverseDynamics": "C.TaskSpaceInverseDynamics(r, 100.0, 20.0)",
    "OperationalSpace": "C.OperationalSpace(r, 100.0, 20.0)",
    "a user's CompiledLaw": "UserComputedTorque(r, 100.0, 20.0)",
}

SCRIPT = """
import sys, time
sys.path.insert(0, {here!r})
import numpy as np
import torquelab as tl
from torquelab import control as C
from user_laws import UserComputedTorque
r = tl.robots.load("puma560")
q0 = np.array(r.poses["qn"]) + [0.1, 0.2, -0.1, 0.3, 0.4, 0.2]
law = {law}
if law.reference_kind == "task":
    P = r.kernel().frame_pose(q0, r.frame_id(None))
    ref = tl.trajectory.circle(P[:3, 3] - [0.02, 0.0, 0.0], 0.02, [0.0, 0.0, 1.0], 1.0, rotation=P[:3, :3])
else:
    ref = tl.trajectory.quintic(q0, q0 + 0.05, 0.01)
t0 = time.perf_counter()
res = tl.simulate(r, law, ref, t_final=0.01, q0=q0)
print(time.perf_counter() - t0, res.path)
"""


def run(code: str, cache: str) -> tuple[float, str]:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    seconds, path = out.stdout.split()[-2:]
    return float(seconds), path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", default="first_call.json")
    parser.add_argument("--laws", default=",".join(LAWS))
    args = parser.parse_args()
    rows = []
    for name in args.laws.split(","):
        with tempfile.TemporaryDirectory() as cache:
            code = SCRIPT.format(here=str(HERE), law=LAWS[name])
            cold, path = run(code, cache)
            warm, _ = run(code, cache)
        rows.append({"law": name, "cold_s": cold, "warm_s": warm, "path": path})
        print(f"{name:28s} first call {cold:6.1f} s (empty cache), {warm:5.2f} s (cache on disk), path {path}")
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        command = [sys.executable, "-m", "torquelab.cli.main", "run",
                   str(ROOT / "examples" / "experiments" / "puma560_computed_torque.yaml"), "-o", out + "/run"]
        t0 = time.perf_counter()
        subprocess.run(command, env=env, capture_output=True, check=False)
        readme = time.perf_counter() - t0
    print(f"the README's first torquelab run, whole command, empty cache: {readme:.1f} s")
    report = {"machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version(),
                          "load_average": list(os.getloadavg())},
              "rows": rows, "readme_run_cold_s": readme}
    pathlib.Path(args.json).write_text(json.dumps(report, indent=2))
    print(f"written: {args.json}")


if __name__ == "__main__":
    main()
