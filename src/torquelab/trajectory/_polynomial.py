"""Single-segment polynomial joint trajectories: cubic, quintic, minimum jerk."""

from __future__ import annotations

import numpy as np

from .._validation import check_finite_scalar, strict_kwargs
from ._piecewise import PiecewisePolynomial, build, fmt, joint_vector

__all__ = ["cubic", "quintic", "minimum_jerk"]


def _boundary(value, name: str, n: int) -> np.ndarray:
    return np.zeros(n) if value is None else joint_vector(value, name, n)


def _endpoints(q_start, q_end, duration) -> tuple[np.ndarray, np.ndarray, float]:
    q0 = joint_vector(q_start, "q_start")
    q1 = joint_vector(q_end, "q_end", q0.shape[0])
    T = check_finite_scalar(duration, "duration", positive=True)
    return q0, q1, T


def _label(name: str, q0: np.ndarray, q1: np.ndarray, T: float, **bc: np.ndarray) -> str:
    extra = "".join(f", {k}={fmt(v)}" for k, v in bc.items() if np.any(v))
    return f"{name}(q_start={fmt(q0)}, q_end={fmt(q1)}, duration={T:g}{extra})"


def _segment(coef: np.ndarray, T: float, label: str) -> PiecewisePolynomial:
    """One polynomial segment on [0, T]; a T too short or too long for float64 names ``duration``."""
    return build([0.0, T], coef[None], label=label, argument="duration", what="a duration", got=f"{T!r} ({label})")


@strict_kwargs
def cubic(q_start, q_end, duration, *, qd_start=None, qd_end=None) -> PiecewisePolynomial:
    """A cubic polynomial from ``q_start`` to ``q_end`` in ``duration``.

    ``q(t) = a0 + a1 t + a2 t^2 + a3 t^3`` on ``0 <= t <= duration``, with
    ``q(0) = q_start``, ``qd(0) = qd_start``, ``q(T) = q_end``,
    ``qd(T) = qd_end``. The acceleration is not continuous at the ends (it
    jumps from 0 to ``qdd(0)``); use :func:`quintic` where that matters.

    Parameters
    ----------
    q_start : array_like, shape (n,)
        Start positions [rad or m]; a scalar means one joint.
    q_end : array_like, shape (n,)
        End positions [rad or m].
    duration : float
        Time of the motion [s], > 0.
    qd_start, qd_end : array_like, shape (n,), optional
        Boundary velocities [rad/s or m/s]; default zero (rest to rest).

    Returns
    -------
    PiecewisePolynomial
        ``traj(t)`` gives the :class:`Reference` at ``t`` [s]; it holds
        ``q_start`` (at rest) for ``t < 0`` and ``q_end`` (at rest) for
        ``t > duration``.

    Examples
    --------
    >>> traj = cubic([0.0, 0.0], [1.0, -0.5], 2.0)
    >>> traj(1.0).q.tolist()
    [0.5, -0.25]
    """
    q0, q1, T = _endpoints(q_start, q_end, duration)
    n = q0.shape[0]
    v0 = _boundary(qd_start, "qd_start", n)
    v1 = _boundary(qd_end, "qd_end", n)
    h = q1 - q0
    # float64 (not Python's float, whose ** raises OverflowError), warnings
    # off: what overflows, _segment refuses naming the duration.
    T = np.float64(T)
    with np.errstate(all="ignore"):
        a2 = (3.0 * h - (2.0 * v0 + v1) * T) / T**2
        a3 = (-2.0 * h + (v0 + v1) * T) / T**3
    coef = np.stack([q0, v0, a2, a3])
    return _segment(coef, float(T), _label("cubic", q0, q1, T, qd_start=v0, qd_end=v1))


def _quintic_coefficients(q0, q1, T, v0, v1, acc0, acc1) -> np.ndarray:
    """Coefficients (6, n), ascending powers of t, of the quintic meeting the six conditions."""
    h = q1 - q0
    T = np.float64(T)  # see cubic
    a3 = (20.0 * h - (8.0 * v1 + 12.0 * v0) * T - (3.0 * acc0 - acc1) * T**2) / (2.0 * T**3)
    a4 = (-30.0 * h + (14.0 * v1 + 16.0 * v0) * T + (3.0 * acc0 - 2.0 * acc1) * T**2) / (2.0 * T**4)
    a5 = (12.0 * h - 6.0 * (v1 + v0) * T + (acc1 - acc0) * T**2) / (2.0 * T**5)
    return np.stack([q0, v0, 0.5 * acc0, a3, a4, a5])


@strict_kwargs
def quintic(q_start, q_end, duration, *, qd_start=None, qd_end=None, qdd_start=None, qdd_end=None) -> PiecewisePolynomial:
    """A quintic polynomial from ``q_start`` to ``q_end`` in ``duration``.

    Meets position, velocity and acceleration at both ends:
    ``q(0) = q_start``, ``qd(0) = qd_start``, ``qdd(0) = qdd_start`` and the
    same at ``t = duration`` with the ``_end`` values. Rest to rest (all
    boundary velocities and accelerations zero, the default) it is the
    minimum-jerk motion, ``q_start + (q_end - q_start) (10 s^3 - 15 s^4 + 6 s^5)``
    with ``s = t / duration``.

    Parameters
    ----------
    q_start : array_like, shape (n,)
        Start positions [rad or m]; a scalar means one joint.
    q_end : array_like, shape (n,)
        End positions [rad or m].
    duration : float
        Time of the motion [s], > 0.
    qd_start, qd_end : array_like, shape (n,), optional
        Boundary velocities [rad/s or m/s]; default zero.
    qdd_start, qdd_end : array_like, shape (n,), optional
        Boundary accelerations [rad/s^2 or m/s^2]; default zero.

    Returns
    -------
    PiecewisePolynomial
        ``traj(t)`` gives the :class:`Reference` at ``t`` [s]; it holds
        ``q_start`` for ``t < 0`` and ``q_end`` for ``t > duration``, at rest.

    Examples
    --------
    >>> traj = quintic(0.0, 1.0, 2.0)
    >>> traj(1.0).q.tolist(), traj(2.0).qd.tolist()
    ([0.5], [0.0])
    """
    q0, q1, T = _endpoints(q_start, q_end, duration)
    n = q0.shape[0]
    bc = {
        "qd_start": _boundary(qd_start, "qd_start", n),
        "qd_end": _boundary(qd_end, "qd_end", n),
        "qdd_start": _boundary(qdd_start, "qdd_start", n),
        "qdd_end": _boundary(qdd_end, "qdd_end", n),
    }
    with np.errstate(all="ignore"):  # see cubic
        coef = _quintic_coefficients(q0, q1, T, bc["qd_start"], bc["qd_end"], bc["qdd_start"], bc["qdd_end"])
    return _segment(coef, T, _label("quintic", q0, q1, T, **bc))


@strict_kwargs
def minimum_jerk(q_start, q_end, duration) -> PiecewisePolynomial:
    """The rest-to-rest motion that minimises the integral of squared jerk.

    Of all motions from ``q_start`` to ``q_end`` in ``duration`` that start
    and end at rest with zero acceleration, the one minimising
    ``integral_0^T |dddq/dt^3|^2 dt`` is the quintic
    ``q_start + (q_end - q_start) (10 s^3 - 15 s^4 + 6 s^5)``,
    ``s = t / duration`` (Flash and Hogan, J. Neurosci. 5(7), 1985). Joints
    move in a straight line in joint space.

    Parameters
    ----------
    q_start : array_like, shape (n,)
        Start positions [rad or m]; a scalar means one joint.
    q_end : array_like, shape (n,)
        End positions [rad or m].
    duration : float
        Time of the motion [s], > 0.

    Returns
    -------
    PiecewisePolynomial
        ``traj(t)`` gives the :class:`Reference` at ``t`` [s]; it holds
        ``q_start`` for ``t < 0`` and ``q_end`` for ``t > duration``, at rest.
    """
    q0, q1, T = _endpoints(q_start, q_end, duration)
    h = q1 - q0
    Tn = np.float64(T)
    with np.errstate(all="ignore"):  # see cubic
        coef = np.stack([q0, 0 * h, 0 * h, 10.0 * h / Tn**3, -15.0 * h / Tn**4, 6.0 * h / Tn**5])
    return _segment(coef, T, _label("minimum_jerk", q0, q1, T))
