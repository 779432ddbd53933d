"""Robust control on a wrong model: Spong's robust inverse dynamics and the passivity-based robust law (SHV 8.4-8.5).

Both laws are built on the controller's own model (``model``), which may be
wrong; e = q - q_des throughout.

**Robust inverse dynamics.** ``u = M_hat(q) a + N_hat(q, qd)`` with the outer
loop ``a = qdd_des - Kp e - Kd edot + delta_a``. On the true plant
``qdd = a + eta``, where ``eta = M^-1 (M_hat - M) a + M^-1 (N_hat - N)`` is the
model's error in acceleration. With x = [e; edot], ``A = [[0, I], [-Kp, -Kd]]``,
``B = [0; I]``: ``xdot = A x + B (delta_a + eta)``. P solves
``A' P + P A = -Q`` and, with ``w = B' P x``,

    delta_a = -rho w / |w|   (|w| > epsilon),    -rho w / epsilon   (|w| <= epsilon).

If ``|eta| <= rho`` along the run, ``V = x' P x`` has
``Vdot = -x'Qx + 2 w'(eta + delta_a)``: outside the boundary layer
``2 w'(eta + delta_a) <= 2 |w| (|eta| - rho) <= 0``; inside it
``2 |w| rho - 2 rho |w|^2 / epsilon <= rho epsilon / 2`` (largest at
``|w| = epsilon / 2``). So Vdot < 0 wherever ``lambda_min(Q) |x|^2 > rho epsilon / 2``,
and x ends inside ``|x| <= sqrt(lambda_max(P) / lambda_min(P)) sqrt(rho epsilon / (2 lambda_min(Q)))``
(:meth:`RobustInverseDynamics.ultimate_bound`). ``epsilon = 0`` is the pure
switching law of the book: x -> 0 in theory, a chattering torque in practice.

**Passivity-based robust.** With ``v = qd_des - Lambda e``, ``r = qd - v = edot + Lambda e``,
``u = Y(q, qd, v, vdot) (theta_0 + delta_theta) - K r`` and, with ``w = Y' r``,

    delta_theta = -rho w / |w|   (|w| > epsilon),    -rho w / epsilon   (|w| <= epsilon),

where theta_0 are the model's parameters and ``rho >= |theta_0 - theta|``.
The plant gives ``M rdot + C r + B r + K r = Y (theta_0 - theta + delta_theta)``,
so ``V = 1/2 r' M r + e' Lambda K e`` has
``Vdot = -edot' K edot - e' Lambda K Lambda e - r' B r + w' (theta_0 - theta + delta_theta)``
(Mdot - 2C skew; Lambda K symmetric), and the last term is <= 0 outside the
boundary layer and <= rho epsilon / 4 inside it: uniformly ultimately bounded,
``r -> 0`` for ``epsilon = 0``.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_matrix, strict_kwargs
from ..robot import check_robot
from ._base import Controller
from ._gains import error_system_P, nonnegative, spd_gain

__all__ = ["RobustInverseDynamics", "PassivityBasedRobust"]

_EMPTY = np.zeros(0)


def _switch(w: np.ndarray, rho: float, epsilon: float) -> np.ndarray:
    """-rho w / |w| outside the boundary layer |w| <= epsilon, -rho w / epsilon inside (0 at w = 0)."""
    norm = float(np.sqrt(w @ w))
    if norm > epsilon:
        return (-rho / norm) * w
    if epsilon > 0:
        return (-rho / epsilon) * w
    return np.zeros_like(w)


class RobustInverseDynamics(Controller):
    """Spong's robust inverse dynamics: ``u = model.inverse_dynamics(q, qd, qdd_des - Kp e - Kd edot + delta_a)``.

    ``delta_a = -rho B'Px / |B'Px|`` (linear inside the boundary layer
    ``|B'Px| <= epsilon``), x = [e; edot], ``A'P + PA = -Q``; see the module
    docstring for the derivation and :meth:`ultimate_bound`.

    Parameters
    ----------
    model : Robot
        The controller's (possibly wrong) model.
    kp, kd : float, array_like (n,) or (n, n)
        Outer-loop gains [1/s^2], [1/s]: positive scalars, vectors (diagonal)
        or symmetric positive definite matrices.
    rho : float
        Bound on the model's acceleration error |eta| the law is built for
        [rad/s^2], >= 0 (0: computed torque).
    epsilon : float
        Boundary-layer width on |B'Px| [rad/s], >= 0 (0: pure switching, chatters).
    Q : array_like, shape (2n, 2n), optional
        Symmetric positive definite; default the identity.
    """

    @strict_kwargs
    def __init__(self, model, *, kp, kd, rho, epsilon=0.0, Q=None) -> None:
        model = check_robot(model, "model")
        n = model.n
        self.model = model
        self._kernel = model.kernel()
        self.n = n
        self.kp = spd_gain(kp, "kp", n)
        self.kd = spd_gain(kd, "kd", n)
        self.rho = nonnegative(rho, "rho")
        self.epsilon = nonnegative(epsilon, "epsilon")
        self.Q = None if Q is None else spd_gain(check_matrix(Q, "Q", (2 * n, 2 * n)), "Q", 2 * n)
        Qm = np.eye(2 * n) if self.Q is None else self.Q
        self.P = error_system_P(self.kp, self.kd, Qm)
        self._BP = self.P[n:]  # B' P, (n, 2n)
        self._lam_Q = float(np.linalg.eigvalsh(Qm)[0])
        for arr in (self.kp, self.kd, self.P):
            arr.setflags(write=False)

    def ultimate_bound(self) -> float:
        """The bound on |x| = |[e; edot]| the theory gives when |eta| <= rho: ``sqrt(kappa(P) rho epsilon / (2 lambda_min(Q)))``.

        Returns
        -------
        float
            [rad] (mixed units: e and edot stacked); 0 for epsilon = 0.
        """
        lam = np.linalg.eigvalsh(self.P)
        return float(np.sqrt(lam[-1] / lam[0] * self.rho * self.epsilon / (2.0 * self._lam_Q)))

    def controller(self, t, q, qd, ref, z):
        e, ed = q - ref.q, qd - ref.qd
        w = self._BP @ np.concatenate([e, ed])
        a = ref.qdd - self.kp @ e - self.kd @ ed + _switch(w, self.rho, self.epsilon)
        return self._kernel.inverse(q, qd, a), _EMPTY

    def __repr__(self) -> str:
        return f"RobustInverseDynamics(model={self.model.name!r}, rho={self.rho:g}, epsilon={self.epsilon:g})"


class PassivityBasedRobust(Controller):
    """Passivity-based robust control: ``u = Y(q, qd, v, vdot)(theta_0 + delta_theta) - K r``.

    ``v = qd_des - Lambda e``, ``r = edot + Lambda e``, ``delta_theta = -rho Y'r / |Y'r|``
    (linear inside ``|Y'r| <= epsilon``), theta_0 = ``model.parameters``; see
    the module docstring.

    Parameters
    ----------
    model : Robot
        The controller's (possibly wrong) model: theta_0.
    lam : float, array_like (n,) or (n, n)
        Lambda [1/s], symmetric positive definite.
    kd : float, array_like (n,) or (n, n)
        K [N m s/rad], symmetric positive definite.
    rho : float
        Bound on |theta_0 - theta| (the Euclidean norm over the 13 n standard
        parameters, mixed units), >= 0.
    epsilon : float
        Boundary-layer width on |Y'r|, >= 0 (0: pure switching).
    """

    @strict_kwargs
    def __init__(self, model, *, lam, kd, rho, epsilon=0.0) -> None:
        model = check_robot(model, "model")
        n = model.n
        self.model = model
        self._kernel = model.kernel()
        self.n = n
        self.lam = spd_gain(lam, "lam", n)
        self.kd = spd_gain(kd, "kd", n)
        self.rho = nonnegative(rho, "rho")
        self.epsilon = nonnegative(epsilon, "epsilon")
        self.theta0 = model.parameters
        for arr in (self.lam, self.kd, self.theta0):
            arr.setflags(write=False)

    def controller(self, t, q, qd, ref, z):
        e, ed = q - ref.q, qd - ref.qd
        v = ref.qd - self.lam @ e
        vdot = ref.qdd - self.lam @ ed
        r = ed + self.lam @ e
        Y = self._kernel.reference_regressor(q, qd, v, vdot)
        dtheta = _switch(Y.T @ r, self.rho, self.epsilon)
        return Y @ (self.theta0 + dtheta) - self.kd @ r, _EMPTY

    def __repr__(self) -> str:
        return f"PassivityBasedRobust(model={self.model.name!r}, rho={self.rho:g}, epsilon={self.epsilon:g})"
