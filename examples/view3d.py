"""Look at the arm move: the UR5 under PD + gravity and under computed torque, in one 3-D page.

    python examples/view3d.py [OUTPUT_DIR]

Both laws move the UR5 (with its visual meshes from example-robot-data) along the
same quintic in 1.5 s. ``tl.plot.view3d`` draws both runs in one animated page,
the computed-torque arm translucent over the PD + gravity one, each with its
tool path; the reference path is the dark grey line. The page is one file that
opens offline in any browser (in Jupyter, ``result.view3d()`` shows it inline).

Writes ``ur5_view3d.html`` and prints the tool's largest distance from its
reference path under each law.
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import torquelab as tl

T_FINAL = 1.5  # s


def main(out: Path) -> None:
    robot = tl.robots.load("ur5")
    q0 = np.array(robot.poses["home"])
    q1 = q0 + [0.8, 0.4, -0.6, 0.3, 0.5, 0.0]
    ref = tl.trajectory.quintic(q0, q1, duration=T_FINAL)
    runs = {
        "PDGravity": tl.simulate(robot, tl.control.PDGravity(robot, 400.0, 40.0), ref, t_final=T_FINAL, q0=q0),
        "ComputedTorque": tl.simulate(robot, tl.control.ComputedTorque(robot, 400.0, 40.0), ref, t_final=T_FINAL,
                                      q0=q0),
    }
    for label, res in runs.items():
        tool = np.array([robot.frame_pose(q)[:3, 3] for q in res.q[::50]])
        goal = np.array([robot.frame_pose(q)[:3, 3] for q in res.q_des[::50]])
        print(f"{label:15s} largest tool distance from its reference: {1e3 * np.linalg.norm(tool - goal, axis=1).max():.2f} mm")
    view = tl.plot.view3d(runs, robot)
    path = view.save(out / "ur5_view3d.html")
    print(f"{view}: {path}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="torquelab-view3d-")))
