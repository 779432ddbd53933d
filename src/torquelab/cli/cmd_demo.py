"""``torquelab demo``: a newcomer's first run, a thin wrapper over two shipped experiments.

Regulates planar2 and puma560 to a setpoint under independent-joint PD and
under PD + gravity compensation (the experiment files ``demo_planar2.yaml``
and ``demo_puma560.yaml`` shipped in ``torquelab/experiment/shipped/``),
prints what each leaves behind (the offset PD settles at, predicted from the
equilibrium Kp e = -g(q_des + e) beside the simulated one) and writes plots
and results into an output folder.
"""

from __future__ import annotations

import datetime as _dt
import errno
import os

import numpy as np

HELP = "regulate planar2 and puma560 under PD and PD + gravity; print a table, write plots"

# The shipped experiments the demo runs (package data of torquelab.experiment):
# each compares PD and PD + gravity compensation on one robot at a setpoint.
EXPERIMENTS = ("demo_planar2.yaml", "demo_puma560.yaml")


def experiment_path(name: str) -> str:
    """The path of a shipped experiment file."""
    from importlib import resources

    return str(resources.files("torquelab.experiment").joinpath("shipped", name))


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
    from .._io import atomic_write
    from ..analysis import pd_equilibrium, settling_time
    from ..experiment import build, load
    from ..experiment._run import simulate_built
    from ..plot import joint_angles, save_figure

    out = args.output or f"torquelab-demo-{_dt.datetime.now():%Y%m%d-%H%M%S}"
    _output_folder(out)
    lines = []
    header = (f"{'robot':8s} {'law':10s} {'max|e(T)| rad':>13s} {'settle s':>8s} {'saturated':>9s}  "
              "final error e = q - q_des per joint [rad]")
    lines += [header, "-" * len(header)]
    notes = []
    for file in EXPERIMENTS:
        path = experiment_path(file)
        ex, _ = load(path)
        results = {}
        pd_gain = None
        for block in ex.compare:
            built = build(ex, source=path, source_dir=os.path.dirname(path), controller=block)
            res = simulate_built(built)
            label = built.label
            if not res.success:
                raise RuntimeError(f"demo run {ex.name}/{label} failed: {res.message}")
            results[label] = res
            if block.name == "PD":
                pd_gain, robot, q_des = built.law.kp, built.plant, built.reference(0.0).q
            res.save(os.path.join(out, f"{ex.name}_{label.replace('+', '_')}.npz"))
            settle = np.nanmax(settling_time(res, tolerance=0.02))
            sat = "yes" if res.saturated.any() else "no"
            lines.append(f"{ex.name:8s} {label:10s} {np.abs(res.final_error).max():13.2e} {settle:8.3f} {sat:>9s}  "
                         f"{_fmt(res.final_error)}")
        eq = pd_equilibrium(robot, pd_gain, q_des)
        notes.append(f"{ex.name}: PD offset predicted by Kp e = -g(q_des + e): {_fmt(eq.offset)}")
        fig = joint_angles(results, title=f"{ex.name}: PD vs PD + gravity compensation")
        save_figure(fig, os.path.join(out, f"{ex.name}_joint_angles.png"))
    notes.append("saturated = the plant's voltage limits clipped the commanded torque (puma560: |V| <= 40 V);")
    notes.append("settle = time after which every joint stays within 2 % of its move around its final value "
                 "(analysis.settling_time).")
    notes.append("The runs are the shipped experiments " + ", ".join(EXPERIMENTS) + " (torquelab compare runs "
                 "any such file).")
    lines += [""] + notes
    text = "\n".join(lines)
    print(text)
    atomic_write(os.path.join(out, "summary.txt"), lambda fh: fh.write((text + "\n").encode()))
    print(f"\nplots and results written to {os.path.abspath(out)}/")
    return 0
