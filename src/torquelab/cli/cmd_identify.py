"""``torquelab identify FILE --robot NAME``: physically consistent identification from a recorded log.

FILE is a CSV or Parquet log with the columns ``t``, ``q_<j>``, ``qd_<j>``,
``u_<j>`` (optionally ``qdd_<j>``), ``<j>`` a joint name of the robot or its
1-based index (see :func:`torquelab.analysis.load_log`). Prints the base
parameters (physical fit, least squares, standard error), the residual and how
far the least-squares estimate is from the physical set; with ``--out DIR``
writes ``DIR/identified_robot.json``: the identified robot's spec (rebuild it
with ``Robot.from_spec``) and its parameters by name.
"""

from __future__ import annotations

import errno
import json
import os

HELP = "identify a robot's parameters (physically consistent) from a CSV or Parquet log of t, q, qd, u"

OUT_FILE = "identified_robot.json"
_NAME_WIDTH = 44  # longer base-parameter names are cut (the JSON keeps them whole)


def add_arguments(parser) -> None:
    parser.add_argument("file", help="the log: .csv, .parquet or .pq with columns t, q_<j>, qd_<j>, u_<j>")
    parser.add_argument("--robot", required=True, help="a built-in robot whose kinematics the log is of (the prior)")
    parser.add_argument("--out", default=None, help="folder to write identified_robot.json into (made if missing)")
    parser.add_argument("--smoothing", type=int, default=None,
                        help="Savitzky-Golay window (odd, >= 5 samples) for qd and qdd of noisy logs")
    parser.add_argument("--torque-noise", default=None,
                        help="'estimate' (weights 1/sigma_j from a first fit's residual) or n comma-separated "
                             "standard deviations [N m]; default ordinary least squares")
    parser.add_argument("--held", action="store_true",
                        help="each u was held over its sample period (a sampled-data log): the midpoint rule")
    parser.add_argument("--unconstrained", action="store_true",
                        help="plain least squares (the robot may be missing when it is not physical)")


def _noise(text):
    if text is None or text == "estimate":
        return text
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"--torque-noise: expected 'estimate' or comma-separated numbers, got {text!r}") from None


def _table(fit) -> str:
    header = f"{'base parameter':{_NAME_WIDTH}s} {'physical fit':>13s} {'least squares':>13s} {'std error':>10s}"
    lines = [header, "-" * len(header)]
    for name, c, u, s in zip(fit.base_names, fit.base_parameters, fit.unconstrained_base_parameters,
                             fit.standard_errors):
        short = name if len(name) <= _NAME_WIDTH else name[: _NAME_WIDTH - 3] + "..."
        lines.append(f"{short:{_NAME_WIDTH}s} {c:13.6g} {u:13.6g} {s:10.3g}")
    return "\n".join(lines)


def run(args) -> int:
    from .. import robots
    from .._io import atomic_write
    from ..analysis import identify

    robot = robots.load(args.robot)
    if args.out is not None and os.path.exists(args.out) and not os.path.isdir(args.out):
        raise NotADirectoryError(errno.ENOTDIR, "expected a folder for --out", args.out)
    fit = identify(robot, args.file, smoothing=args.smoothing, torque_noise=_noise(args.torque_noise),
                   physical=not args.unconstrained, held=args.held or None)
    print(_table(fit))
    print()
    print(f"samples {fit.n_samples}, cond(W) {fit.condition_number:.3g}")
    print("residual RMS per joint [N m]: " + " ".join(f"{v:.3g}" for v in fit.residual_rms))
    print(f"relative residual {fit.relative_residual:.3g} (least squares {fit.unconstrained_relative_residual:.3g})")
    if not args.unconstrained:
        physical = "yes" if fit.unconstrained_physical else "no"
        print(f"least-squares estimate physical: {physical}; distance to the physical fit "
              f"{fit.physical_distance:.3g} standard errors (largest shift {fit.largest_shift:.3g})")
    print(fit.message)
    if args.out is not None:
        if fit.robot is None:
            raise ValueError("--out: no physical robot has the least-squares estimate; drop --unconstrained to get "
                             "the nearest physical one")
        os.makedirs(args.out, exist_ok=True)
        record = {
            "robot": fit.robot.spec(),
            "parameters": dict(zip(fit.robot.parameter_names, fit.robot.parameters.tolist())),
            "base_parameters": dict(zip(fit.base_names, fit.base_parameters.tolist())),
            "standard_errors": dict(zip(fit.base_names, fit.standard_errors.tolist())),
            "relative_residual": fit.relative_residual,
            "physical_distance": fit.physical_distance,
            "message": fit.message,
        }
        text = (json.dumps(record, indent=2) + "\n").encode()
        path = os.path.join(args.out, OUT_FILE)
        atomic_write(path, lambda fh: fh.write(text))
        print(f"identified robot written to {os.path.abspath(path)}")
    return 0
