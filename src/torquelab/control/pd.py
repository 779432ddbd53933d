"""Independent-joint PD, and PD with gravity compensation (SHV ch. 8).

Both use the error ``e = q - q_des``.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_gain, strict_kwargs
from ..trajectory import Reference
from ..robot import check_robot
from ._base import Controller

__all__ = ["PD", "PDGravity"]

_EMPTY = np.zeros(0)


class PD(Controller):
    """Independent-joint PD: ``u = -Kp e - Kd edot``, e = q - q_des.

    For a setpoint (qd_des = 0) edot = qd; for a trajectory the reference
    velocity enters through edot = qd - qd_des. With gravity, PD settles at
    an offset: ``Kp e = -g(q)`` (see ``torquelab.analysis.pd_equilibrium``).

    Parameters
    ----------
    kp, kd : float or array_like, shape (n,)
        Diagonal gains [N m/rad], [N m s/rad], > 0. A scalar applies to every joint.
    """

    @strict_kwargs
    def __init__(self, kp, kd) -> None:
        self.kp = check_gain(kp, "kp")
        self.kd = check_gain(kd, "kd")
        sizes = {a.shape[0] for a in (self.kp, self.kd)} - {1}
        if len(sizes) > 1:
            raise ValueError(f"kd: expected the same length as kp ({self.kp.shape[0]}), got {self.kd.shape[0]}")
        self.n = sizes.pop() if sizes else None
        self.n_states = 0
        self.kp.flags.writeable = self.kd.flags.writeable = False

    def controller(self, t, q, qd, ref: Reference, z):
        return -self.kp * (q - ref.q) - self.kd * (qd - ref.qd), _EMPTY

    def __repr__(self) -> str:
        return f"PD(kp={self.kp.tolist()}, kd={self.kd.tolist()})"


class PDGravity(Controller):
    """PD plus gravity compensation: ``u = -Kp e - Kd edot + g(q)``.

    ``g`` comes from the controller's own ``model`` (which may differ from the
    plant). For a setpoint this is the book's law ``-Kp e - Kd qd + g(q)``;
    for a trajectory edot = qd - qd_des adds velocity feed-forward.

    Parameters
    ----------
    model : Robot
        The controller's model of the robot.
    kp, kd : float or array_like, shape (n,)
        Diagonal gains, > 0.
    """

    @strict_kwargs
    def __init__(self, model, kp, kd) -> None:
        n = check_robot(model, "model").n
        self.model = model
        self._kernel = model.kernel()
        self.n = n
        self.kp = check_gain(kp, "kp", n)
        self.kd = check_gain(kd, "kd", n)
        self.n_states = 0
        self.kp.flags.writeable = self.kd.flags.writeable = False

    def controller(self, t, q, qd, ref: Reference, z):
        u = -self.kp * (q - ref.q) - self.kd * (qd - ref.qd) + self._kernel.gravity(q)
        return u, _EMPTY

    def __repr__(self) -> str:
        return f"PDGravity(model={self.model.name!r}, kp={self.kp.tolist()}, kd={self.kd.tolist()})"
