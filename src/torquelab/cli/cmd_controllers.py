"""``torquelab controllers``: list the control laws torquelab ships."""

from __future__ import annotations

HELP = "list the control laws in torquelab.control"


def add_arguments(parser) -> None:
    pass


def run(args) -> int:
    from ..control import available

    for name, cls in available().items():
        doc = (cls.__doc__ or "").strip().splitlines()
        print(f"{name:18s} {doc[0] if doc else ''}")
    return 0
