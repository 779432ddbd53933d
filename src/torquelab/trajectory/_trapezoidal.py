"""Trapezoidal velocity profiles (linear segments with parabolic blends, LSPB)."""

from __future__ import annotations

import numpy as np

from .._validation import check_finite_scalar, check_gain, strict_kwargs
from ._piecewise import PiecewisePolynomial, _readonly, build, fmt, joint_vector

__all__ = ["trapezoidal", "trapezoidal_min_duration"]


def _limits(q_start, q_end, qd_max, qdd_max):
    q0 = joint_vector(q_start, "q_start")
    n = q0.shape[0]
    q1 = joint_vector(q_end, "q_end", n)
    vmax = check_gain(qd_max, "qd_max", n)
    amax = check_gain(qdd_max, "qdd_max", n)
    return q0, q1, vmax, amax


# Relative to the duration, how short a cruise between two blends may be
# before it is taken as none (a triangle): well above the rounding in
# tb = v / a (a few ulps), far below any time a controller resolves.
_SNAP_RTOL = 1e-12


def _min_times(distance: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> np.ndarray:
    """Per joint, the shortest time to move ``distance`` (>= 0) from rest to rest.

    Limits far apart in scale (``qd_max = 1e300``) overflow the branch not
    taken; an inf time (``qd_max = 1e-300``) is refused by the callers.
    """
    with np.errstate(over="ignore", under="ignore"):
        cruising = distance >= vmax * (vmax / amax)  # long enough to reach vmax
        trapezoid = distance / vmax + vmax / amax
        triangle = 2.0 * np.sqrt(distance / amax)
    return np.where(cruising, trapezoid, triangle)


def _min_duration(distance: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> tuple[np.ndarray, float]:
    """Per-joint shortest times and their maximum [s], refused when that is not finite."""
    times = _min_times(distance, vmax, amax)
    longest = float(np.max(times))
    if not np.isfinite(longest):
        j = int(np.argmax(~np.isfinite(times)))
        raise ValueError(
            f"qd_max, qdd_max: expected limits under which every joint arrives in a finite time, got "
            f"qd_max={fmt(vmax)}, qdd_max={fmt(amax)}: joint {j}'s move of {distance[j]:.6g} would take "
            f"longer than float64 can count"
        )
    return times, longest


@strict_kwargs
def trapezoidal_min_duration(q_start, q_end, *, qd_max, qdd_max) -> float:
    """The shortest duration of a synchronised trapezoidal move.

    Parameters
    ----------
    q_start : array_like, shape (n,)
        Start positions [rad or m]; a scalar means one joint.
    q_end : array_like, shape (n,)
        End positions [rad or m].
    qd_max : float or array_like, shape (n,)
        Velocity limit per joint [rad/s or m/s], > 0; a scalar applies to
        every joint.
    qdd_max : float or array_like, shape (n,)
        Acceleration limit per joint [rad/s^2 or m/s^2], > 0; a scalar
        applies to every joint.

    Returns
    -------
    float
        ``max_j T_j`` [s], where ``T_j`` is the time joint ``j`` alone needs:
        ``D/qd_max + qd_max/qdd_max`` when it can reach ``qd_max``
        (``D qdd_max >= qd_max^2``), else ``2 sqrt(D / qdd_max)``, with
        ``D = |q_end - q_start|``.
    """
    q0, q1, vmax, amax = _limits(q_start, q_end, qd_max, qdd_max)
    return _min_duration(np.abs(q1 - q0), vmax, amax)[1]


@strict_kwargs
def trapezoidal(q_start, q_end, *, qd_max, qdd_max, duration=None) -> PiecewisePolynomial:
    """A trapezoidal velocity profile (LSPB), synchronised across joints.

    Each joint accelerates at its limit ``qdd_max``, cruises at a constant
    velocity, and decelerates at ``qdd_max`` to stop at ``q_end``; every
    joint starts at ``t = 0`` and arrives at ``t = duration``. Without
    ``duration`` the move takes the shortest time the limits allow
    (:func:`trapezoidal_min_duration`): the slowest joint moves time-optimally
    (it reaches ``qd_max``, or accelerates then decelerates at ``qdd_max``
    when the move is too short to reach it) and the others are slowed to
    arrive with it. With ``duration`` every joint is slowed to it.

    A joint slowed to a duration ``T`` keeps acceleration ``a = qdd_max``
    and cruises at the lowest velocity that covers its distance ``D`` in
    ``T``: the smaller root of ``v^2 / a - v T + D = 0``, which never exceeds
    ``qd_max`` when ``T`` is at least the shortest duration. Joints that
    share a duration but have different distances therefore blend for
    different times (the path is not a straight line in joint space).

    Parameters
    ----------
    q_start : array_like, shape (n,)
        Start positions [rad or m]; a scalar means one joint.
    q_end : array_like, shape (n,)
        End positions [rad or m].
    qd_max : float or array_like, shape (n,)
        Velocity limit per joint [rad/s or m/s], > 0; a scalar applies to
        every joint.
    qdd_max : float or array_like, shape (n,)
        Acceleration limit per joint [rad/s^2 or m/s^2], > 0; a scalar
        applies to every joint.
    duration : float, optional
        Time of the motion [s]. It must be at least the shortest duration the
        limits allow, else ``ValueError`` says what that is. Default: that
        shortest duration.

    Returns
    -------
    PiecewisePolynomial
        Piecewise quadratic; ``traj(t)`` gives the :class:`Reference` at ``t``
        [s], holding ``q_start`` for ``t < 0`` and ``q_end`` after the end.
        ``traj.duration`` is the duration [s]. When no joint moves and no
        duration is given, the duration is 0 and ``traj`` holds ``q_end``.

    Examples
    --------
    >>> traj = trapezoidal([0.0, 0.0], [2.0, 1.0], qd_max=1.0, qdd_max=2.0)
    >>> traj.duration
    2.5
    """
    q0, q1, vmax, amax = _limits(q_start, q_end, qd_max, qdd_max)
    n = q0.shape[0]
    delta = q1 - q0
    sign = np.sign(delta)
    D = np.abs(delta)
    T_own, T_min = _min_duration(D, vmax, amax)
    if duration is None:
        T = T_min
    else:
        T = check_finite_scalar(duration, "duration", positive=True)
        if T < T_min:
            raise ValueError(
                f"duration: expected at least {T_min!r} s, the shortest time in which every joint "
                f"reaches q_end within qd_max and qdd_max, got {T!r}"
            )
    label = (
        f"trapezoidal(q_start={fmt(q0)}, q_end={fmt(q1)}, qd_max={fmt(vmax)}, qdd_max={fmt(amax)}, "
        f"duration={T:g})"
    )
    if T == 0.0:  # nothing moves and no duration asked for
        return _Hold(q1, label)

    # Cruise velocity: the smaller root of v^2/a - v T + D = 0, written
    # 2 D / (T + sqrt(T^2 - 4 D / a)) to avoid cancellation for short moves.
    # Near a double root the root is ill-conditioned (an error of one ulp in
    # T^2 moves it by sqrt(ulp)), so a joint whose own shortest time is T
    # moves time-optimally by construction: cruise at qd_max, or peak at
    # sqrt(a D) on a triangle.
    #
    # Limits far apart in scale can overflow the branches np.where does not
    # take, and a duration beyond ~1e153 s overflows T * T: warnings off, and
    # build() refuses a profile that would evaluate to inf or NaN.
    with np.errstate(all="ignore"):
        disc = np.maximum(T * T - 4.0 * D / amax, 0.0)  # >= 0 up to rounding since T >= T_min
        v = np.where(T_own >= T, np.minimum(vmax, np.sqrt(amax * D)), 2.0 * D / (T + np.sqrt(disc)))
        v = np.minimum(v, vmax)
        a = np.where(D > 0, amax, 0.0)
        tb = np.divide(v, a, out=np.zeros(n), where=a > 0)  # blend time
        # A triangle's two blends meet at T / 2; rounding in v / a would leave a
        # cruise of a few ulps between them (a spurious qdd = 0 there).
        tb = np.where(T - 2.0 * tb <= _SNAP_RTOL * T, 0.5 * T, tb)

        breaks = np.unique(np.concatenate([[0.0, T], tb[D > 0], T - tb[D > 0]]))
        coef = np.empty((breaks.shape[0] - 1, 3, n))
        for k in range(breaks.shape[0] - 1):
            t = breaks[k]
            mid = 0.5 * (breaks[k] + breaks[k + 1])
            # Taylor coefficients at the segment start, from the phase formula
            # each joint is in at the segment's midpoint.
            accel = mid < tb
            decel = mid > T - tb
            q = np.where(
                accel, q0 + sign * 0.5 * a * t**2,
                np.where(decel, q1 - sign * 0.5 * a * (T - t) ** 2, q0 + sign * v * (t - 0.5 * tb)),
            )
            qd = np.where(accel, sign * a * t, np.where(decel, sign * a * (T - t), sign * v))
            qdd = np.where(accel, sign * a, np.where(decel, -sign * a, 0.0))
            coef[k] = np.stack([q, qd, 0.5 * qdd])
    if duration is None:
        argument, got = "qd_max, qdd_max", f"qd_max={fmt(vmax)}, qdd_max={fmt(amax)} (a move of {T:.6g} s)"
        what = "limits giving a move"
    else:
        argument, got, what = "duration", repr(T), "a duration"
    return build(breaks, coef, label=label, argument=argument, what=what, got=got)


class _Hold(PiecewisePolynomial):
    """A zero-duration move: holds ``q`` at all times (no segments)."""

    def __init__(self, q: np.ndarray, label: str) -> None:
        super().__init__([0.0, 1.0], np.zeros((1, 1, q.shape[0])) + q, label=label)
        self.duration = 0.0
        self.breaks = _readonly([0.0])
        self.coefficients = _readonly(np.zeros((0, 1, q.shape[0])))

    def compiled(self, n: int, t_final: float):
        """``(evaluate, data)`` of the held position (a setpoint's) for the compiled loop, or None: not compiled."""
        from . import _compiled

        return self._evaluator() if _compiled.exact(self, _Hold) else None

    def _evaluator(self):
        from . import _compiled

        return _compiled.setpoint, _compiled.data(self.q_end)

    def spec(self) -> dict:
        """The description of the equivalent :class:`~torquelab.trajectory.Setpoint` (what a hold is).

        Returns
        -------
        dict
        """
        from ._reference import Setpoint

        return Setpoint(self.q_end).spec()
