"""How much does ``torquelab.simulate`` cost over a bare Pinocchio loop?

A 10 s, 1 kHz closed-loop run on the Panda (7 joints), sampled-data with one
RK4 step per control period, timed through ``simulate`` and through a bare
loop that calls Pinocchio directly with the same law, the same integrator and
the same logging, in one process. Prints the ratio; the target is <= 1.5.

    python benchmarks/simulate_panda.py [--law pd-gravity|computed-torque] [--repeat 3]

This is a figure, not a test: nothing asserts a time.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

import torquelab as tl

T = 1e-3
T_FINAL = 10.0
KP = np.array([600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0])
KD = np.array([50.0, 50.0, 50.0, 20.0, 10.0, 5.0, 2.0])
OMEGA = 20.0  # computed-torque bandwidth [rad/s]


def reference(robot):
    """A smooth periodic motion about the ready pose (sin per joint)."""
    q0 = robot.poses["ready"]
    amp, w = 0.2, 2 * np.pi * 0.5

    class Sine(tl.trajectory.Trajectory):
        n, duration = robot.n, T_FINAL

        def evaluate(self, t):
            s, c = np.sin(w * t), np.cos(w * t)
            return q0 + amp * s, amp * w * c * np.ones(robot.n), -amp * w * w * s * np.ones(robot.n)

    return Sine()


def bare_loop(model, damping, limits, q0, law_name, ref):
    """The same run written directly against Pinocchio (with the robot's joint damping B and torque limits)."""
    data = model.createData()
    limited = bool(np.isfinite(limits).any())
    b = damping
    damped = bool(np.any(b))
    n = model.nv
    K = int(round(T_FINAL / T)) + 1
    q_log, v_log, u_log = np.empty((K, n)), np.empty((K, n)), np.empty((K, n))
    q, v = q0.copy(), np.zeros(n)
    h, h2, h6 = T, T / 2, T / 6
    k0, k1 = OMEGA**2, 2 * OMEGA
    for k in range(K):
        qd_, vd_, ad_ = ref.evaluate(k * T)
        if law_name == "pd-gravity":
            u = -KP * (q - qd_) - KD * (v - vd_) + pin.computeGeneralizedGravity(model, data, q)
        else:
            a = ad_ - k0 * (q - qd_) - k1 * (v - vd_)
            u = pin.rnea(model, data, q, v, a) + b * v if damped else pin.rnea(model, data, q, v, a)
        if limited:
            u = np.minimum(np.maximum(u, -limits), limits)
        q_log[k], v_log[k], u_log[k] = q, v, u
        if k == K - 1:
            break
        if damped:
            a1 = pin.aba(model, data, q, v, u - b * v)
            q2, v2 = q + h2 * v, v + h2 * a1
            a2 = pin.aba(model, data, q2, v2, u - b * v2)
            q3, v3 = q + h2 * v2, v + h2 * a2
            a3 = pin.aba(model, data, q3, v3, u - b * v3)
            q4, v4 = q + h * v3, v + h * a3
            a4 = pin.aba(model, data, q4, v4, u - b * v4)
        else:
            a1 = pin.aba(model, data, q, v, u)
            q2, v2 = q + h2 * v, v + h2 * a1
            a2 = pin.aba(model, data, q2, v2, u)
            q3, v3 = q + h2 * v2, v + h2 * a2
            a3 = pin.aba(model, data, q3, v3, u)
            q4, v4 = q + h * v3, v + h * a3
            a4 = pin.aba(model, data, q4, v4, u)
        q = q + h6 * (v + 2 * (v2 + v3) + v4)
        v = v + h6 * (a1 + 2 * (a2 + a3) + a4)
    return q_log, v_log, u_log


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--law", choices=["pd-gravity", "computed-torque"], default="pd-gravity")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    robot = tl.robots.load("panda")
    if np.any(robot.coulomb):  # the bare loop below models viscous damping only
        robot = tl.robots.load("panda", friction=False)
    model = robot.pinocchio_model()
    ref = reference(robot)
    q0 = robot.poses["ready"].copy()
    if args.law == "pd-gravity":
        law = tl.control.PDGravity(robot, KP, KD)
    else:
        law = tl.control.ComputedTorque.from_bandwidth(robot, OMEGA)

    best_sim = best_bare = np.inf
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        res = tl.simulate(robot, law, ref, t_final=T_FINAL, q0=q0, control_period=T)
        best_sim = min(best_sim, time.perf_counter() - t0)
        t0 = time.perf_counter()
        q_log, _, _ = bare_loop(model, np.diag(robot.damping), robot.torque_limits, q0, args.law, ref)
        best_bare = min(best_bare, time.perf_counter() - t0)
    assert res.success, res.message
    same = np.abs(res.q - q_log).max()
    print(f"panda, {args.law}, {T_FINAL:g} s at {1 / T:g} Hz, RK4, best of {args.repeat}")
    print(f"  bare Pinocchio loop : {best_bare:.3f} s")
    print(f"  torquelab.simulate  : {best_sim:.3f} s")
    print(f"  ratio               : {best_sim / best_bare:.2f}  (target <= 1.5)")
    print(f"  max |q_sim - q_bare|: {same:.1e} rad (the two runs compute the same thing)")


if __name__ == "__main__":
    main()
