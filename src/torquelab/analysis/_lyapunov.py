"""Lyapunov functions evaluated along a simulated run.

PD and PD + gravity at a constant setpoint (SHV section 8.2), e = q - q_des::

    V = 1/2 qd' M(q) qd + U(q) - U(q*),    U(q) = 1/2 e' Kp e + P(q) - P_c(q)

with P the plant's potential energy (dP/dq = g), P_c that of the model whose
gravity the law adds (none for plain PD), and q* the rest point the loop
settles to, where dU/dq = Kp e + g - g_c = 0 (``pd_equilibrium``): q* = q_des
under exact compensation, q_des plus the gravity offset for plain PD. So V is
zero at rest at q* and positive around it wherever q* is a strict minimum of U
(its stiffness Kp + dg/dq - dg_c/dq is positive definite) — for plain PD under
gravity this is LaSalle's function about the offset rest point, not the
book's function about q_des (which would end negative). Along
``M qdd + C qd + B qd + f_c + g = u`` with ``u = -Kp e - Kd qd + g_c(q)``,
using ``qd' (Mdot - 2C) qd = 0``::

    Vdot = -qd' (Kd + B) qd - qd' f_c(qd) <= 0.

Without gravity (or with exact compensation) the P terms vanish and V is the
book's ``1/2 qd' M qd + 1/2 e' Kp e``; for plain PD under gravity V is the
total energy, arm plus the PD "spring", and it decreases just the same. (The
lecture neglects B as well; B >= 0 only adds dissipation.) These hold for the
continuous law; a zero-order hold feeds back a torque up to one period old
and can make V rise by O(T) where the arm turns round.

Computed torque with an exact model: the error x = [e; edot] obeys
``xdot = A x``, ``A = [[0, I], [-K0, -K1]]``. For Q > 0 the solution P of
``A' P + P A = -Q`` gives ``V = x' P x`` with ``Vdot = -x' Q x``, hence
``V(t) <= V(0) exp(-t lambda_min(Q) / lambda_max(P))``; this holds along any
reference, not only setpoints.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from .._validation import check_diagonal_gain, check_matrix, strict_kwargs
from ._equilibrium import _check_robot, pd_equilibrium

__all__ = ["LyapunovTrace", "computed_torque_lyapunov", "lyapunov", "pd_lyapunov"]

_SETPOINT_TOL = 1e-12  # rad: q_des this still counts as constant (round-off in a reference)


@dataclass(frozen=True, eq=False)
class LyapunovTrace:
    """V(t) along a run, and what the theory promises about it.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times [s].
    V : ndarray, shape (T,)
        The Lyapunov function at the samples [J for PD; error units for
        computed torque].
    name : str
        Which function this is.
    P : ndarray, shape (2n, 2n) or None
        For computed torque: the solution of ``A' P + P A = -Q``.
    decay_rate : float or None
        For computed torque: gamma in ``V(t) <= V(0) exp(-gamma t)`` [1/s].
    """

    t: np.ndarray
    V: np.ndarray
    name: str
    P: np.ndarray | None = None
    decay_rate: float | None = None

    def max_increase(self) -> float:
        """The largest rise ``V[k+1] - V[k]`` between samples (0 when V never rises)."""
        if self.V.shape[0] < 2:
            return 0.0
        return float(max(np.diff(self.V).max(), 0.0))

    def is_nonincreasing(self, tolerance: float = 0.0) -> bool:
        """True when no step rises by more than ``tolerance``.

        Parameters
        ----------
        tolerance : float
            Allowed rise per step, in the units of V (e.g. the integrator's
            accuracy). Default 0.
        """
        return self.max_increase() <= tolerance

    def bound(self) -> np.ndarray | None:
        """``V(0) exp(-decay_rate t)``, shape (T,), or None when there is no rate."""
        if self.decay_rate is None:
            return None
        return self.V[0] * np.exp(-self.decay_rate * (self.t - self.t[0]))


def _check_result(result) -> None:
    for attr in ("t", "q", "qd", "q_des", "qd_des"):
        if not hasattr(result, attr):
            raise ValueError(f"result: expected a torquelab Result, got {type(result).__name__}")


@strict_kwargs
def pd_lyapunov(result, robot, kp, *, compensation=None) -> LyapunovTrace:
    """The PD / PD + gravity Lyapunov function along a setpoint run.

    Parameters
    ----------
    result : Result
        A run at a constant setpoint.
    robot : Robot
        The plant of the run (its M and potential energy).
    kp : float or array_like, shape (n,)
        The law's position gain [N m/rad], > 0.
    compensation : Robot, optional
        The model whose gravity the law adds (``PDGravity.model``); None for
        plain PD.

    Returns
    -------
    LyapunovTrace
        ``V = 1/2 qd' M qd + 1/2 e' Kp e + P(q) - P(q_des) - (P_c(q) - P_c(q_des))`` [J];
        non-increasing for the continuous-time law (see the module docstring).

    Raises
    ------
    ValueError
        If the run's q_des moves: V is a Lyapunov function only for a setpoint.
    """
    _check_result(result)
    _check_robot(robot, "robot", result.q.shape[1])
    n = robot.n
    kp = check_diagonal_gain(kp, "kp", n)
    if compensation is not None:
        _check_robot(compensation, "compensation", n)
    spread = np.abs(result.q_des - result.q_des[0]).max() if result.q_des.size else 0.0
    if spread > _SETPOINT_TOL or np.abs(result.qd_des).max(initial=0.0) > _SETPOINT_TOL:
        raise ValueError(
            f"result: the PD Lyapunov function needs a constant setpoint; q_des moves by {spread:.3g} rad in this run"
        )
    q_des = result.q_des[0]
    plant = robot.kernel()
    comp = compensation.kernel() if compensation is not None else None

    def potential(q):  # of the closed loop: spring, gravity, less what the law compensates
        e = q - q_des
        return 0.5 * e @ (kp * e) + plant.potential(q) - (comp.potential(q) if comp else 0.0)

    # centred at the rest point the law settles to (q_des with exact compensation,
    # q_des plus the gravity offset for plain PD), so V >= 0 near it and V -> 0
    rest = pd_equilibrium(robot, kp, q_des, compensation=compensation)
    V0 = potential(rest.q)
    V = np.empty(result.t.shape[0])
    for k, (q, qd) in enumerate(zip(result.q, result.qd)):
        V[k] = 0.5 * qd @ plant.mass(q) @ qd + potential(q) - V0
    label = "PD" if compensation is None else "PD + gravity compensation"
    return LyapunovTrace(t=result.t.copy(), V=V, name=f"{label}: 1/2 qd'M qd + 1/2 e'Kp e + P - P_c")


def error_system_matrix(kp: np.ndarray, kd: np.ndarray) -> np.ndarray:
    """The computed-torque error system matrix, x = [e; edot], xdot = A x.

    Parameters
    ----------
    kp, kd : ndarray, shape (n,)
        K0 [1/s^2] and K1 [1/s].

    Returns
    -------
    ndarray, shape (2n, 2n)
        ``[[0, I], [-diag(K0), -diag(K1)]]``.
    """
    n = kp.shape[0]
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -np.diag(kp)
    A[n:, n:] = -np.diag(kd)
    return A


@strict_kwargs
def computed_torque_lyapunov(result, kp, kd, *, Q=None) -> LyapunovTrace:
    """``V = x' P x`` along a run, x = [e; edot], with ``A' P + P A = -Q``.

    Parameters
    ----------
    result : Result
        A computed-torque run (any reference).
    kp, kd : float or array_like, shape (n,)
        K0 and K1 of the law (``ComputedTorque.kp``, ``.kd``), > 0.
    Q : array_like, shape (2n, 2n), optional
        Symmetric positive definite; default the identity.

    Returns
    -------
    LyapunovTrace
        With ``P`` and ``decay_rate = lambda_min(Q) / lambda_max(P)``. With an
        exact model V decreases (to the integrator's accuracy); with a wrong
        model it need not.
    """
    _check_result(result)
    n = result.q.shape[1]
    kp = check_diagonal_gain(kp, "kp", n)
    kd = check_diagonal_gain(kd, "kd", n)
    Q = np.eye(2 * n) if Q is None else check_matrix(Q, "Q", (2 * n, 2 * n))
    Q = 0.5 * (Q + Q.T)
    q_eig = np.linalg.eigvalsh(Q)
    if q_eig[0] <= 0:
        raise ValueError(f"Q: expected a positive definite matrix, got smallest eigenvalue {q_eig[0]:.3g}")
    A = error_system_matrix(kp, kd)
    # scipy solves a X + X a^H = q; with a = A' and q = -Q that is A' P + P A = -Q
    P = solve_continuous_lyapunov(A.T, -Q)
    P = 0.5 * (P + P.T)
    x = np.hstack([result.q - result.q_des, result.qd - result.qd_des])
    V = np.einsum("ki,ij,kj->k", x, P, x)
    rate = float(q_eig[0] / np.linalg.eigvalsh(P)[-1])
    return LyapunovTrace(t=result.t.copy(), V=V, name="computed torque: x'P x, A'P + P A = -Q", P=P, decay_rate=rate)


@strict_kwargs
def lyapunov(result, *, law=None, plant=None) -> tuple[LyapunovTrace, str] | None:
    """The Lyapunov function of the law that ran, along ``result``: one signature for every law.

    Picks the law's own function (``law.lyapunov(result, plant)``, which each
    law declares: PD and PD + gravity give :func:`pd_lyapunov`, computed
    torque :func:`computed_torque_lyapunov`, ...), with the law and the plant
    rebuilt from ``result.spec`` unless given.

    Parameters
    ----------
    result : Result
        The run.
    law : Controller, optional
        The law that ran (default: rebuilt from ``result.spec``; a user's own
        law has no spec and must be given).
    plant : Robot, optional
        The plant it ran on (default: rebuilt from ``result.spec``).

    Returns
    -------
    (LyapunovTrace, str) or None
        The trace and the unit of V; None where the law has no Lyapunov
        function, or none that applies to this run (PD on a moving reference).
    """
    _check_result(result)
    spec = getattr(result, "spec", None)
    if law is None or plant is None:
        if not isinstance(spec, Mapping) or spec.get("controller") is None or spec.get("robot") is None:
            missing = "law" if law is None else "plant"
            raise ValueError(f"{missing}: expected the {'law that ran' if missing == 'law' else 'plant'}; this "
                             "Result has no spec to rebuild it from (a user's own law, model or reference)")
        from ..control import Controller
        from ..robot import Robot

        law = Controller.from_spec(spec["controller"]) if law is None else law
        plant = Robot.from_spec(spec["robot"]) if plant is None else plant
    _check_robot(plant, "plant", result.q.shape[1])
    method = getattr(law, "lyapunov", None)
    return method(result, plant) if callable(method) else None
