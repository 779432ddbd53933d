"""Entry point of the ``torquelab`` command.

Subcommands are the modules ``torquelab.cli.cmd_<name>``; each defines
``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``. A new
module is a new subcommand, with no list to keep in sync.
"""

from __future__ import annotations

import argparse
import importlib
import os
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


# What a user's input can cause (a bad value, a file or folder that is
# missing, unreadable or unwritable): one line on stderr and exit status 2,
# like argparse's own usage errors. Anything else is a bug in torquelab and
# keeps its traceback.
USER_ERRORS = (ValueError, OSError)


def error_message(exc: BaseException) -> str:
    """One line saying what went wrong, for ``torquelab <cmd>: error: <message>``."""
    if isinstance(exc, OSError) and exc.strerror and exc.filename is not None:
        # "[Errno 2] No such file or directory: 'x.yaml'" -> "x.yaml: No such file or directory"
        text = f"{os.fsdecode(exc.filename)}: {exc.strerror}"
        if exc.filename2 is not None:
            text += f" (and {os.fsdecode(exc.filename2)})"
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after ``torquelab``; default ``sys.argv[1:]``.

    Returns
    -------
    int
        0 on success; 2 for a usage error or a user error (a bad value, a
        missing or unwritable file), reported as one line
        ``torquelab <command>: error: <message>`` on stderr.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except USER_ERRORS as exc:
        print(f"torquelab {args.command}: error: {error_message(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
