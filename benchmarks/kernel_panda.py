"""How much does Robot.kernel() cost over the bare Pinocchio calls it wraps?

Each fast-layer call on the Panda (7 joints) is timed against the bare
Pinocchio call doing the same work on the same arrays, in one process
(best of ``--repeat`` rounds of ``--number`` calls each). Prints the ratio per
call; the target is <= 1.3. Where the kernel adds the robot's damping or
friction, the bare side does the same NumPy operations.

    python benchmarks/kernel_panda.py [--number 20000] [--repeat 5]

This is a figure, not a test: nothing asserts a time.
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np
import pinocchio as pin

import torquelab as tl


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--number", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--robot", default="panda")
    args = parser.parse_args()

    robot = tl.robots.load(args.robot)
    k = robot.kernel()
    model = robot.pinocchio_model()
    data = model.createData()
    rng = np.random.default_rng(0)
    n = robot.n
    q, v, a = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    u = robot.inverse_dynamics(q, v, a)
    b, fc = np.diag(robot.damping), robot.coulomb
    zero = np.zeros(n)
    fid = robot.frame_id()
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    damped, rubbing = bool(np.any(b)), bool(np.any(fc))

    def bare_inverse():
        tau = pin.rnea(model, data, q, v, a)
        if rubbing:
            return tau + (b * v + fc * np.sign(v))
        return tau + b * v if damped else tau

    def bare_forward():
        if rubbing:
            return pin.aba(model, data, q, v, u - (b * v + fc * np.sign(v)))
        return pin.aba(model, data, q, v, u - b * v) if damped else pin.aba(model, data, q, v, u)

    def bare_kinematics():
        pin.forwardKinematics(model, data, q, v, zero)
        pin.computeJointJacobians(model, data)
        placement = pin.updateFramePlacement(model, data, fid)
        J = pin.getFrameJacobian(model, data, fid, lwa)
        acc = pin.getFrameClassicalAcceleration(model, data, fid, lwa)
        return placement.homogeneous, J, acc.vector

    pairs = {
        "mass (crba)": (lambda: k.mass(q), lambda: pin.crba(model, data, q)),
        "coriolis": (lambda: k.coriolis(q, v), lambda: pin.computeCoriolisMatrix(model, data, q, v)),
        "gravity": (lambda: k.gravity(q), lambda: pin.computeGeneralizedGravity(model, data, q)),
        "inverse (rnea)": (lambda: k.inverse(q, v, a), bare_inverse),
        "forward (aba)": (lambda: k.forward(q, v, u), bare_forward),
        "rigid regressor": (lambda: k.rigid_regressor(q, v, a), lambda: pin.computeJointTorqueRegressor(model, data, q, v, a)),
        "regressor 13n": (lambda: k.regressor(q, v, a), lambda: pin.computeJointTorqueRegressor(model, data, q, v, a)),
        "  vs hstack": (lambda: k.regressor(q, v, a), lambda: np.hstack([
            pin.computeJointTorqueRegressor(model, data, q, v, a), np.diag(a), np.diag(v), np.diag(np.sign(v))])),
        "kinematics": (lambda: k.kinematics(q, v, fid), bare_kinematics),
    }
    print(f"{robot.name}: kernel call vs bare Pinocchio, best of {args.repeat} x {args.number} calls "
          f"(damping {'on' if damped else 'off'}, Coulomb {'on' if rubbing else 'off'})")
    print(f"  {'call':16s} {'bare us':>8s} {'kernel us':>9s} {'ratio':>6s}  (target <= 1.3)")
    for name, (fast, bare) in pairs.items():
        # interleave the two so that machine load hits both alike
        t_fast = t_bare = np.inf
        for _ in range(args.repeat):
            t_bare = min(t_bare, timeit.timeit(bare, number=args.number) / args.number)
            t_fast = min(t_fast, timeit.timeit(fast, number=args.number) / args.number)
        print(f"  {name:16s} {1e6 * t_bare:8.2f} {1e6 * t_fast:9.2f} {t_fast / t_bare:6.2f}")
    print("  (regressor 13n also builds the armature, damping and Coulomb columns, which the bare call lacks;\n"
          "   'vs hstack' times it against the bare call plus the plain NumPy way of adding them)")


if __name__ == "__main__":
    main()
