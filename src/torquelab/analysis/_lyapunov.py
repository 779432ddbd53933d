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

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from .._validation import check_finite_scalar, check_joint_gain, check_matrix, gain_matrix, strict_kwargs
from ._equilibrium import _check_robot, pd_equilibrium

__all__ = ["LyapunovTrace", "allowance", "computed_torque_lyapunov", "lyapunov", "pd_lyapunov"]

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
    allowance : ndarray, shape (T - 1,) or None
        The rise of V from sample k to k + 1 that the run's numerics and
        sampling allow where the theory promises none (units of V; see
        :func:`allowance`); None: the round-off floor alone.
    allowance_note : str
        What the allowance is made of, in words.
    """

    t: np.ndarray
    V: np.ndarray
    name: str
    P: np.ndarray | None = None
    decay_rate: float | None = None
    allowance: np.ndarray | None = None
    allowance_note: str = ""

    def max_increase(self) -> float:
        """The largest rise ``V[k+1] - V[k]`` between samples (0 when V never rises)."""
        if self.V.shape[0] < 2:
            return 0.0
        return float(max(np.diff(self.V).max(), 0.0))

    def _allowed(self) -> np.ndarray:
        return self.allowance if self.allowance is not None else _round_off(self.V)

    def max_excess(self) -> float:
        """The largest rise of V beyond its :attr:`allowance` between samples (0 when none; nan for a
        non-finite V)."""
        if self.V.shape[0] < 2:
            return 0.0
        with np.errstate(invalid="ignore"):
            excess = np.diff(self.V) - self._allowed()
        return float(max(excess.max(), 0.0)) if np.all(np.isfinite(excess)) else math.nan

    def is_nonincreasing(self, tolerance: float | None = None) -> bool:
        """True when no step rises by more than allowed.

        Parameters
        ----------
        tolerance : float, optional
            Allowed rise per step, in the units of V. Default: the trace's
            :attr:`allowance` (the run's solver error, or the zero-order hold
            of a sampled run, and round-off; :attr:`allowance_note` says which),
            so a sampled run whose continuous-time law has a non-increasing V
            passes.
        """
        if tolerance is None:
            return self.max_excess() == 0.0
        return self.max_increase() <= check_finite_scalar(tolerance, "tolerance", nonnegative=True)

    def bound(self) -> np.ndarray | None:
        """``V(0) exp(-decay_rate t)``, shape (T,), or None when there is no rate."""
        if self.decay_rate is None:
            return None
        return self.V[0] * np.exp(-self.decay_rate * (self.t - self.t[0]))


# the round-off of evaluating V: a few hundred operations on float64 numbers of the size of max |V|
_ROUND_OFF = 1e3 * np.finfo(np.float64).eps


def _round_off(V: np.ndarray) -> np.ndarray:
    """The round-off allowance of each step of V, shape (K - 1,): ``_ROUND_OFF max |V|`` over its finite values."""
    scale = np.abs(V[np.isfinite(V)]).max(initial=0.0)
    return np.full(max(V.shape[0] - 1, 0), _ROUND_OFF * scale)


def allowance(result, V: np.ndarray, gradient: np.ndarray, signal: np.ndarray) -> tuple[np.ndarray, str]:
    """The rise of V between consecutive samples that the run's numerics and sampling allow.

    The theory promises ``Vdot <= 0`` for the continuous-time law. Along a
    run V can still rise by:

    - round-off: ``1e3 eps max|V|``;
    - in the continuous mode, the solver's error: ``4 rtol max(|V_k|, |V_k+1|)``
      (V is quadratic in the state, whose relative error the solver keeps near
      ``rtol`` per step; a margin of 2);
    - in the sampled mode, the zero-order hold. The torque is held over
      ``[t_k, t_k + T)``, so ``Vdot = Vdot_c + g' (w_k - w_c(t))``, where
      ``Vdot_c <= 0`` is the continuous law's, ``w`` is what the hold freezes
      (the torque for ``V = 1/2 v'M v + ...``: g = v, the velocity in V's
      kinetic term; the commanded joint acceleration for ``V = x'P x``,
      x = [e; edot]: ``g = 2 (P x)[n:]``) and ``w_c(t)`` the continuous
      law's value. With
      ``w_c`` moving by ``dw_k`` over the period, the rise is about
      ``T/2 g' dw_k``; the allowance is ``T |g| |dw_k|`` (a margin of 2 for
      the terms of higher order in T). RK4's own error, O(h^4) relative per
      step, is below it.

    Parameters
    ----------
    result : Result
        The run.
    V : ndarray, shape (K,)
        The Lyapunov function at its samples.
    gradient : ndarray, shape (K, n)
        ``g`` at the samples.
    signal : ndarray, shape (K, n)
        ``w`` at the samples (sampled mode).

    Returns
    -------
    allowance : ndarray, shape (K - 1,)
        Units of V.
    note : str
        What it is made of.
    """
    K = V.shape[0]
    out = _round_off(V)
    if K < 2:
        return out, "round-off"
    if result.mode == "continuous":
        options = (getattr(result, "spec", None) or {}).get("options") or {}
        rtol = float(options.get("rtol", 1e-3))  # scipy's default when the run does not say
        out += 4.0 * rtol * np.maximum(np.abs(V[:-1]), np.abs(V[1:]))
        return out, f"round-off and the solver's error (rtol = {rtol:g})"
    T = float(result.control_period)
    g = np.linalg.norm(gradient, axis=1)
    dw = np.linalg.norm(np.diff(signal, axis=0), axis=1)
    out += T * np.maximum(g[:-1], g[1:]) * dw
    return out, f"round-off and the zero-order hold (T = {T:g} s)"


def acceleration_signal(result) -> np.ndarray:
    """What the hold freezes for :func:`allowance` on ``V = x'P x`` (sampled runs): the commanded joint
    acceleration, as the mean acceleration ``(qd_k+1 - qd_k) / T`` over each period (the held torque gives it)."""
    qd = result.qd
    if result.mode != "sampled" or qd.shape[0] < 3:
        return np.zeros_like(qd)
    mean = np.diff(qd, axis=0) / float(result.control_period)  # (K - 1, n): over each period
    return np.vstack([mean, mean[-1:]])  # the last period's change taken as the one before


def hold_terms(result, gradient: np.ndarray, plant=None) -> tuple[np.ndarray, np.ndarray, str]:
    """``(g, w, how)`` for :func:`allowance` on ``V = x'P x`` with ``gradient = 2 (P x)[n:]`` at the samples.

    With the plant, the jump of the acceleration at a sample is exactly
    ``M(q)^-1 (u_k+1 - u_k)`` (the state is continuous, the torque jumps), so
    ``g = M^-1 gradient`` and ``w = u``. Without it the jump is estimated from
    the change of the mean acceleration over consecutive periods
    (:func:`acceleration_signal`).
    """
    if plant is None or result.mode != "sampled":
        return gradient, acceleration_signal(result), " (the hold estimated from the samples: pass plant= for its M)"
    kernel = plant.kernel()
    g = np.array([np.linalg.solve(kernel.mass(q), gk) for q, gk in zip(result.q, gradient)])
    return g, result.u, ""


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
    kp : float, array_like shape (n,), or array_like shape (n, n)
        The law's position gain [N m/rad]: one per joint, > 0, or a symmetric positive definite
        matrix.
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
    kp = check_joint_gain(kp, "kp", n)
    K = gain_matrix(kp, n)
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
        return 0.5 * e @ K @ e + plant.potential(q) - (comp.potential(q) if comp else 0.0)

    # centred at the rest point the law settles to (q_des with exact compensation,
    # q_des plus the gravity offset for plain PD), so V >= 0 near it and V -> 0
    rest = pd_equilibrium(robot, kp, q_des, compensation=compensation)
    V0 = potential(rest.q)
    V = np.empty(result.t.shape[0])
    for k, (q, qd) in enumerate(zip(result.q, result.qd)):
        V[k] = 0.5 * qd @ plant.mass(q) @ qd + potential(q) - V0
    label = "PD" if compensation is None else "PD + gravity compensation"
    allowed, note = allowance(result, V, result.qd, result.u)
    return LyapunovTrace(t=result.t.copy(), V=V, name=f"{label}: 1/2 qd'M qd + 1/2 e'Kp e + P - P_c",
                         allowance=allowed, allowance_note=note)


def error_system_matrix(kp: np.ndarray, kd: np.ndarray) -> np.ndarray:
    """The computed-torque error system matrix, x = [e; edot], xdot = A x.

    Parameters
    ----------
    kp, kd : ndarray, shape (n,) or (n, n)
        K0 [1/s^2] and K1 [1/s]: one gain per joint, or matrices.

    Returns
    -------
    ndarray, shape (2n, 2n)
        ``[[0, I], [-K0, -K1]]`` (``diag`` of a vector).
    """
    kp, kd = np.asarray(kp, dtype=float), np.asarray(kd, dtype=float)
    n = kp.shape[0]
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -gain_matrix(kp, n)
    A[n:, n:] = -gain_matrix(kd, n)
    return A


@strict_kwargs
def computed_torque_lyapunov(result, kp, kd, *, Q=None, plant=None) -> LyapunovTrace:
    """``V = x' P x`` along a run, x = [e; edot], with ``A' P + P A = -Q``.

    Parameters
    ----------
    result : Result
        A computed-torque run (any reference).
    kp, kd : float, array_like shape (n,), or array_like shape (n, n)
        K0 and K1 of the law (``ComputedTorque.kp``, ``.kd``): one per joint,
        > 0, or symmetric positive definite matrices.
    Q : array_like, shape (2n, 2n), optional
        Symmetric positive definite; default the identity.
    plant : Robot, optional
        The plant of the run: its M(q) gives the zero-order hold's term of
        the :attr:`~LyapunovTrace.allowance` of a sampled run exactly
        (:func:`hold_terms`); without it the term is estimated from the samples.

    Returns
    -------
    LyapunovTrace
        With ``P`` and ``decay_rate = lambda_min(Q) / lambda_max(P)``. With an
        exact model V decreases (to the integrator's accuracy); with a wrong
        model it need not.
    """
    _check_result(result)
    n = result.q.shape[1]
    kp = check_joint_gain(kp, "kp", n)
    kd = check_joint_gain(kd, "kd", n)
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
    g, w, how = hold_terms(result, 2.0 * (x @ P)[:, n:], None if plant is None else _check_robot(plant, "plant"))
    allowed, note = allowance(result, V, g, w)
    return LyapunovTrace(t=result.t.copy(), V=V, name="computed torque: x'P x, A'P + P A = -Q", P=P, decay_rate=rate,
                         allowance=allowed, allowance_note=note + how)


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
