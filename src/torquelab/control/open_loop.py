"""Open-loop inputs: a constant torque (zero for a free, unactuated robot)."""

from __future__ import annotations

import numpy as np

from .._validation import check_vector, strict_kwargs
from ._base import Controller

__all__ = ["ConstantTorque"]

_EMPTY = np.zeros(0)


class ConstantTorque(Controller):
    """Open loop: ``u = u0`` whatever the state (``u0 = 0`` lets the robot move freely).

    Parameters
    ----------
    u0 : array_like, shape (n,)
        Joint torques [N m].
    """

    @strict_kwargs
    def __init__(self, u0) -> None:
        u0 = check_vector(u0, "u0")
        if u0.shape[0] == 0:
            raise ValueError("u0: expected one torque per joint, got an empty vector")
        u0.setflags(write=False)
        self.u0 = u0
        self.n = u0.shape[0]
        self.n_states = 0

    def controller(self, t, q, qd, ref, z):
        return self.u0.copy(), _EMPTY

    def __repr__(self) -> str:
        return f"ConstantTorque(u0={self.u0.tolist()})"
