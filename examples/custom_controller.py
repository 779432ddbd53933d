"""Plug in your own control law, check it, and run it beside a built-in one.

    python examples/custom_controller.py [OUTPUT_DIR]

A controller is a constant object with ``n_states``, ``initial_state()`` and
``controller(t, q, qd, ref, z) -> (u, z_dot)``. Anything that changes during
the run (here: an integral of the error) lives in ``z``, which the simulator
integrates, never in an attribute.
"""

import sys
from pathlib import Path

import numpy as np

import torquelab as tl


class PDPlusIntegral(tl.control.Controller):
    """u = -Kp e - Kd edot - Ki int(e) + a constant guess of the gravity load."""

    def __init__(self, n, kp, kd, ki):
        self.n, self.n_states = n, n  # the integral of e is the state
        self.kp, self.kd, self.ki = kp, kd, ki

    def controller(self, t, q, qd, ref, z):
        e = q - ref.q
        u = -self.kp * e - self.kd * (qd - ref.qd) - self.ki * z
        return u, e  # z_dot = e


def main(out: Path) -> None:
    robot = tl.robots.load("planar2")
    mine = PDPlusIntegral(robot.n, kp=np.array([100.0, 50.0]), kd=np.array([20.0, 8.0]), ki=np.array([150.0, 60.0]))
    tl.control.check_controller(mine, robot)  # shapes, finiteness, determinism, no mutation

    ref = tl.trajectory.Setpoint([np.pi / 4, np.pi / 6])
    runs = {
        "PD": tl.simulate(robot, tl.control.PD([100.0, 50.0], [20.0, 8.0]), ref, t_final=6.0, q0=[0.0, 0.0]),
        "mine (PD + integral)": tl.simulate(robot, mine, ref, t_final=6.0, q0=[0.0, 0.0]),
    }
    for label, res in runs.items():
        print(f"{label:22s} final error {np.array2string(res.final_error, precision=5)}  ({res.message})")
    fig = tl.plot.joint_angles(runs, title="planar2: PD leaves an offset, the integral removes it")
    path = tl.plot.save_figure(fig, out / "custom_controller.png")
    print(f"plot: {path}")


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(".")
    out.mkdir(parents=True, exist_ok=True)
    main(out)
