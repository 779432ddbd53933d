"""Open-loop inputs: a constant torque (zero for a free, unactuated robot)."""

from __future__ import annotations

import numpy as np

from .._jit import jit
from .._validation import check_vector, strict_kwargs
from ._compiled import CompiledLaw

__all__ = ["ConstantTorque", "constant_step"]


@jit
def constant_step(t, q, qd, ref, z, p, K, u, z_out):
    """u = u0; p = (u0,)."""
    u0 = p[0]
    for j in range(u0.shape[0]):
        u[j] = u0[j]


class ConstantTorque(CompiledLaw):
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

    step = constant_step

    @classmethod
    def default_gains(cls, model, q0, *, bandwidth, damping_ratio):
        """``u0 = g(q0)`` of the model: with an exact model the arm stays at q0 (the bandwidth is not used)."""
        from ._defaults import checked

        model, q0, *_ = checked(model, q0, bandwidth, damping_ratio)
        return {"u0": model.gravity_torque(q0).tolist()}

    def parameters(self, n: int) -> tuple:
        """``(u0,)``, shape (n,)."""
        return (self.u0,)

    def __repr__(self) -> str:
        return f"ConstantTorque(u0={self.u0.tolist()})"
