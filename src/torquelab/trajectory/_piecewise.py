"""Piecewise-polynomial joint trajectories: the one evaluator behind cubic,
quintic, minimum-jerk, trapezoidal and via-point references."""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np

from .._validation import check_vector
from ._reference import Trajectory

__all__ = ["PiecewisePolynomial"]


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


class PiecewisePolynomial(Trajectory):
    """A joint trajectory made of polynomial segments.

    On segment ``k``, ``breaks[k] <= t <= breaks[k + 1]``, joint ``j`` follows
    ``q_j(t) = sum_i coefficients[k, i, j] * (t - breaks[k])**i``. Before
    ``breaks[0]`` the trajectory holds the position at ``breaks[0]`` and after
    ``breaks[-1]`` (its ``duration``) the position at ``breaks[-1]``, both with
    zero velocity and acceleration. The segments themselves are evaluated on
    the closed interval, so ``traj(breaks[0])`` and ``traj(duration)`` return
    the polynomial's boundary velocity and acceleration even where they are
    not zero.

    Most users get one from :func:`cubic`, :func:`quintic`,
    :func:`minimum_jerk`, :func:`trapezoidal` or :func:`via_points`.

    Parameters
    ----------
    breaks : array_like, shape (K + 1,)
        Segment boundaries [s], strictly increasing, ``breaks[0] >= 0``.
    coefficients : array_like, shape (K, d + 1, n)
        Polynomial coefficients in ascending powers of the time since the
        start of the segment [rad / s^i or m / s^i]; ``d`` is the degree.
    label : str, optional
        What ``repr`` shows (the factories put the call that built it here).

    Attributes
    ----------
    n : int
        Number of joints.
    degree : int
        Polynomial degree ``d``.
    duration : float
        ``breaks[-1]`` [s]: the end point is held from then on.
    breaks : ndarray, shape (K + 1,)
        Read-only copy of ``breaks``.
    coefficients : ndarray, shape (K, d + 1, n)
        Read-only copy of ``coefficients``.
    q_start, q_end : ndarray, shape (n,)
        Positions at ``breaks[0]`` and at ``duration`` [rad or m].
    """

    def __init__(self, breaks, coefficients, *, label: str | None = None) -> None:
        breaks = check_vector(breaks, "breaks")
        try:
            c = np.asarray(coefficients, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError("coefficients: expected a (K, d + 1, n) array of real numbers") from None
        if breaks.shape[0] < 2:
            raise ValueError(f"breaks: expected at least 2 segment boundaries, got {breaks.shape[0]}")
        if breaks[0] < 0:
            raise ValueError(f"breaks: expected breaks[0] >= 0 (time starts at 0), got {breaks[0]}")
        if np.any(np.diff(breaks) <= 0):
            raise ValueError(f"breaks: expected strictly increasing times, got {breaks.tolist()}")
        K = breaks.shape[0] - 1
        if c.ndim != 3 or c.shape[0] != K or c.shape[1] < 1 or c.shape[2] < 1:
            raise ValueError(f"coefficients: expected shape ({K}, d + 1, n), got shape {c.shape}")
        if not np.all(np.isfinite(c)):
            raise ValueError("coefficients: expected finite values")
        self.n = c.shape[2]
        self.degree = c.shape[1] - 1
        self.breaks = _readonly(breaks)
        self.coefficients = _readonly(c)
        self.duration = float(breaks[-1])
        self._label = label
        self._breaks = breaks.tolist()
        self._t0 = self._breaks[0]
        self._K = K
        # Per segment, one (3 n, d + 1) matrix whose row r n + j holds the
        # coefficients of the r-th derivative of joint j (ascending powers,
        # zero-padded): one matrix-vector product with [1, tau, tau^2, ...]
        # gives q, qd and qdd together, the cheapest evaluation in NumPy.
        d = self.degree
        deriv = np.zeros((3, K, d + 1, self.n))
        deriv[0] = c
        for r in (1, 2):
            for i in range(r, d + 1):
                deriv[r, :, i - r] = math.perm(i, r) * c[:, i]
        self._stacked = np.ascontiguousarray(deriv.transpose(1, 0, 3, 2).reshape(K, 3 * self.n, d + 1))
        self._powers = np.arange(d + 1, dtype=np.float64)
        q_start = c[0, 0]
        q_end = self._segment(K - 1, self._breaks[-1] - self._breaks[-2])[0]
        zero = _readonly(np.zeros(self.n))
        self.q_start = _readonly(q_start)
        self.q_end = _readonly(q_end)
        self._hold_start = (self.q_start, zero, zero)
        self._hold_end = (self.q_end, zero, zero)

    def _segment(self, k: int, tau: float) -> np.ndarray:
        return self._stacked[k].dot(tau ** self._powers).reshape(3, self.n)

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(q, qd, qdd)``, each of shape ``(n,)``, at time ``t`` [s].

        The held values before the start and after the end are read-only
        arrays shared between calls; the others are new arrays.
        """
        if t < self._t0:
            return self._hold_start
        if t > self.duration:
            return self._hold_end
        k = bisect_right(self._breaks, t) - 1
        if k >= self._K:
            k = self._K - 1
        out = self._segment(k, t - self._breaks[k])
        return out[0], out[1], out[2]

    def __repr__(self) -> str:
        if self._label is not None:
            return self._label
        return f"PiecewisePolynomial(n={self.n}, degree={self.degree}, segments={self._K}, duration={self.duration:g})"


def joint_vector(value, name: str, n: int | None = None) -> np.ndarray:
    """A float64 joint vector; a scalar means one joint when ``n`` is not yet known."""
    if n is None:
        try:
            n = 1 if np.ndim(value) == 0 else None
        except (TypeError, ValueError):  # a ragged list: check_vector says so
            pass
    return check_vector(value, name, n)


def fmt(a: np.ndarray) -> str:
    """A short list for a repr."""
    return "[" + ", ".join(f"{x:.6g}" for x in a) + "]"
