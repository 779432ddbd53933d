"""Three symbolic tools beyond the lecture, on small cases.

Run: python examples/symbolic_depth.py

1. Input-state linearizability with two inputs: two flexible joints side by
   side (controllability indices (4, 4), the link angles linearize them), and
   the unicycle, which no static feedback linearizes (G_0 is not involutive).
2. The Puma 560's M, C and g from its DH table, symbolically, compared with
   Pinocchio at a random state.
3. Byrnes-Isidori coordinates: for g = (0, 1, x2) the internal coordinate
   x3 - x2^2/2 has L_g eta = 0, so eta' does not see the input.
"""

from __future__ import annotations

import time

import numpy as np

from torquelab.robot import library
from torquelab.symbolic import ControlAffineSystem, input_state_linearizability, io_linearize, lagrange


def main() -> None:
    two_joints = ControlAffineSystem.from_strings(
        states=[f"x{i}" for i in range(1, 9)], inputs=["u1", "u2"],
        f=["x2", "-sin(x1) - 2*(x1 - x3)", "x4", "4*(x1 - x3)", "x6", "-sin(x5) - 3*(x5 - x7)", "x8", "6*(x5 - x7)"],
        g=[["0", "0"], ["0", "0"], ["0", "0"], ["2", "0"], ["0", "0"], ["0", "0"], ["0", "0"], ["0", "2"]],
        h=["x3", "x7"], name="two_flexible_joints")
    test = input_state_linearizability(two_joints)
    print(f"{two_joints.name}: {test.reason}; outputs {test.outputs}")
    unicycle = ControlAffineSystem.from_strings(states=["px", "py", "th"], inputs=["v", "w"], f=["0", "0", "0"],
                                                g=[["cos(th)", "0"], ["sin(th)", "0"], ["0", "1"]], h=["px", "py"])
    print(f"unicycle: {input_state_linearizability(unicycle).reason}")

    robot = library.puma560(actuators=False)
    start = time.perf_counter()
    fast = lagrange(robot.spec()["source"]["dh"]).lambdify()
    took = time.perf_counter() - start
    q, qd = np.random.default_rng(0).uniform(-1, 1, (2, 6))
    err = max(np.abs(fast.mass_matrix(q) - robot.mass_matrix(q)).max(),
              np.abs(fast.coriolis_matrix(q, qd) - robot.coriolis_matrix(q, qd)).max(),
              np.abs(fast.gravity_torque(q) - robot.gravity_torque(q)).max())
    print(f"puma560: symbolic M, C, g in {took:.1f} s; largest difference from Pinocchio {err:.1e}")

    s = ControlAffineSystem.from_strings(states=["x1", "x2", "x3"], inputs=["u"], f=["-x1", "x3", "-x3 + x1"],
                                         g=["0", "1", "x2"], h=["x2"])
    lin = io_linearize(s)
    print("normal form of x' = (-x1, x3, x1 - x3) + (0, 1, x2) u, y = x2:")
    print(lin.normal_form.text)
    print(lin.internal_dynamics.text)


if __name__ == "__main__":
    main()
