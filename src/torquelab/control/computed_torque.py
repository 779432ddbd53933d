"""Joint-space inverse dynamics (computed torque), SHV section 8.3.

Inner loop: with the controller's own model,

    u = M(q) a_q + C(q, qd) qd + B qd + f_c(qd) + g(q) = model.inverse_dynamics(q, qd, a_q)

cancels everything the model has (friction included; the lecture's version
drops B because it starts from the undamped arm). If the model is exact the
closed loop is ``qdd = a_q``. Outer loop, with ``e = q - q_des``:

    a_q = qdd_des - K0 e - K1 edot

so that ``e'' + K1 e' + K0 e = 0``: n decoupled second-order systems, stable
for any diagonal K0, K1 > 0; and for symmetric positive definite matrices
K0, K1 that couple the joints (``V = 1/2 e'^T e' + 1/2 e^T K0 e`` has
``Vdot = -e'^T K1 e' <= 0``, and LaSalle's principle gives e -> 0).
"""

from __future__ import annotations

import numpy as np

from .._jit import jit
from .._validation import check_gain, check_joint_gain, strict_kwargs
from ..robot import check_robot
from ..robot.compiled import inverse
from ._compiled import CompiledLaw
from .pd import _gains, _per_joint, pd_into

__all__ = ["ComputedTorque", "computed_torque_step"]


@jit
def computed_torque_step(t, q, qd, ref, z, p, K, u, z_out):
    """u = inverse dynamics of the law's model at a_q = qdd_des - K0 e - K1 edot; p = (K0, K1), shape (n, n) each."""
    kp, kd = p
    a_q = K[5][0]
    pd_into(q, qd, ref, kp, kd, ref[2], a_q)
    inverse(K, q, qd, a_q, u)


def _check_model(model) -> int:
    return check_robot(model, "model").n


class ComputedTorque(CompiledLaw):
    """Joint-space inverse dynamics: ``u = model.inverse_dynamics(q, qd, qdd_des - K0 e - K1 edot)``.

    Parameters
    ----------
    model : Robot
        The controller's model of the robot (may differ from the plant: model
        mismatch). Its number of joints fixes ``n``; the simulator refuses a
        plant with another number of joints before the run starts.
    kp : float, array_like shape (n,), or array_like shape (n, n)
        K0, position gain [1/s^2]: one per joint, > 0 (a diagonal matrix is
        taken as its diagonal), or a symmetric positive definite matrix.
    kd : float, array_like shape (n,), or array_like shape (n, n)
        K1, velocity gain [1/s]: one per joint, > 0, or a symmetric positive
        definite matrix.

    Notes
    -----
    The gains multiply accelerations, not torques: they are the same numbers
    for any robot. With an exact model the error of each joint obeys
    ``e'' + K1 e' + K0 e = 0`` (natural frequency ``sqrt(K0)``, damping ratio
    ``K1 / (2 sqrt(K0))``); see :meth:`from_bandwidth`.
    """

    @strict_kwargs
    def __init__(self, model, kp, kd) -> None:
        n = _check_model(model)
        self.model = model
        self.n = n
        self.n_states = 0
        self.kp = check_joint_gain(kp, "kp", n)
        self.kd = check_joint_gain(kd, "kd", n)
        self.kp.setflags(write=False)
        self.kd.setflags(write=False)

    @classmethod
    @strict_kwargs
    def from_bandwidth(cls, model, omega, zeta=1.0) -> "ComputedTorque":
        """Computed torque tuned by natural frequency and damping ratio.

        ``K0 = omega^2`` and ``K1 = 2 zeta omega`` per joint, so the error
        obeys ``e'' + 2 zeta omega e' + omega^2 e = 0``. ``zeta = 1`` (the
        default) is the book's choice, critical damping: the fastest response
        without overshoot (SHV section 8.3, the tuning rule around eq. (8.28)-(8.29);
        the lecture points to eq. (8.28)). From a setpoint error ``e0`` at
        rest it gives ``e(t) = e0 (1 + omega t) exp(-omega t)``.

        Parameters
        ----------
        model : Robot
            The controller's model.
        omega : float or array_like, shape (n,)
            Natural frequency per joint [rad/s], > 0.
        zeta : float or array_like, shape (n,)
            Damping ratio per joint, > 0. Default 1.

        Returns
        -------
        ComputedTorque
        """
        n = _check_model(model)
        omega = check_gain(omega, "omega", n)
        zeta = check_gain(zeta, "zeta", n)
        with np.errstate(over="ignore"):
            kp, kd = omega**2, 2.0 * zeta * omega
        for name, value, gain in (("omega", omega, kp), ("zeta", zeta, kd)):
            if not np.all(np.isfinite(gain)):
                raise ValueError(f"{name}: the gains K0 = omega^2, K1 = 2 zeta omega overflow for {name} = "
                                 f"{value.tolist()}; expected a smaller {name}")
        return cls(model, kp, kd)

    @property
    def omega(self) -> np.ndarray | None:
        """Natural frequency sqrt(K0) of each joint's error [rad/s], shape (n,) (None for coupled gains)."""
        return None if self.kp.ndim == 2 or self.kd.ndim == 2 else np.sqrt(self.kp)

    @property
    def zeta(self) -> np.ndarray | None:
        """Damping ratio K1 / (2 sqrt(K0)) of each joint's error, shape (n,) (None for coupled gains)."""
        return None if self.kp.ndim == 2 or self.kd.ndim == 2 else self.kd / (2.0 * np.sqrt(self.kp))

    step = computed_torque_step

    def joint_loop(self, n: int) -> dict | None:
        """The per-joint loop this law closes, for ``torquelab.analysis.sampling_stability`` (None: coupled gains)."""
        gains = _per_joint(n, kp=self.kp, kd=self.kd)
        if gains is None:
            return None
        kp, kd = gains
        return {"kp": kp, "kd": kd,
                "ki": None, "acceleration": True, "model": self.model}

    @classmethod
    def default_gains(cls, model, q0, *, bandwidth, damping_ratio):
        """``K0 = omega^2``, ``K1 = 2 zeta omega`` (as :meth:`from_bandwidth`)."""
        from ._defaults import acceleration_gains

        return acceleration_gains(_check_model(model), bandwidth, damping_ratio)

    def lyapunov(self, result, plant):
        """``V = x'Px`` of the error system along the run (``analysis.computed_torque_lyapunov``)."""
        from ..analysis import computed_torque_lyapunov

        try:
            return computed_torque_lyapunov(result, self.kp, self.kd, plant=plant), "x'Px, x = [e; de/dt]"
        except ValueError:
            return None

    def parameters(self, n: int) -> tuple:
        """``(K0, K1)``, shape (n, n) each (one gain per joint: diagonal)."""
        return _gains(n, kp=self.kp, kd=self.kd)

    def __repr__(self) -> str:
        return f"ComputedTorque(model={self.model.name!r}, kp={self.kp.tolist()}, kd={self.kd.tolist()})"
