"""``torquelab robots``: list the built-in robots."""

from __future__ import annotations

HELP = "list the built-in robots (name, joints, actuators, named poses)"


def add_arguments(parser) -> None:
    parser.add_argument("name", nargs="?", help="show one robot in detail")


def run(args) -> int:
    from .. import robots

    for name in [args.name] if args.name else robots.names():
        robot = robots.load(name)
        motors = "motors+gears" if robot.actuators is not None else "torque-driven"
        poses = ", ".join(robot.poses) or "-"
        print(f"{name:10s} n={robot.n}  {motors:13s}  poses: {poses}")
        if args.name:
            print(f"  joints: {', '.join(robot.joint_names)}")
            print(f"  tool frame: {robot.tool_frame}")
            print(f"  gravity: {robot.gravity.tolist()} m/s^2")
            print(f"  options: {robots.options(name)}")
    return 0
