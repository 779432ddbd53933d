"""``torquelab demo``: a newcomer's first run.

Regulates planar2 and puma560 to a setpoint under independent-joint PD and
under PD + gravity compensation, prints what each leaves behind (the offset PD
settles at, predicted from the equilibrium Kp e = -g(q_des + e) beside the
simulated one) and writes plots and results into an output folder.
"""

from __future__ import annotations

import datetime as _dt
import errno
import os

import numpy as np

HELP = "regulate planar2 and puma560 under PD and PD + gravity; print a table, write plots"

# name: (q0, q_des, kp, kd, t_final). Puma gains sized for its reflected
# rotor inertias and back-emf damping (B_22 is about 300 N m s/rad).
CASES = {
    "planar2": ([0.0, 0.0], [np.pi / 4, np.pi / 6], [100.0, 50.0], [20.0, 8.0], 4.0),
    "puma560": (
        [0.0, 0.0, -np.pi / 2, 0.0, 0.0, 0.0],
        [0.3, np.pi / 4, -np.pi * 0.8, 0.2, np.pi / 4, 0.1],
        [1000.0, 2000.0, 1000.0, 100.0, 100.0, 100.0],
        [50.0, 50.0, 30.0, 2.0, 2.0, 2.0],
        2.0,
    ),
}


def add_arguments(parser) -> None:
    parser.add_argument("-o", "--output", metavar="DIR",
                        help="folder for plots and results (default: ./torquelab-demo-<timestamp>)")


def _output_folder(out: str) -> None:
    """Create ``out`` (and its parents) and check that files can be written in it, before any run.

    Raises ``ValueError`` for an existing file, ``OSError`` (naming the
    folder) when it cannot be created or written into.
    """
    if os.path.exists(out) and not os.path.isdir(out):
        raise ValueError(f"--output: expected a folder (existing or new), got {out!r}, which is a file")
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as exc:
        # "Not a directory" when a parent is a file, "Permission denied"...
        raise type(exc)(exc.errno, f"cannot create the --output folder ({exc.strerror})", out) from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise PermissionError(errno.EACCES, "cannot write into the --output folder (Permission denied)", out)


def _fmt(values) -> str:
    return "[" + ", ".join(f"{v: .2e}" for v in values) + "]"


def run(args) -> int:
    from .. import robots, simulate
    from .._io import atomic_write
    from ..analysis import pd_equilibrium
    from ..control import PD, PDGravity
    from ..plot import joint_angles, save_figure
    from ..trajectory import Setpoint

    out = args.output or f"torquelab-demo-{_dt.datetime.now():%Y%m%d-%H%M%S}"
    _output_folder(out)
    lines = []
    header = (f"{'robot':8s} {'law':10s} {'max|e(T)| rad':>13s} {'settle s':>8s} {'saturated':>9s}  "
              "final error e = q - q_des per joint [rad]")
    lines += [header, "-" * len(header)]
    notes = []
    for name, (q0, q_des, kp, kd, t_final) in CASES.items():
        robot = robots.load(name)
        ref = Setpoint(q_des)
        results = {}
        for label, law in (("PD", PD(kp, kd)), ("PD+gravity", PDGravity(robot, kp, kd))):
            res = simulate(robot, law, ref, t_final=t_final, q0=q0)
            if not res.success:
                raise RuntimeError(f"demo run {name}/{label} failed: {res.message}")
            results[label] = res
            res.save(os.path.join(out, f"{name}_{label.replace('+', '_')}.npz"))
            settle = np.nanmax(res.settling_time(0.02))
            sat = "yes" if res.saturated.any() else "no"
            lines.append(f"{name:8s} {label:10s} {np.abs(res.final_error).max():13.2e} {settle:8.3f} {sat:>9s}  "
                         f"{_fmt(res.final_error)}")
        eq = pd_equilibrium(robot, kp, q_des)
        notes.append(f"{name}: PD offset predicted by Kp e = -g(q_des + e): {_fmt(eq.offset)}")
        fig = joint_angles(results, title=f"{name}: PD vs PD + gravity compensation")
        save_figure(fig, os.path.join(out, f"{name}_joint_angles.png"))
    notes.append("saturated = the plant's voltage limits clipped the commanded torque (puma560: |V| <= 40 V);")
    notes.append("settle = time after which every joint stays within 2 % of its move around its final value.")
    lines += [""] + notes
    text = "\n".join(lines)
    print(text)
    atomic_write(os.path.join(out, "summary.txt"), lambda fh: fh.write((text + "\n").encode()))
    print(f"\nplots and results written to {os.path.abspath(out)}/")
    return 0
