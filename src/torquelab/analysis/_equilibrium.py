"""Where PD settles under gravity: the steady-state offset.

With ``u = -Kp e - Kd edot + g_c(q)`` (``g_c = 0`` for plain PD, the
controller model's gravity for PD + gravity compensation), a constant
setpoint, and ``M qdd + C qd + B qd + g(q) = u``, a rest point (qd = qdd = 0)
satisfies

    Kp (q - q_des) + g(q) - g_c(q) = 0,   i.e.   Kp e = -(g(q) - g_c(q)).

(The lecture writes ``Kp e = g(q)``: the sign is a slip. With g the torque
that holds the arm, at rest the controller must supply ``u = g(q)``, and PD
supplies ``-Kp e``.) The rest point is a stationary point of the potential
``U(q) = 1/2 e' Kp e + P(q) - P_c(q)`` (dP/dq = g); it is locally
asymptotically stable when the stiffness ``Kp + dg/dq - dg_c/dq`` (the
Hessian of U) is positive definite, since the Lyapunov function
``1/2 qd' M qd + U`` then has a strict minimum there and decreases along
motions (LaSalle).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import check_int, check_joint_gain, check_vector, gain_matrix, strict_kwargs
from ..robot import check_robot

__all__ = ["PDEquilibrium", "pd_equilibrium"]

_FD_STEP = 1e-6  # rad: central differences of g, error ~h^2 |g'''| + eps |g| / h ~ 1e-10 relative
_RESIDUAL_TOL = 1e-10  # N m per N m of scale: Newton stops when |F| is at round-off


@dataclass(frozen=True, eq=False)
class PDEquilibrium:
    """The rest configuration of PD (or PD + gravity compensation) at a setpoint.

    Attributes
    ----------
    q : ndarray, shape (n,)
        Where the arm settles [rad].
    q_des : ndarray, shape (n,)
        The setpoint.
    offset : ndarray, shape (n,)
        ``q - q_des`` [rad]: the steady-state error.
    gravity_torque : ndarray, shape (n,)
        g(q) at the rest point [N m]; the PD term supplies ``-Kp offset``.
    residual : float
        max |Kp e + g(q) - g_c(q)| at the solution [N m].
    iterations : int
        Newton iterations used.
    stiffness_eigenvalues : ndarray, shape (n,)
        Eigenvalues of ``Kp + dg/dq - dg_c/dq`` [N m/rad], ascending.
    stable : bool
        All of them > 0: a strict minimum of the potential, locally
        asymptotically stable under PD with Kd > 0.
    converged : bool
        Newton reached the tolerance.
    """

    q: np.ndarray
    q_des: np.ndarray
    offset: np.ndarray
    gravity_torque: np.ndarray
    residual: float
    iterations: int
    stiffness_eigenvalues: np.ndarray
    stable: bool
    converged: bool

    @property
    def text(self) -> str:
        """A readable summary."""
        status = "stable" if self.stable else "NOT stable"
        conv = "" if self.converged else " (Newton did NOT converge)"
        return (
            f"PD rest point{conv}: q = {np.round(self.q, 6).tolist()} rad\n"
            f"  offset q - q_des = {np.round(self.offset, 6).tolist()} rad\n"
            f"  g(q) = {np.round(self.gravity_torque, 6).tolist()} N m, residual {self.residual:.2e} N m\n"
            f"  stiffness eigenvalues {np.round(self.stiffness_eigenvalues, 4).tolist()} N m/rad: {status}"
        )

    def __str__(self) -> str:
        return self.text


def _gravity_jacobian(kernel, q: np.ndarray) -> np.ndarray:
    """dg/dq by central differences, symmetrised (it is the Hessian of P)."""
    n = q.shape[0]
    J = np.empty((n, n))
    for j in range(n):
        dq = np.zeros(n)
        dq[j] = _FD_STEP
        J[:, j] = (kernel.gravity(q + dq) - kernel.gravity(q - dq)) / (2 * _FD_STEP)
    return 0.5 * (J + J.T)


def _check_robot(value, name: str, n: int | None = None):
    check_robot(value, name)
    if n is not None and value.n != n:
        raise ValueError(f"{name}: expected a robot with {n} joints, got {value.n}")
    return value


@strict_kwargs
def pd_equilibrium(model, kp, q_des, *, compensation=None, q_guess=None, max_iter: int = 50) -> PDEquilibrium:
    """Solve ``Kp (q - q_des) + g(q) - g_c(q) = 0`` for the configuration where PD settles.

    Parameters
    ----------
    model : Robot
        The robot whose gravity acts (the plant, to compare with a run).
    kp : float, array_like shape (n,), or array_like shape (n, n)
        PD position gain [N m/rad]: one per joint, > 0, or a symmetric
        positive definite matrix (the rest point solves ``Kp e = -g(q)``).
    q_des : array_like, shape (n,)
        The setpoint [rad].
    compensation : Robot, optional
        The model whose gravity the law adds (``PDGravity.model``); default
        None, plain PD. An exact compensation gives ``q = q_des``.
    q_guess : array_like, shape (n,), optional
        Newton's starting point; default ``q_des``. With a weak Kp there can
        be several rest points (some unstable); this picks which one.
    max_iter : int
        Newton iteration limit.

    Returns
    -------
    PDEquilibrium
        Coulomb friction is ignored: with it the arm can stop anywhere in a
        band around this point.
    """
    _check_robot(model, "model")
    n = model.n
    kp = gain_matrix(check_joint_gain(kp, "kp", n), n)  # one gain per joint: diagonal; or SPD, coupled
    q_des = check_vector(q_des, "q_des", n)
    if compensation is not None:
        _check_robot(compensation, "compensation", n)
    q = q_des.copy() if q_guess is None else check_vector(q_guess, "q_guess", n)
    max_iter = check_int(max_iter, "max_iter", minimum=1)
    kernel = model.kernel()
    comp = None if compensation is None else compensation.kernel()

    def residual(x: np.ndarray) -> np.ndarray:
        r = kp @ (x - q_des) + kernel.gravity(x)
        if compensation is not None:
            r -= comp.gravity(x)
        return r

    def stiffness(x: np.ndarray) -> np.ndarray:
        K = kp + _gravity_jacobian(kernel, x)
        if comp is not None:
            K -= _gravity_jacobian(comp, x)
        return K

    scale = max(float(np.abs(kernel.gravity(q)).max()), float(np.abs(kp).max()) * 1e-3, 1.0)
    F = residual(q)
    iterations, converged = 0, bool(np.abs(F).max() <= _RESIDUAL_TOL * scale)
    while not converged and iterations < max_iter:
        iterations += 1
        step = np.linalg.solve(stiffness(q), -F)
        # backtracking on |F|: a full Newton step can jump to another rest point
        alpha, norm = 1.0, np.linalg.norm(F)
        while alpha > 1e-4:
            trial = q + alpha * step
            F_trial = residual(trial)
            if np.linalg.norm(F_trial) < norm:
                break
            alpha *= 0.5
        q, F = trial, F_trial
        converged = bool(np.abs(F).max() <= _RESIDUAL_TOL * scale)
    eig = np.linalg.eigvalsh(stiffness(q))
    return PDEquilibrium(
        q=q, q_des=q_des, offset=q - q_des, gravity_torque=kernel.gravity(q),
        residual=float(np.abs(F).max()), iterations=iterations,
        stiffness_eigenvalues=eig, stable=bool(eig[0] > 0), converged=converged,
    )
