"""Write your own law once, as a compiled step, and run it at the built-in laws' speed.

    python examples/compiled_law.py [OUTPUT_DIR]

A :class:`torquelab.control.CompiledLaw` declares a numba function
``step(t, q, qd, ref, z, p, K, u, z_out)`` and the tuple of arrays ``p`` it
reads. Its Python ``controller(...)`` *is* that step, so ``check_controller``,
the general loop and the compiled loop all run the same code; ``simulate``
takes the compiled loop by itself (``Result.path == "fast"``), and
``simulate_batch`` runs it over many plants at once. The kernels of the law's
own model (``torquelab.robot.compiled``: ``inverse``, ``gravity``, ``mass``,
``forward``, ``bias``) are the ones the built-in laws call.

Two laws of this file:

- PD + gravity + acceleration feed-forward through the model's inertia
  diagonal (``u = g + M_ii qdd_des - Kp e - Kd edot``);
- a sliding-mode law with a boundary layer on ``s = edot + lambda e``
  (``u = h(q, qd) - K sat(s / phi)``, h the model's Coriolis, damping,
  friction and gravity torques).
"""

import sys
import time
from pathlib import Path

import numba
import numpy as np

import torquelab as tl
from torquelab.robot.compiled import bias, gravity, mass, scratch


@numba.njit(cache=True)
def pd_ff_step(t, q, qd, ref, z, p, K, u, z_out):
    kp, kd, kff = p
    n = q.shape[0]
    M = np.empty((n, n))
    mass(K, q, M)
    gravity(K, q, u)
    for j in range(n):
        u[j] += -kp[j] * (q[j] - ref[0, j]) - kd[j] * (qd[j] - ref[1, j]) + kff[j] * M[j, j] * ref[2, j]


class PDFeedForward(tl.control.CompiledLaw):
    """u = g(q) + kff M_jj(q) qdd_des - Kp e - Kd edot, on the law's own model."""

    step = pd_ff_step

    def __init__(self, model, kp, kd, kff):
        self.model, self.n = model, model.n
        self.kp, self.kd, self.kff = (np.ascontiguousarray(np.broadcast_to(x, (model.n,)), dtype=float)
                                      for x in (kp, kd, kff))

    def parameters(self, n):
        return (self.kp, self.kd, self.kff)


@numba.njit(cache=True)
def sliding_step(t, q, qd, ref, z, p, K, u, z_out):
    lam, gain, phi = p
    s = scratch(K)[0]
    bias(K, q, qd, u)  # C qd + B qd + f_c + g of the law's model: the motors' back-emf damping included
    for j in range(q.shape[0]):
        s[j] = (qd[j] - ref[1, j]) + lam[j] * (q[j] - ref[0, j])
        x = s[j] / phi[0]
        u[j] -= gain[j] * (x if abs(x) < 1.0 else (1.0 if x > 0 else -1.0))


class SlidingMode(tl.control.CompiledLaw):
    """u = h(q, qd) - K sat(s / phi), s = edot + lambda e (boundary layer phi), h = C qd + B qd + f_c + g."""

    step = sliding_step

    def __init__(self, model, lam, gain, phi):
        self.model, self.n = model, model.n
        self.lam = np.full(model.n, float(lam))
        self.gain = np.ascontiguousarray(gain, dtype=float)
        self.phi = np.array([float(phi)])

    def parameters(self, n):
        return (self.lam, self.gain, self.phi)


def main(out: Path) -> None:
    robot = tl.robots.load("puma560")
    q0, q1 = np.array(robot.poses["qz"]), np.array(robot.poses["qn"])
    ref = tl.trajectory.quintic(q0, q1, 1.5)
    laws = {
        "PD + gravity + feed-forward": PDFeedForward(robot, kp=[800, 1600, 800, 60, 60, 60],
                                                     kd=[60, 80, 40, 3, 3, 3], kff=1.0),
        "sliding mode": SlidingMode(robot, lam=10.0, gain=[100, 200, 100, 10, 10, 10], phi=0.2),
    }
    runs = {}
    for label, law in laws.items():
        tl.control.check_controller(law, robot)  # the same step, called from Python
        t0 = time.perf_counter()
        res = tl.simulate(robot, law, ref, t_final=2.0, q0=q0)
        wall = time.perf_counter() - t0  # the first call compiles the step once (then cached on disk)
        t0 = time.perf_counter()
        res = tl.simulate(robot, law, ref, t_final=2.0, q0=q0)
        again = time.perf_counter() - t0
        runs[label] = res
        print(f"{label:28s} path={res.path}  rms error {res.rms_error.max():.2e} rad  "
              f"({len(res.t) / again:,.0f} samples/s; first call {wall:.1f} s)")
    # many plants at once: the sliding-mode law on the Puma carrying 0 to 3 kg
    plants = [robot.with_payload(m) for m in np.linspace(0.0, 3.0, 8)]
    batch = tl.sim.simulate_batch(plants, laws["sliding mode"], ref, q0s=np.tile(q0, (8, 1)), t_final=2.0,
                                  keep="metrics")
    print("sliding mode with a 0-3 kg payload: worst rms error per run [rad]",
          np.array2string(batch.rms_error.max(axis=1), precision=4))
    fig = tl.plot.joint_angles(runs, title="Puma 560: two laws of this file on the compiled loop")
    print(f"plot: {tl.plot.save_figure(fig, out / 'compiled_law.png')}")


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(".")
    out.mkdir(parents=True, exist_ok=True)
    main(out)
