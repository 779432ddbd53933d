"""Tracking metrics of a run: errors, settling, overshoot, control effort."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import check_finite_scalar, strict_kwargs

__all__ = ["TrackingMetrics", "tracking_metrics", "settling_time"]

_STILL = 1e-9  # rad: a joint whose target is closer than this to its start has no overshoot ratio


def settling_time(result, *, tolerance: float = 0.02) -> np.ndarray:
    """Time after which each joint's error stays within its settling band around its final value.

    :meth:`torquelab.Result.settling_time` (the one definition: the band is
    2 % of the error's largest distance from its final value; 0 s for a joint
    that never leaves it, ``nan`` for one still outside at the end).

    Parameters
    ----------
    result : Result
        A run with a joint reference.
    tolerance : float
        Fraction, > 0 (default 2 %).

    Returns
    -------
    ndarray, shape (n,) [s]
        Measured from ``t[0]``.
    """
    return result.settling_time(tolerance)  # Result.settling_time: the one definition


@dataclass(frozen=True, eq=False)
class TrackingMetrics:
    """Per-joint tracking figures of one run (all arrays shape (n,)).

    Attributes
    ----------
    rms_error, max_error, final_error : ndarray
        Of e = q - q_des over the samples [rad].
    settling_time : ndarray
        :func:`settling_time` [s]: 0 for a joint whose error never left its
        band.
    overshoot : ndarray
        How far q went past its final target, in the direction of the move,
        ``max(0, max_t s (q(t) - q_des(end)))`` with ``s = sign(q_des(end) - q(0))`` [rad].
    overshoot_ratio : ndarray
        ``overshoot / |q_des(end) - q(0)|`` (nan for a joint that does not move).
    effort : ndarray
        ``integral of u^2 dt`` [N^2 m^2 s] (exact for the zero-order hold in
        sampled runs, trapezoidal in continuous ones).
    abs_work : ndarray
        ``integral of |u qd| dt`` [J]: the mechanical energy the actuators
        handle, either way.
    peak_torque : ndarray
        max |u| [N m].
    duration : float
        Length of the run [s].
    """

    rms_error: np.ndarray
    max_error: np.ndarray
    final_error: np.ndarray
    settling_time: np.ndarray
    overshoot: np.ndarray
    overshoot_ratio: np.ndarray
    effort: np.ndarray
    abs_work: np.ndarray
    peak_torque: np.ndarray
    duration: float

    @property
    def text(self) -> str:
        """A per-joint table."""
        rows = [f"{'joint':>5} {'rms e':>10} {'max e':>10} {'final e':>10} {'settle':>8} {'overshoot':>10} "
                f"{'int u^2':>10} {'peak |u|':>9}"]
        for i in range(self.rms_error.shape[0]):
            rows.append(
                f"{i:>5} {self.rms_error[i]:>10.3e} {self.max_error[i]:>10.3e} {self.final_error[i]:>10.3e} "
                f"{self.settling_time[i]:>8.3f} {self.overshoot[i]:>10.3e} {self.effort[i]:>10.3e} "
                f"{self.peak_torque[i]:>9.3g}"
            )
        return "\n".join(rows)

    def __str__(self) -> str:
        return self.text


@strict_kwargs
def tracking_metrics(result, *, tolerance: float = 0.02) -> TrackingMetrics:
    """Errors, settling time, overshoot and effort of a run.

    Parameters
    ----------
    result : Result
    tolerance : float
        Settling band as a fraction of the error's largest distance from its
        final value (see :func:`settling_time`), > 0.

    Returns
    -------
    TrackingMetrics
    """
    from ..sim import Result

    if not isinstance(result, Result):
        raise ValueError(f"result: expected a torquelab Result, got {type(result).__name__}")
    tolerance = check_finite_scalar(tolerance, "tolerance", positive=True)
    t, q, u, qd = result.t, result.q, result.u, result.qd
    target = result.q_des[-1]
    move = target - q[0]
    direction = np.sign(move)
    overshoot = np.maximum(0.0, np.max(direction * (q - target), axis=0))
    overshoot = np.where(direction == 0, 0.0, overshoot)
    ratio = np.where(np.abs(move) > _STILL, overshoot / np.where(np.abs(move) > _STILL, np.abs(move), 1.0), np.nan)
    dt = np.diff(t)
    if result.mode == "sampled":
        # u[k] is held over [t_k, t_k+1): the integral of u^2 is a plain sum
        effort = (u[:-1] ** 2 * dt[:, None]).sum(axis=0)
    else:
        effort = np.trapezoid(u**2, t, axis=0) if t.shape[0] > 1 else np.zeros(q.shape[1])
    abs_work = np.trapezoid(np.abs(u * qd), t, axis=0) if t.shape[0] > 1 else np.zeros(q.shape[1])
    return TrackingMetrics(
        rms_error=result.rms_error,  # the Result defines the error statistics, once
        max_error=result.max_error,
        final_error=result.final_error,
        settling_time=settling_time(result, tolerance=tolerance),
        overshoot=overshoot,
        overshoot_ratio=ratio,
        effort=effort,
        abs_work=abs_work,
        peak_torque=np.max(np.abs(u), axis=0),
        duration=float(t[-1] - t[0]),
    )
