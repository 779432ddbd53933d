"""A robot's named configurations."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = ["Poses"]


class Poses(Mapping):
    """A robot's named configurations: a read-only mapping of name to array (n,).

    Looking up a name it does not have raises a ``KeyError`` that lists the
    names it has.
    """

    def __init__(self, robot_name: str, poses: dict[str, np.ndarray]) -> None:
        self._robot = robot_name
        self._poses = poses

    def __getitem__(self, key: str) -> np.ndarray:
        try:
            return self._poses[key]
        except (KeyError, TypeError):
            raise KeyError(f"poses: robot {self._robot!r} has no pose {key!r}; its poses are {sorted(self._poses)}") from None

    def __iter__(self):
        return iter(self._poses)

    def __len__(self) -> int:
        return len(self._poses)

    def __repr__(self) -> str:
        return f"Poses({sorted(self._poses)})"
