"""Multi-segment joint trajectories through via points."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from .._validation import check_vector, strict_kwargs
from ._piecewise import MAX_SEGMENTS, VALUE_LIMIT, PiecewisePolynomial, build, fmt, joint_vector

__all__ = ["via_points"]


def _points(points) -> np.ndarray:
    try:
        count = len(points)  # before any array of them is made
    except TypeError:
        count = 0
    if count > MAX_SEGMENTS + 1:  # one segment per pair of points
        raise ValueError(f"points: expected at most MAX_SEGMENTS + 1 = {MAX_SEGMENTS + 1} via points, got {count} "
                         "(the spline's tables grow as about 256 n bytes per point)")
    try:
        raw = np.asarray(points)
        if raw.dtype.kind not in "fiuO":  # booleans, strings, complex numbers
            raise TypeError(f"dtype {raw.dtype}")
        arr = np.array(raw, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"points: expected an (m, n) array of real numbers (m via points of n joints), got {points!r:.60}"
        ) from None
    if arr.ndim == 1:  # a sequence of scalars: one joint
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] < 2 or arr.shape[1] < 1:
        raise ValueError(f"points: expected shape (m, n) with m >= 2 via points, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"points: expected finite values, got {arr.tolist()}")
    if np.any(np.abs(arr) > VALUE_LIMIT):
        raise ValueError(
            f"points: expected entries of magnitude at most {VALUE_LIMIT:.4g} (room for float64 arithmetic), "
            f"got {np.abs(arr).max():.4g}"
        )
    return arr


@strict_kwargs
def via_points(points, times, *, qd_start=None, qd_end=None) -> PiecewisePolynomial:
    """A clamped cubic spline through via points: C2 (continuous q, qd, qdd).

    Each joint follows a cubic on every interval ``[times[i], times[i + 1]]``,
    passes through ``points[i]`` at ``times[i]``, and has continuous position,
    velocity and acceleration at the interior via points (the velocities at
    the via points are those of the clamped cubic spline, not the book's
    average-slope heuristic). The end velocities are ``qd_start`` and
    ``qd_end``; the end accelerations are whatever the spline needs, so the
    acceleration jumps when the trajectory starts and stops. With two points
    it is :func:`cubic`.

    Parameters
    ----------
    points : array_like, shape (m, n)
        The ``2 <= m <= MAX_SEGMENTS + 1`` (100,001) via points [rad or m],
        time-major; a 1-D array of length ``m`` means one joint. The count is
        checked before the spline's tables (GiB for 10^7 points) are built.
    times : array_like, shape (m,)
        When each point is reached [s]: strictly increasing, ``times[0] >= 0``.
        Before ``times[0]`` the trajectory holds ``points[0]``.
    qd_start, qd_end : array_like, shape (n,), optional
        Velocities at ``times[0]`` and ``times[-1]`` [rad/s or m/s]; default
        zero (start and end at rest).

    Returns
    -------
    PiecewisePolynomial
        ``m - 1`` cubic segments; ``traj.duration`` is ``times[-1]`` and
        ``points[-1]`` is held after it.

    Examples
    --------
    >>> traj = via_points([[0.0, 0.0], [1.0, 0.5], [0.0, 1.0]], [0.0, 1.0, 2.0])
    >>> traj(1.0).q.tolist()
    [1.0, 0.5]
    """
    y = _points(points)
    m, n = y.shape
    t = check_vector(times, "times", m)
    if t[0] < 0:
        raise ValueError(f"times: expected times[0] >= 0 (time starts at 0), got {float(t[0])!r}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise ValueError(
            f"times: expected strictly increasing times, got times[{i}] = {float(t[i])!r} "
            f"and times[{i + 1}] = {float(t[i + 1])!r}"
        )
    v0 = np.zeros(n) if qd_start is None else joint_vector(qd_start, "qd_start", n)
    v1 = np.zeros(n) if qd_end is None else joint_vector(qd_end, "qd_end", n)
    # Intervals too short for the distances overflow in scipy's divided
    # differences: warnings off, and build() refuses the spline naming times.
    with np.errstate(all="ignore"):
        slopes = np.diff(y, axis=0) / steps[:, None]
    if not np.all(np.isfinite(slopes)):  # CubicSpline would say "`dydx` must contain only finite values"
        i = int(np.argmax(~np.all(np.isfinite(slopes), axis=1)))
        raise ValueError(
            f"times: expected intervals long enough for the slopes between via points to stay finite in "
            f"float64, got times[{i}] = {float(t[i])!r} and times[{i + 1}] = {float(t[i + 1])!r} for a step of "
            f"{fmt(y[i + 1] - y[i])}"
        )
    with np.errstate(all="ignore"):
        spline = CubicSpline(t, y, axis=0, bc_type=((1, v0), (1, v1)))
    # scipy stores descending powers, shape (4, m - 1, n).
    coef = np.transpose(spline.c[::-1], (1, 0, 2))
    coef[:, 0, :] = y[:-1]  # exactly the via points at the segment starts
    label = f"via_points(m={m}, n={n}, times=[{t[0]:g} .. {t[-1]:g}], qd_start={fmt(v0)}, qd_end={fmt(v1)})"
    return build(t, coef, label=label, argument="times", what="intervals", got=f"{t.tolist()!r:.80}")
