"""``torquelab robots``: list the built-in robots."""

from __future__ import annotations

import numpy as np

HELP = "list the built-in robots (name, joints, actuators, torque limits, damping, named poses)"


def add_arguments(parser) -> None:
    parser.add_argument("name", nargs="?", help="show one robot in detail")


def _numbers(values: np.ndarray) -> str:
    """Per-joint numbers as one short line ('-' for none, 'inf' for no limit)."""
    if values.size == 0:
        return "-"
    if np.all(values == values[0]):
        return f"{values[0]:.4g} on every joint"
    return " ".join(f"{v:.4g}" for v in values)


def _limit_text(robot) -> str:
    limits = np.asarray(robot.torque_limits)
    if not np.any(np.isfinite(limits)):
        return "none"
    kinds = sorted(set(k for k in robot.torque_limit_kinds if k != "none"))
    return f"{_numbers(limits)} ({', '.join(kinds)})"


def run(args) -> int:
    from .. import robots

    for name in [args.name] if args.name else robots.names():
        robot = robots.load(name)
        motors = "motors+gears" if robot.actuators is not None else "torque-driven"
        poses = ", ".join(robot.poses) or "-"
        print(f"{name:10s} n={robot.n}  {motors:13s}  poses: {poses}")
        print(f"  torque limits [N m]: {_limit_text(robot)}")
        damping = np.diag(robot.damping)
        print(f"  damping B [N m s/rad]: {_numbers(damping) if np.any(damping) else 'none'}")
        if args.name:
            print(f"  joints: {', '.join(robot.joint_names)}")
            speed = robot.velocity_limits
            print(f"  velocity limits [rad/s or m/s]: {_numbers(speed) if np.any(np.isfinite(speed)) else 'none'}")
            print(f"  Coulomb friction [N m]: {_numbers(robot.coulomb) if np.any(robot.coulomb) else 'none'}")
            print(f"  tool frame: {robot.tool_frame}")
            print(f"  gravity: {robot.gravity.tolist()} m/s^2")
            print(f"  options: {robots.options(name)}")
    return 0
