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

import math

from .._compiled_linalg import matvec
from .._jit import jit
from .._validation import check_matrix, strict_kwargs
from ..robot import check_robot
from ..robot._compiled_kinematics import passivity_kinematics, passivity_torque, passivity_transpose
from ..robot.compiled import inverse
from ._compiled import CompiledLaw
from ._gains import error_system_P, nonnegative, spd_gain

__all__ = ["RobustInverseDynamics", "PassivityBasedRobust", "robust_step", "passivity_robust_step",
           "switch_scale", "passivity_errors"]


@jit
def switch_scale(w, rho, epsilon):
    """The factor of w in the switching term: -rho / |w| outside the boundary layer |w| <= epsilon, -rho / epsilon
    inside (0 at epsilon = 0 inside, i.e. w = 0)."""
    acc = 0.0
    for j in range(w.shape[0]):
        acc += w[j] * w[j]
    norm = math.sqrt(acc)
    if norm > epsilon:
        return -rho / norm
    if epsilon > 0:
        return -rho / epsilon
    return 0.0


@jit
def robust_step(t, q, qd, ref, z, p, K, u, z_out):
    """u = inverse dynamics at qdd_des - Kp e - Kd edot + delta_a, delta_a = switch(B'P x) B'P x.

    p = (Kp (n, n), Kd (n, n), B'P (n, 2 n), (rho, epsilon)).
    """
    kp, kd, BP, re = p
    n = q.shape[0]
    S = K[5]
    e, ed, w, tmp, acc_v, a = S[0], S[1], S[2], S[3], S[4], S[5]
    for j in range(n):
        e[j], ed[j] = q[j] - ref[0, j], qd[j] - ref[1, j]
    for j in range(n):  # w = B'P [e; edot]
        acc = 0.0
        for c in range(n):
            acc += BP[j, c] * e[c] + BP[j, n + c] * ed[c]
        w[j] = acc
    scale = switch_scale(w, re[0], re[1])
    matvec(kp.ravel(), 0, n, n, e, tmp)
    matvec(kd.ravel(), 0, n, n, ed, acc_v)
    for j in range(n):
        a[j] = ref[2, j] - tmp[j] - acc_v[j] + scale * w[j]
    inverse(K, q, qd, a, u)


@jit
def passivity_errors(q, v, ref, lam, e, ed, vr, vdot, r, tmp):
    """e, edot, v_ref = qd_des - Lambda e, vdot = qdd_des - Lambda edot, r = edot + Lambda e (Lambda (n, n))."""
    n = q.shape[0]
    for j in range(n):
        e[j], ed[j] = q[j] - ref[0, j], v[j] - ref[1, j]
    lf = lam.ravel()
    matvec(lf, 0, n, n, e, tmp)
    for j in range(n):
        vr[j] = ref[1, j] - tmp[j]
        r[j] = ed[j] + tmp[j]
    matvec(lf, 0, n, n, ed, tmp)
    for j in range(n):
        vdot[j] = ref[2, j] - tmp[j]


@jit
def passivity_robust_step(t, q, qd, ref, z, p, K, u, z_out):
    """u = Y(q, qd, v, vdot) (theta_0 + switch(Y'r) Y'r) - K r, without forming Y.

    p = (Lambda (n, n), K (n, n), theta_0 (13 n,), (rho, epsilon)).
    """
    lam, kd, theta0, re = p
    n = q.shape[0]
    S = K[5]
    e, ed, vr, vdot, r, tmp = S[0], S[1], S[2], S[3], S[4], S[5]
    passivity_errors(q, qd, ref, lam, e, ed, vr, vdot, r, tmp)
    w, theta = K[6][0], K[6][1]
    passivity_kinematics(K[0], K[1], q, qd, vr, vdot, r)
    passivity_transpose(K[0], K[1], qd, vr, vdot, r, w)
    scale = switch_scale(w, re[0], re[1])
    for j in range(13 * n):
        theta[j] = theta0[j] + scale * w[j]
    passivity_torque(K[0], K[1], theta, qd, vr, vdot, u)
    matvec(kd.ravel(), 0, n, n, r, tmp)
    for j in range(n):
        u[j] = u[j] - tmp[j]


def _designed_by(function: str):
    """The ``design`` classmethod of a robust law: ``torquelab.control.<function>`` (rho, epsilon from a set)."""

    def design(cls, model, uncertainty, reference, *, error_bound, t_final, **options):
        """rho and epsilon from an uncertainty set (``design_robust_inverse_dynamics`` / ``design_passivity_robust``).

        Parameters
        ----------
        model : Robot
            The controller's model.
        uncertainty : UncertaintySet
            Where the plant's parameters are.
        reference : callable
            The joint reference.
        error_bound : float
            The bound wanted on the error [rad].
        t_final : float
            The reference is sampled on [0, t_final] [s].
        **options
            The law's gains and the design's options.

        Returns
        -------
        RobustDesign
        """
        from . import _robust_design

        return getattr(_robust_design, function)(model, uncertainty, reference, error_bound=error_bound,
                                                 t_final=t_final, **options)

    return classmethod(design)


class RobustInverseDynamics(CompiledLaw):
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

    step = robust_step

    #: The arguments :meth:`design` chooses (an experiment's ``robust_design`` block leaves them out).
    designs = ("rho", "epsilon")
    design = _designed_by("design_robust_inverse_dynamics")

    def parameters(self, n: int) -> tuple:
        """``(Kp (n, n), Kd (n, n), B'P (n, 2 n), (rho, epsilon))``."""
        return (np.ascontiguousarray(self.kp), np.ascontiguousarray(self.kd), np.ascontiguousarray(self._BP),
                np.array([self.rho, self.epsilon]))

    def __repr__(self) -> str:
        return f"RobustInverseDynamics(model={self.model.name!r}, rho={self.rho:g}, epsilon={self.epsilon:g})"


class PassivityBasedRobust(CompiledLaw):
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
        self.n = n
        self.lam = spd_gain(lam, "lam", n)
        self.kd = spd_gain(kd, "kd", n)
        self.rho = nonnegative(rho, "rho")
        self.epsilon = nonnegative(epsilon, "epsilon")
        self.theta0 = model.parameters
        for arr in (self.lam, self.kd, self.theta0):
            arr.setflags(write=False)

    step = passivity_robust_step

    #: The arguments :meth:`design` chooses (an experiment's ``robust_design`` block leaves them out).
    designs = ("rho", "epsilon")
    design = _designed_by("design_passivity_robust")

    def parameters(self, n: int) -> tuple:
        """``(Lambda (n, n), K (n, n), theta_0 (13 n,), (rho, epsilon))``."""
        return (np.ascontiguousarray(self.lam), np.ascontiguousarray(self.kd), np.ascontiguousarray(self.theta0),
                np.array([self.rho, self.epsilon]))

    def __repr__(self) -> str:
        return f"PassivityBasedRobust(model={self.model.name!r}, rho={self.rho:g}, epsilon={self.epsilon:g})"
