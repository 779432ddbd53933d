"""PD, and PD with gravity compensation (SHV ch. 8).

Both use the error ``e = q - q_des``. The gains are one per joint (the
independent-joint laws of the lecture) or, as the lecture's Lyapunov argument
allows, symmetric positive definite matrices K_P, K_D that couple the joints:
``V = 1/2 qd'M qd + 1/2 e'K_P e (+ P(q))`` has ``Vdot = -qd'(K_D + B) qd``
for any SPD K_P and positive semi-definite K_D. The compiled steps take the
matrices (diagonal for one gain per joint: the same arithmetic to the bit).
"""

from __future__ import annotations

import numpy as np

from .._jit import jit
from .._validation import check_joint_gain, gain_matrix, strict_kwargs
from ..robot import check_robot
from ..robot.compiled import gravity
from ._compiled import CompiledLaw

__all__ = ["PD", "PDGravity", "pd_step", "pd_gravity_step"]


@jit
def pd_into(q, qd, ref, kp, kd, start, u):
    """u = start - Kp (q - q_des) - Kd (qd - qd_des), Kp and Kd (n, n): row i subtracts its Kp terms, then its Kd
    terms (for diagonal gains exactly ``start_i - kp_i e_i - kd_i edot_i``: the zeros subtract nothing)."""
    n = q.shape[0]
    for i in range(n):
        acc = start[i]
        for j in range(n):
            acc = acc - kp[i, j] * (q[j] - ref[0, j])
        for j in range(n):
            acc = acc - kd[i, j] * (qd[j] - ref[1, j])
        u[i] = acc


@jit
def pd_step(t, q, qd, ref, z, p, K, u, z_out):
    """u = -Kp (q - q_des) - Kd (qd - qd_des); p = (Kp, Kd), shape (n, n) each."""
    kp, kd = p
    zero = K[5][0]
    for j in range(q.shape[0]):
        zero[j] = 0.0
    pd_into(q, qd, ref, kp, kd, zero, u)


@jit
def pd_gravity_step(t, q, qd, ref, z, p, K, u, z_out):
    """u = -Kp (q - q_des) - Kd (qd - qd_des) + g(q) of the law's model K; p = (Kp, Kd), shape (n, n) each."""
    kp, kd = p
    g, zero = K[5][0], K[5][1]
    gravity(K, q, g)
    for j in range(q.shape[0]):
        zero[j] = 0.0
    pd_into(q, qd, ref, kp, kd, zero, u)
    for j in range(q.shape[0]):
        u[j] = u[j] + g[j]


def _gains(n: int, **gains: np.ndarray) -> tuple[np.ndarray, ...]:
    """Each gain as a C-contiguous (n, n) float64 matrix (a scalar or a vector: diagonal), checked again at the run's
    start: an attribute replaced after construction (``law.kd = ...``) is named when it no longer fits."""
    out = []
    for name, g in gains.items():
        try:
            a = np.asarray(g, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name}: expected a gain per joint (a number or shape ({n},)), got {g!r:.60}") from None
        if a.shape not in ((), (1,), (n,), (n, n)) or not np.all(np.isfinite(a)):
            raise ValueError(f"{name}: expected a finite gain per joint (a number, shape ({n},) or ({n}, {n})) for "
                             f"{n} joints, got "
                             + (f"shape {a.shape}" if a.shape not in ((), (1,), (n,), (n, n)) else "a non-finite entry")
                             + " (was it replaced after construction?)")
        out.append(np.ascontiguousarray(gain_matrix(a, n)))
    return tuple(out)


def _per_joint(n: int, **gains: np.ndarray) -> tuple[np.ndarray, ...] | None:
    """The gains as (n,) vectors when every one is one gain per joint, else None (coupled gains)."""
    if any(np.ndim(g) == 2 for g in gains.values()):
        return None
    return tuple(np.diag(m).copy() for m in _gains(n, **gains))


class PD(CompiledLaw):
    """Independent-joint PD: ``u = -Kp e - Kd edot``, e = q - q_des.

    For a setpoint (qd_des = 0) edot = qd; for a trajectory the reference
    velocity enters through edot = qd - qd_des. With gravity, PD settles at
    an offset: ``Kp e = -g(q)`` (see ``torquelab.analysis.pd_equilibrium``).

    Parameters
    ----------
    kp, kd : float, array_like shape (n,), or array_like shape (n, n)
        Gains [N m/rad], [N m s/rad]: one per joint, > 0 (a scalar applies to
        every joint; a diagonal matrix, the lecture's K_P, K_D, is taken as
        its diagonal), or a symmetric positive definite matrix that couples
        the joints (the Lyapunov argument holds for any SPD K_P, K_D; the
        per-joint analyses, ``analysis.sampling_stability`` and the default
        gains, are for one gain per joint).
    """

    @strict_kwargs
    def __init__(self, kp, kd) -> None:
        self.kp = check_joint_gain(kp, "kp")
        self.kd = check_joint_gain(kd, "kd")
        sizes = {a.shape[0] for a in (self.kp, self.kd)} - {1}
        if len(sizes) > 1:
            raise ValueError(f"kd: expected the same length as kp ({self.kp.shape[0]}), got {self.kd.shape[0]}")
        self.n = sizes.pop() if sizes else None
        self.n_states = 0
        self.kp.flags.writeable = self.kd.flags.writeable = False

    step = pd_step

    def joint_loop(self, n: int) -> dict | None:
        """The per-joint loop this law closes, for ``torquelab.analysis.sampling_stability`` (None: coupled gains)."""
        gains = _per_joint(n, kp=self.kp, kd=self.kd)
        if gains is None:
            return None
        return {"kp": gains[0], "kd": gains[1], "ki": None, "acceleration": False, "model": None}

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
        """``(Kp, Kd)``, shape (n, n) each (one gain per joint: diagonal)."""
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
    kp, kd : float, array_like shape (n,), or array_like shape (n, n)
        Gains [N m/rad], [N m s/rad]: one per joint or symmetric positive
        definite matrices, as in :class:`PD`.
    """

    @strict_kwargs
    def __init__(self, model, kp, kd) -> None:
        n = check_robot(model, "model").n
        self.model = model
        self.n = n
        self.kp = check_joint_gain(kp, "kp", n)
        self.kd = check_joint_gain(kd, "kd", n)
        self.n_states = 0
        self.kp.flags.writeable = self.kd.flags.writeable = False

    step = pd_gravity_step

    def joint_loop(self, n: int) -> dict | None:
        """The per-joint loop this law closes, for ``torquelab.analysis.sampling_stability`` (None: coupled gains)."""
        gains = _per_joint(n, kp=self.kp, kd=self.kd)
        if gains is None:
            return None
        return {"kp": gains[0], "kd": gains[1], "ki": None, "acceleration": False, "model": self.model}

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
        """``(Kp, Kd)``, shape (n, n) each (one gain per joint: diagonal)."""
        return _gains(n, kp=self.kp, kd=self.kd)

    def __repr__(self) -> str:
        return f"PDGravity(model={self.model.name!r}, kp={self.kp.tolist()}, kd={self.kd.tolist()})"
