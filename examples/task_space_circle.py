"""Task-space control: ur5 and panda drawing a circle, puma560 through its wrist singularity.

    python examples/task_space_circle.py [OUTPUT_DIR]

1. ur5 draws a 6 cm circle in 1 s with its tool orientation held, under task-space
   inverse dynamics with the geometric Jacobian (rotation-vector error), with the
   analytic one (ZYX Euler-angle error, the lecture's form), and under Khatib's
   operational-space law. The arm starts on the circle at its speed (qd0 from
   J^-1 v), so what is left is the effect of the 1 ms zero-order hold.
2. panda (7 joints) draws the same circle twice: once with the null space only
   damped, once pulled toward an "elbow up" posture. The tool paths agree; the
   joints do not.
3. puma560 keeps its tool orientation while the position moves 30 cm through the
   wrist singularity (q5 = 0): with the plain inverse (damping = 0) the joint
   torques spike; the damped pseudoinverse (damping = 0.05) keeps them bounded
   at the price of a small, brief orientation error. Each run reports its
   smallest singular value and when.

Prints a table and writes three figures.
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import torquelab as tl

T_FINAL = 1.0  # s: one turn of the circle, one pass through the singularity
KP, KD = 400.0, 40.0  # task-space gains [1/s^2, 1/s]: 20 rad/s, critically damped


def circle_for(robot, q0, radius=0.03):
    """A circle in the horizontal plane through the tool's position at q0, orientation held."""
    start = robot.frame_pose(q0)
    center = start[:3, 3] - [radius, 0.0, 0.0]
    return tl.trajectory.circle(center, radius, [0.0, 0.0, 1.0], T_FINAL, rotation=start[:3, :3])


def speed_for(robot, q0, ref):
    """Joint velocities that give the reference's initial tool twist (least squares)."""
    return np.linalg.lstsq(robot.jacobian(q0, kind="geometric"), ref(0.0).velocity, rcond=None)[0]


def row(label, res):
    return (f"{label:44s} {1e3 * res.position_error.max():>10.4f} {np.degrees(res.orientation_error.max()):>10.4f} "
            f"{np.abs(res.u_commanded).max():>11.1f} {res.smallest_singular_value:>9.3g} "
            f"{res.smallest_singular_value_at:>7.3f}")


def main(out: Path) -> None:
    print(f"{'run':44s} {'max|e_p|':>10s} {'max|e_o|':>10s} {'max|u_cmd|':>11s} {'min sigma':>9s} {'at':>7s}")
    print(f"{'':44s} {'[mm]':>10s} {'[deg]':>10s} {'[N m]':>11s} {'':>9s} {'[s]':>7s}")

    ur5 = tl.robots.load("ur5")
    q0 = np.array([0.3, -1.2, 1.5, -1.9, -0.8, 0.4])
    ref = circle_for(ur5, q0)
    qd0 = speed_for(ur5, q0, ref)
    laws = {
        "ur5 TSID geometric": tl.control.TaskSpaceInverseDynamics(ur5, KP, KD),
        "ur5 TSID analytic (ZYX)": tl.control.TaskSpaceInverseDynamics(ur5, KP, KD, jacobian="analytic"),
        "ur5 operational space": tl.control.OperationalSpace(ur5, KP, KD),
    }
    ur5_runs = {label: tl.simulate(ur5, law, ref, t_final=T_FINAL, q0=q0, qd0=qd0) for label, law in laws.items()}
    for label, res in ur5_runs.items():
        print(row(label, res))

    panda = tl.robots.load("panda")
    qp = np.array(panda.poses["ready"], dtype=float)
    ref_p = circle_for(panda, qp)
    qdp = speed_for(panda, qp, ref_p)
    elbow_up = qp + np.array([0.4, 0.0, -0.6, 0.0, 0.3, 0.0, 0.0])
    panda_runs = {
        "panda, null space damped only": tl.simulate(
            panda, tl.control.TaskSpaceInverseDynamics(panda, KP, KD), ref_p, t_final=T_FINAL, q0=qp, qd0=qdp),
        "panda, null space toward elbow up": tl.simulate(
            panda, tl.control.TaskSpaceInverseDynamics(panda, KP, KD, posture=elbow_up, k_posture=50.0), ref_p,
            t_final=T_FINAL, q0=qp, qd0=qdp),
    }
    for label, res in panda_runs.items():
        print(row(label, res))
    free, elbow = panda_runs.values()
    print(f"{'':44s} panda: tool paths differ by {1e3 * np.abs(free.pose[:, :3, 3] - elbow.pose[:, :3, 3]).max():.2g} mm, "
          f"joints by up to {np.abs(free.q - elbow.q).max():.2f} rad")

    puma = tl.robots.load("puma560")
    q_s = np.array([0.0, 0.6, -2.8, 0.0, 0.02, 0.0])  # q5 = 0.02: next to the wrist singularity
    through = puma.frame_pose(q_s)
    A, B = through.copy(), through.copy()
    A[:3, 3] -= [0.15, 0.0, 0.0]
    B[:3, 3] += [0.15, 0.0, 0.0]
    start = puma.inverse_kinematics(A, q_s)
    line = tl.trajectory.line(A, B, T_FINAL)
    puma_runs = {
        f"puma560 wrist, plain inverse": tl.simulate(
            puma, tl.control.TaskSpaceInverseDynamics(puma, 100.0, 20.0, damping=0.0), line, t_final=T_FINAL,
            q0=start.q),
        f"puma560 wrist, damped (0.05)": tl.simulate(
            puma, tl.control.TaskSpaceInverseDynamics(puma, 100.0, 20.0, damping=0.05), line, t_final=T_FINAL,
            q0=start.q),
    }
    for label, res in puma_runs.items():
        print(row(label, res))

    paths = [
        tl.plot.save_figure(tl.plot.task_path(ur5_runs, title="ur5: a 3 cm circle in 1 s, tool orientation held"),
                            out / "task_space_ur5_path.png"),
        tl.plot.save_figure(tl.plot.task_errors({**ur5_runs, **panda_runs}, title="tool errors, 1 ms hold"),
                            out / "task_space_errors.png"),
        tl.plot.save_figure(tl.plot.singular_values(puma_runs, title="puma560 through its wrist singularity"),
                            out / "task_space_puma_sigma.png"),
    ]
    print("figures: " + ", ".join(paths))


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="torquelab-"))
    out.mkdir(parents=True, exist_ok=True)
    main(out)
