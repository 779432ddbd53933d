"""Lyapunov functions of the robust, adaptive and passivity-based laws along a run (SHV 8.4-8.5).

Each takes the Result, the law that ran (its gains and, for the adaptive
laws, the estimate's name) and, where V needs the truth, the plant; the
derivations are in the laws' modules (``torquelab.control.robust``,
``torquelab.control.adaptive``).
"""

from __future__ import annotations

import numpy as np

from .._validation import strict_kwargs
from ..robot import check_robot
from ._lyapunov import LyapunovTrace, _check_result, allowance, hold_terms

__all__ = ["slotine_li_lyapunov", "adaptive_inverse_dynamics_lyapunov", "adaptive_filter_lag",
           "robust_inverse_dynamics_lyapunov", "passivity_robust_lyapunov"]


def _law(law, cls_name: str, attrs):
    if type(law).__name__ != cls_name or not all(hasattr(law, a) for a in attrs):
        raise ValueError(f"law: expected a torquelab.control.{cls_name}, got {type(law).__name__}")
    return law


def _kinetic_r(result, law, plant):
    """(e, edot, r, 1/2 r'M(q)r) with r = edot + Lambda e and the plant's M."""
    kernel = plant.kernel()
    e, ed = result.q - result.q_des, result.qd - result.qd_des
    r = ed + e @ law.lam.T
    kin = np.array([0.5 * r[k] @ kernel.mass(result.q[k]) @ r[k] for k in range(len(result.t))])
    return e, ed, r, kin


def _position_term(e, law) -> np.ndarray:
    LK = law.lam @ law.kd
    if not np.allclose(LK, LK.T, rtol=1e-12, atol=1e-12 * np.abs(LK).max()):
        raise ValueError("law: Lambda K is not symmetric (Lambda and K do not commute), so e' Lambda K e is no "
                         "Lyapunov term; use diagonal gains or commuting matrices")
    return np.einsum("ki,ij,kj->k", e, LK, e)


def _parameter_error(result, plant, n_theta: int) -> np.ndarray:
    theta = plant.parameters
    if theta.shape[0] != n_theta:
        raise ValueError(f"plant: expected a robot with {n_theta // 13} joints, got {plant.n}")
    return result.theta_hat[:, :n_theta] - theta


@strict_kwargs
def slotine_li_lyapunov(result, law, plant) -> LyapunovTrace:
    """``V = 1/2 r'M r + e' Lambda K e + 1/2 theta_tilde' Gamma theta_tilde`` along a Slotine-Li run.

    ``Vdot = -edot' K edot - e' Lambda K Lambda e - r' B r <= 0``: V never
    increases (to the integrator's accuracy), whatever the model's error.

    Parameters
    ----------
    result : Result
        A run of ``law`` (its state is theta_hat).
    law : SlotineLi
        The law that ran (Lambda, K, Gamma).
    plant : Robot
        The true robot: M(q) and theta.

    Returns
    -------
    LyapunovTrace
    """
    _check_result(result)
    law = _law(law, "SlotineLi", ("lam", "kd", "gamma"))
    plant = check_robot(plant, "plant")
    e, _, r, kin = _kinetic_r(result, law, plant)
    err = _parameter_error(result, plant, law.gamma.shape[0])
    V = kin + _position_term(e, law) + 0.5 * np.einsum("ki,ij,kj->k", err, law.gamma, err)
    allowed, note = allowance(result, V, r, result.u)
    return LyapunovTrace(t=result.t.copy(), V=V, name="Slotine-Li: 1/2 r'Mr + e'Lambda K e + 1/2 theta~'Gamma theta~",
                         allowance=allowed, allowance_note=note)


@strict_kwargs
def passivity_robust_lyapunov(result, law, plant) -> LyapunovTrace:
    """``V = 1/2 r'M r + e' Lambda K e`` along a PassivityBasedRobust run.

    With ``rho >= |theta_0 - theta|``, Vdot <= 0 outside the boundary layer
    and <= rho epsilon / 4 inside it.

    Parameters
    ----------
    result : Result
        A run of ``law``.
    law : PassivityBasedRobust
        The law that ran.
    plant : Robot
        The true robot: M(q).

    Returns
    -------
    LyapunovTrace
    """
    _check_result(result)
    law = _law(law, "PassivityBasedRobust", ("lam", "kd"))
    plant = check_robot(plant, "plant")
    e, _, r, kin = _kinetic_r(result, law, plant)
    V = kin + _position_term(e, law)
    allowed, note = allowance(result, V, r, result.u)
    return LyapunovTrace(t=result.t.copy(), V=V, name="passivity robust: 1/2 r'Mr + e'Lambda K e",
                         allowance=allowed, allowance_note=note)


@strict_kwargs
def robust_inverse_dynamics_lyapunov(result, law, *, plant=None) -> LyapunovTrace:
    """``V = x'P x``, x = [e; edot], along a RobustInverseDynamics run (its P).

    Parameters
    ----------
    result : Result
        A run of ``law``.
    law : RobustInverseDynamics
        The law that ran.
    plant : Robot, optional
        The plant of the run, for the exact zero-order-hold allowance of a
        sampled run (``analysis.hold_terms``).

    Returns
    -------
    LyapunovTrace
        With ``P``.
    """
    _check_result(result)
    law = _law(law, "RobustInverseDynamics", ("P",))
    x = np.hstack([result.q - result.q_des, result.qd - result.qd_des])
    V = np.einsum("ki,ij,kj->k", x, law.P, x)
    n = result.q.shape[1]
    g, w, how = hold_terms(result, 2.0 * (x @ np.asarray(law.P))[:, n:],
                           None if plant is None else check_robot(plant, "plant"))
    allowed, note = allowance(result, V, g, w)
    return LyapunovTrace(t=result.t.copy(), V=V, name="robust inverse dynamics: x'P x", P=np.array(law.P),
                         allowance=allowed, allowance_note=note + how)


@strict_kwargs
def adaptive_inverse_dynamics_lyapunov(result, law, plant) -> LyapunovTrace:
    """``V = x'P x + theta_tilde' Gamma theta_tilde`` along an AdaptiveInverseDynamics run.

    ``Vdot = -x'Qx`` with the true acceleration. With the filtered one,
    ``Vdot = -x'Qx + 2 s' M_tilde (qdd - qdd_f)``, s = M_hat^-1 B'P x,
    ``M_tilde = M(q; theta_hat) - M(q)`` (``Y(qdd) theta_tilde - Y(qdd_f)
    theta_tilde = M(q; theta_tilde)(qdd - qdd_f)``): the filter's lag
    (:func:`adaptive_filter_lag` evaluates it along a run). It is the law's
    own and is not allowed for: a V that rises by more than the allowance
    says the filter is too slow for the gain. On a sampled run the
    allowance (:func:`torquelab.analysis.allowance`, the zero-order hold of
    the torque) adds, per period, what an explicit update at the samples
    adds to the continuous law's V (margin 2 each, as there):

    - the estimate's own step: ``theta_tilde' Gamma theta_tilde`` rises by
      ``2 theta_tilde_k' Gamma d + d' Gamma d`` with d = theta_hat_k+1 -
      theta_hat_k. The first term is the continuous law's; the second,
      ``d' Gamma d``, the explicit step's. The projection
      (``projection=True``) moves the estimate towards the (physical)
      truth in the metric of Gamma when Gamma is a multiple of
      :func:`torquelab.control.physical_metric`, so only lowers V then;
    - the hold of the update: it uses s_k over the period where the
      continuous law's s moves, ``|T (s_k+1 - s_k)' Y(q_k, qd_k, abar_k)
      theta_tilde_k|`` with ``abar_k = (qd_k+1 - qd_k) / T`` the plant's mean
      acceleration over the period (``Y(abar) theta_tilde = M_hat (abar - a)``
      averaged: the term the update cancels).

    Parameters
    ----------
    result : Result
        A run of ``law``.
    law : AdaptiveInverseDynamics
        The law that ran.
    plant : Robot
        The true robot: theta.

    Returns
    -------
    LyapunovTrace
        With ``P``.
    """
    _check_result(result)
    law = _law(law, "AdaptiveInverseDynamics", ("P", "gamma"))
    plant = check_robot(plant, "plant")
    x = np.hstack([result.q - result.q_des, result.qd - result.qd_des])
    err = _parameter_error(result, plant, law.gamma.shape[0])
    V = np.einsum("ki,ij,kj->k", x, law.P, x) + np.einsum("ki,ij,kj->k", err, law.gamma, err)
    n = result.q.shape[1]
    g, w, how = hold_terms(result, 2.0 * (x @ np.asarray(law.P))[:, n:], plant)
    allowed, note = allowance(result, V, g, w)
    if len(result.t) > 1 and result.mode == "sampled":
        allowed = allowed + 2.0 * _adaptive_sampling_terms(result, law, plant, x, n)
        note += " + the estimate's explicit step and the hold of its update"
    return LyapunovTrace(t=result.t.copy(), V=V, name="adaptive inverse dynamics: x'P x + theta~'Gamma theta~",
                         P=np.array(law.P), allowance=allowed, allowance_note=note + how)


def _adaptive_sampling_terms(result, law, plant, x, n) -> np.ndarray:
    """Per period of a sampled AdaptiveInverseDynamics run, shape (K - 1,): the estimate's explicit step
    d' Gamma d and the hold of its update |T (s_k+1 - s_k)' Y(q_k, qd_k, abar_k) theta_tilde_k| (see
    :func:`adaptive_inverse_dynamics_lyapunov`)."""
    T = float(result.control_period)
    m = law.gamma.shape[0]
    theta_hat = result.theta_hat[:, :m]
    err = theta_hat - plant.parameters
    BP = np.asarray(law.P)[n:]
    s = np.array([np.linalg.solve(law.estimated_mass_matrix(q, th), BP @ xk)
                  for q, th, xk in zip(result.q, theta_hat, x)])
    d = np.diff(theta_hat, axis=0)
    step = np.einsum("ki,ij,kj->k", d, law.gamma, d)
    kernel = plant.kernel()
    abar = np.diff(result.qd, axis=0) / T  # the plant's mean acceleration over each period
    Yt = np.array([kernel.regressor(result.q[k], result.qd[k], abar[k]) @ err[k] for k in range(len(abar))])
    hold = np.abs(T * np.einsum("ki,ki->k", np.diff(s, axis=0), Yt))
    return step + hold


@strict_kwargs
def adaptive_filter_lag(result, law, plant) -> np.ndarray:
    """The filter's term of Vdot along an AdaptiveInverseDynamics run, ``2 s' M_tilde (qdd - qdd_f)``, shape (K,).

    s = M_hat^-1 B'P x, M_tilde = M(q; theta_hat) - M(q), qdd the plant's
    acceleration under the logged torque (forward dynamics), qdd_f the law's
    filtered one (from its logged filter state). Zero with a perfect
    acceleration measurement; :func:`adaptive_inverse_dynamics_lyapunov`'s V
    rises where it is positive and larger than x'Qx.

    Parameters
    ----------
    result : Result
        A run of ``law``.
    law : AdaptiveInverseDynamics
        The law that ran.
    plant : Robot
        The true robot: M(q), its forward dynamics.

    Returns
    -------
    ndarray, shape (K,)
        Units of V per second.
    """
    _check_result(result)
    law = _law(law, "AdaptiveInverseDynamics", ("P", "gamma"))
    plant = check_robot(plant, "plant")
    n = result.q.shape[1]
    m = law.gamma.shape[0]
    x = np.hstack([result.q - result.q_des, result.qd - result.qd_des])
    theta_hat = result.theta_hat[:, :m]
    w = np.asarray(result.z)[:, m:m + n]  # the filter state, after theta_hat (the law's state layout)
    qddf = result.qdd_des + (x[:, n:] - w) / law.filter_time_constant()
    kernel = plant.kernel()
    BP = np.asarray(law.P)[n:]
    out = np.empty(len(result.t))
    for k in range(len(result.t)):
        Mh = law.estimated_mass_matrix(result.q[k], theta_hat[k])
        s = np.linalg.solve(Mh, BP @ x[k])
        qdd = kernel.forward(result.q[k], result.qd[k], result.u[k])
        out[k] = 2.0 * s @ (Mh - kernel.mass(result.q[k])) @ (qdd - qddf[k])
    return out
