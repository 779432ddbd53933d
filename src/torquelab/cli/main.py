"""Entry point of the ``torquelab`` command.

Subcommands are the modules ``torquelab.cli.cmd_<name>``; each defines
``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``. A new
module is a new subcommand, with no list to keep in sync.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from .. import __version__

PREFIX = "cmd_"


def _commands() -> dict[str, object]:
    package = importlib.import_module(__package__)
    found = {}
    for info in sorted(pkgutil.iter_modules(package.__path__), key=lambda i: i.name):
        if info.name.startswith(PREFIX):
            found[info.name[len(PREFIX):].replace("_", "-")] = importlib.import_module(f"{__package__}.{info.name}")
    return found


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``torquelab`` command."""
    parser = argparse.ArgumentParser(
        prog="torquelab",
        description="Model-based control of robot manipulators: build a robot, pick a control law, "
        "simulate the closed loop and see how well it tracks.",
    )
    parser.add_argument("--version", action="version", version=f"torquelab {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in _commands().items():
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except (ValueError, FileNotFoundError) as exc:
        print(f"torquelab {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
