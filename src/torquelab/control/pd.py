"""Independent-joint PD, and PD with gravity compensation (SHV ch. 8).

Both use the error ``e = q - q_des``.
"""

from __future__ import annotations

import numpy as np

from .._jit import jit
from .._validation import check_diagonal_gain, strict_kwargs
from ..robot import check_robot
from ..robot.compiled import gravity
from ._compiled import CompiledLaw

__all__ = ["PD", "PDGravity", "pd_step", "pd_gravity_step"]


@jit
def pd_step(t, q, qd, ref, z, p, K, u, z_out):
    """u = -Kp (q - q_des) - Kd (qd - qd_des); p = (kp, kd), shape (n,) each."""
    kp, kd = p
    for j in range(q.shape[0]):
        u[j] = -kp[j] * (q[j] - ref[0, j]) - kd[j] * (qd[j] - ref[1, j])


@jit
def pd_gravity_step(t, q, qd, ref, z, p, K, u, z_out):
    """u = -Kp (q - q_des) - Kd (qd - qd_des) + g(q) of the law's model K; p = (kp, kd)."""
    kp, kd = p
    g = K[5][0]
    gravity(K, q, g)
    for j in range(q.shape[0]):
        u[j] = -kp[j] * (q[j] - ref[0, j]) - kd[j] * (qd[j] - ref[1, j]) + g[j]


def _gains(n: int, **gains: np.ndarray) -> tuple[np.ndarray, ...]:
    """Each gain as a C-contiguous (n,) float64 array (a scalar gain broadcast), checked again at the run's start:
    an attribute replaced after construction (``law.kd = ...``) is named when it no longer fits."""
    out = []
    for name, g in gains.items():
        try:
            a = np.asarray(g, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name}: expected a gain per joint (a number or shape ({n},)), got {g!r:.60}") from None
        if a.shape not in ((), (1,), (n,)) or not np.all(np.isfinite(a)):
            raise ValueError(f"{name}: expected a finite gain per joint (a number or shape ({n},)) for {n} joints, got "
                             + (f"shape {a.shape}" if a.shape not in ((), (1,), (n,)) else "a non-finite entry")
                             + " (was it replaced after construction?)")
        out.append(np.ascontiguousarray(np.broadcast_to(a, (n,)), dtype=float))
    return tuple(out)


class PD(CompiledLaw):
    """Independent-joint PD: ``u = -Kp e - Kd edot``, e = q - q_des.

    For a setpoint (qd_des = 0) edot = qd; for a trajectory the reference
    velocity enters through edot = qd - qd_des. With gravity, PD settles at
    an offset: ``Kp e = -g(q)`` (see ``torquelab.analysis.pd_equilibrium``).

    Parameters
    ----------
    kp, kd : float, array_like shape (n,), or diagonal array_like shape (n, n)
        Diagonal gains [N m/rad], [N m s/rad], > 0. A scalar applies to every
        joint; a diagonal matrix (the lecture's K_P, K_D) is taken as its
        diagonal. A matrix with off-diagonal entries is refused: it would
        couple the joints, which this independent-joint law does not do.
    """

    @strict_kwargs
    def __init__(self, kp, kd) -> None:
        self.kp = check_diagonal_gain(kp, "kp")
        self.kd = check_diagonal_gain(kd, "kd")
        sizes = {a.shape[0] for a in (self.kp, self.kd)} - {1}
        if len(sizes) > 1:
            raise ValueError(f"kd: expected the same length as kp ({self.kp.shape[0]}), got {self.kd.shape[0]}")
        self.n = sizes.pop() if sizes else None
        self.n_states = 0
        self.kp.flags.writeable = self.kd.flags.writeable = False

    step = pd_step

    def joint_loop(self, n: int) -> dict:
        """The per-joint loop this law closes, for ``torquelab.analysis.sampling_stability``."""
        kp, kd = _gains(n, kp=self.kp, kd=self.kd)
        return {"kp": kp, "kd": kd,
                "ki": None, "acceleration": False, "model": None}

    @classmethod
    def default_gains(cls, model, q0, *, bandwidth, damping_ratio):
        """``kp = m omega^2``, ``kd = 2 zeta omega m - b`` per joint (``control._defaults.pd_gains``)."""
        from ._defaults import pd_gains

        return pd_gains(model, q0, bandwidth, damping_ratio)

    def lyapunov(self, result, plant):
        """The PD Lyapunov function along a setpoint run (``analysis.pd_lyapunov``), in J; None otherwise."""
        from ..analysis import pd_lyapunov

        try:
            return pd_lyapunov(result, plant, self.parameters(plant.n)[0]), "J"  # scalar gains broadcast
        except ValueError:  # not a setpoint, or no rest point near
            return None

    def parameters(self, n: int) -> tuple:
        """``(kp, kd)``, shape (n,) each (scalar gains broadcast)."""
        return _gains(n, kp=self.kp, kd=self.kd)

    def __repr__(self) -> str:
        return f"PD(kp={self.kp.tolist()}, kd={self.kd.tolist()})"


class PDGravity(CompiledLaw):
    """PD plus gravity compensation: ``u = -Kp e - Kd edot + g(q)``.

    ``g`` comes from the controller's own ``model`` (which may differ from the
    plant). For a setpoint this is the book's law ``-Kp e - Kd qd + g(q)``;
    for a trajectory edot = qd - qd_des adds velocity feed-forward.

    Parameters
    ----------
    model : Robot
        The controller's model of the robot.
    kp, kd : float, array_like shape (n,), or diagonal array_like shape (n, n)
        Diagonal gains [N m/rad], [N m s/rad], > 0 (a diagonal matrix is
        taken as its diagonal, as in :class:`PD`).
    """

    @strict_kwargs
    def __init__(self, model, kp, kd) -> None:
        n = check_robot(model, "model").n
        self.model = model
        self.n = n
        self.kp = check_diagonal_gain(kp, "kp", n)
        self.kd = check_diagonal_gain(kd, "kd", n)
        self.n_states = 0
        self.kp.flags.writeable = self.kd.flags.writeable = False

    step = pd_gravity_step

    def joint_loop(self, n: int) -> dict:
        """The per-joint loop this law closes, for ``torquelab.analysis.sampling_stability``."""
        kp, kd = _gains(n, kp=self.kp, kd=self.kd)
        return {"kp": kp, "kd": kd,
                "ki": None, "acceleration": False, "model": self.model}

    @classmethod
    def default_gains(cls, model, q0, *, bandwidth, damping_ratio):
        """``kp = m omega^2``, ``kd = 2 zeta omega m - b`` per joint (``control._defaults.pd_gains``)."""
        from ._defaults import pd_gains

        return pd_gains(model, q0, bandwidth, damping_ratio)

    def lyapunov(self, result, plant):
        """The PD Lyapunov function along a setpoint run (``analysis.pd_lyapunov``), in J; None otherwise."""
        from ..analysis import pd_lyapunov

        try:
            return pd_lyapunov(result, plant, self.kp, compensation=self.model), "J"
        except ValueError:  # not a setpoint, or no rest point near
            return None

    def parameters(self, n: int) -> tuple:
        """``(kp, kd)``, shape (n,) each."""
        return _gains(n, kp=self.kp, kd=self.kd)

    def __repr__(self) -> str:
        return f"PDGravity(model={self.model.name!r}, kp={self.kp.tolist()}, kd={self.kd.tolist()})"
