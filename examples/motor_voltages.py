"""The electromechanical model: a pendulum driven through a geared DC motor.

    python examples/motor_voltages.py [OUTPUT_DIR]

The motor's rotor inertia and back-emf fold into M and B
(M = D + r^2 J_m, B = r^2 (B_m + K_b K_m / R)) and the input is the voltage,
u = r K_m / R V. This script prints the fold-in and shows how a constant
voltage settles the arm where the motor torque balances gravity.
"""

import sys
from pathlib import Path

import numpy as np

import torquelab as tl


def main(out: Path) -> None:
    bare = tl.robots.load("pendulum")
    robot = tl.robots.load("pendulum", actuators=True)
    (motor,) = robot.actuators
    q = robot.poses["down"]
    print(f"link inertia about the joint   D = {bare.mass_matrix(q)[0, 0]:.4f} kg m^2")
    print(f"reflected rotor inertia  r^2 J_m = {motor.reflected_inertia:.4f} kg m^2")
    print(f"M = D + r^2 J_m                  = {robot.mass_matrix(q)[0, 0]:.4f} kg m^2")
    print(f"B = r^2 (B_m + K_b K_m / R)      = {robot.damping[0, 0]:.4f} N m s/rad")
    print(f"u = r K_m / R V                  = {motor.voltage_gain:.3f} N m per volt (limit {robot.torque_limits[0]:.1f} N m)")

    V = 1.5  # volts, held
    u = robot.voltage_to_torque([V])
    res = tl.simulate(robot, tl.control.ConstantTorque(u), tl.trajectory.Setpoint(q), t_final=20.0, q0=q)
    # at rest the motor torque balances gravity: u = g(q) = m g lc cos q
    q_rest = -np.arccos(u[0] / (1.0 * 9.81 * 0.5))
    print(f"{V} V settles the arm at q = {res.q[-1, 0]:.4f} rad; u = g(q) predicts {q_rest:.4f} rad")
    fig = tl.plot.joint_angles(res, title=f"pendulum under a constant {V} V")
    print(f"plot: {tl.plot.save_figure(fig, out / 'motor_voltages.png')}")


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(".")
    out.mkdir(parents=True, exist_ok=True)
    main(out)
