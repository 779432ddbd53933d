"""Default gains from a bandwidth: the formulas the laws' ``default_gains`` use (one place, derived here).

Per joint i the law sees, near the initial pose q0, a mass ``m_i = M_ii(q0)``
(rotor inertia included) with damping ``b_i = B_ii`` of the controller's own
model. For a bandwidth (natural frequency) omega and damping ratio zeta:

PD, PDGravity
    ``m e'' + (kd + b) e' + kp e = 0`` (gravity compensated, or neglected for
    plain PD) has natural frequency omega and damping ratio zeta when
    ``kp = m omega^2`` and ``kd = 2 zeta omega m - b``: the law adds the
    damping the motor does not already give. Where the motor's damping
    alone exceeds that (the Puma's back-emf), kd is kept at
    ``KD_FLOOR * 2 zeta omega m``, c = b + kd, and kp puts the slow root at
    ``-omega``: ``m s^2 + c s + kp = (s + omega)(m s + c - m omega)`` for
    ``kp = c omega - m omega^2`` (at least ``m omega^2``), so the error still
    decays at the rate omega. At ``c = 2 m omega`` both rules give
    ``kp = m omega^2``.
PID
    ``m s^3 + (kd + b) s^2 + kp s + ki`` with the roots of
    ``(s + omega)(s^2 + 2 zeta omega s + omega^2)``:
    ``kd = (2 zeta + 1) omega m - b``, ``kp = (2 zeta + 1) omega^2 m``,
    ``ki = omega^3 m`` (Routh: stable, since (kd + b) kp > m ki). Where b
    exceeds that damping, kd is floored as for PD, c = b + kd, and
    ``(s + omega)^2 (m s + a)`` with ``a = c - 2 m omega`` gives
    ``kp = 2 a omega + m omega^2``, ``ki = a omega^2`` (a double root at
    ``-omega``; the same gains as the first rule at zeta = 1, c = 3 m omega).
ComputedTorque
    The model cancels M, B and g, so ``e'' + K1 e' + K0 e = 0``:
    ``K0 = omega^2``, ``K1 = 2 zeta omega`` (``ComputedTorque.from_bandwidth``).
VoltageDrive
    Drives its ``torque_controller`` (default PDGravity with these defaults)
    through the model's actuators.
ConstantTorque
    ``u0 = g(q0)`` of the model: with an exact model the arm stays at q0.

In sampled runs the PD loop is stable when ``(kd + b) T / m < 2`` roughly
(see ``torquelab.analysis.sampling_stability``): with these gains that is
``2 zeta omega T < 2``, so any bandwidth below ``1 / (zeta T)`` is safe.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_finite_scalar, check_vector

__all__ = ["KD_FLOOR", "checked", "pd_gains", "pid_gains", "acceleration_gains"]

KD_FLOOR = 0.1  # kd never below this fraction of 2 zeta omega m: a law always adds some damping of its own


def checked(model, q0, bandwidth, damping_ratio):
    """(model, q0, omega, zeta, m = diag M(q0), b = diag B), each checked."""
    from ..robot import check_robot

    model = check_robot(model, "model")
    q0 = check_vector(q0, "q0", model.n)
    w = np.float64(check_finite_scalar(bandwidth, "bandwidth", positive=True))  # overflow to inf, then refused
    z = np.float64(check_finite_scalar(damping_ratio, "damping_ratio", positive=True))
    m = np.diag(model.mass_matrix(q0)).copy()
    b = np.diag(model.damping).copy()
    return model, q0, w, z, m, b


def _finished(gains: dict, w) -> dict:
    for key, value in gains.items():
        if not np.all(np.isfinite(value)) or not np.all(value > 0):
            raise ValueError(f"bandwidth: the default {key} = {np.asarray(value).tolist()} is not a positive finite "
                             f"gain for bandwidth = {w:g} rad/s; give a smaller bandwidth or the gains")
    return {k: np.asarray(v, dtype=float).tolist() for k, v in gains.items()}


def pd_gains(model, q0, bandwidth, damping_ratio) -> dict:
    """PD / PD + gravity: ``{"kp", "kd"}`` (see the module docstring)."""
    model, q0, w, z, m, b = checked(model, q0, bandwidth, damping_ratio)
    with np.errstate(over="ignore", invalid="ignore"):  # inf - inf: refused below
        full = 2 * z * w * m
        over = b > full  # the motor alone damps more than the target
        kd = np.where(over, KD_FLOOR * full, full - b)
        c = b + kd
        gains = {"kp": np.where(over, np.maximum(c * w - m * w**2, m * w**2), m * w**2), "kd": kd}
    return _finished(gains, w)


def pid_gains(model, q0, bandwidth, damping_ratio) -> dict:
    """PID: ``{"kp", "ki", "kd"}`` (see the module docstring)."""
    model, q0, w, z, m, b = checked(model, q0, bandwidth, damping_ratio)
    with np.errstate(over="ignore", invalid="ignore"):
        full = (2 * z + 1) * w * m
        kd = np.where(b > full, KD_FLOOR * full, full - b)
        a = b + kd - 2 * m * w
        over = (b > full) & (a > 0)
        gains = {"kp": np.where(over, 2 * a * w + m * w**2, (2 * z + 1) * w**2 * m),
                 "ki": np.where(over, a * w**2, w**3 * m), "kd": kd}
    return _finished(gains, w)


def acceleration_gains(size: int, bandwidth, damping_ratio) -> dict:
    """Gains on accelerations (computed torque, task space): ``K0 = omega^2``, ``K1 = 2 zeta omega``, ``size`` each."""
    w = np.float64(check_finite_scalar(bandwidth, "bandwidth", positive=True))
    z = np.float64(check_finite_scalar(damping_ratio, "damping_ratio", positive=True))
    with np.errstate(over="ignore"):
        gains = {"kp": np.full(size, w**2), "kd": np.full(size, 2 * z * w)}
    return _finished(gains, w)
