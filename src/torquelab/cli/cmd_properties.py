"""``torquelab properties ROBOT``: check the four model properties of the lecture numerically."""

from __future__ import annotations

HELP = "check skew symmetry, passivity, linearity in the parameters and inertia bounds of a built-in robot"


def add_arguments(parser) -> None:
    parser.add_argument("robot", help="a built-in robot (see `torquelab robots`)")
    parser.add_argument("--samples", type=int, default=20, help="random states to check (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random states (default 0)")
    parser.add_argument("--no-actuators", action="store_true", help="the bare arm, for robots that have motors")


def run(args) -> int:
    from .. import robots
    from ..analysis import check_properties

    options = {"actuators": False} if args.no_actuators else {}
    robot = robots.load(args.robot, **options)
    report = check_properties(robot, n_samples=args.samples, seed=args.seed)
    print(report.text)
    return 0 if report.all_hold else 1
