"""Exciting trajectories for identification: a finite Fourier series per joint (Swevers et al.)."""

from __future__ import annotations

import math

import numpy as np

from .._validation import check_finite_scalar, check_int, strict_kwargs
from ._periodic import _broadcast
from ._piecewise import VALUE_LIMIT, _readonly, fmt, joint_vector
from ._reference import Trajectory

__all__ = ["Fourier", "fourier"]

_GRID_PER_HARMONIC = 200  # grid points per period and harmonic: the sup-norm bound is within 1.6 % of the grid's


def _sup_bound(coeff_sin: np.ndarray, coeff_cos: np.ndarray, omega: np.ndarray, H: int) -> np.ndarray:
    """An upper bound of sup_t |sum_l a_l sin(w_l t) + b_l cos(w_l t)| per row, from a grid.

    By Bernstein's inequality |p'| <= H w0 sup|p| for a trigonometric polynomial of
    degree H, so between grid points h apart sup|p| <= max_grid |p| / (1 - pi H / N)
    with N = period / h points per period.
    """
    N = _GRID_PER_HARMONIC * H
    t = np.arange(N) / N * (2.0 * math.pi / omega[0])
    phase = np.outer(omega, t)
    values = coeff_sin @ np.sin(phase) + coeff_cos @ np.cos(phase)
    return np.abs(values).max(axis=1) / (1.0 - math.pi * H / N)


class Fourier(Trajectory):
    """``q_j(t) = center_j + sum_{l=1..H} a_jl sin(l w t) + b_jl cos(l w t)``, w = 2 pi base_frequency.

    The coefficients are drawn from ``numpy.random.default_rng(seed)`` and
    scaled per joint so that ``|q_j - center_j| <= amplitude_j``,
    ``|qd_j| <= qd_max_j`` and ``|qdd_j| <= qdd_max_j`` for all t (bounds by
    Bernstein's inequality on a fine grid, so they hold between grid points
    too; the tightest of the three is reached to within about 2 %). Periodic
    with period ``1 / base_frequency``; build one with :func:`fourier`.

    Parameters
    ----------
    center, amplitude : array_like, shape (n,)
        Mean position and the largest excursion from it [rad], amplitude > 0.
    harmonics : int
        H >= 1.
    base_frequency : float
        [Hz], > 0.
    qd_max, qdd_max : array_like, shape (n,), or None
        Velocity [rad/s] and acceleration [rad/s^2] bounds, > 0 (None: none).
    seed : int
        >= 0: same seed, same trajectory.

    Attributes
    ----------
    n : int
    duration : float
        ``math.inf``.
    coefficients : ndarray, shape (n, 2, H)
        ``[:, 0]`` the sine and ``[:, 1]`` the cosine coefficients [rad].
    """

    def __init__(self, center, amplitude, harmonics, base_frequency, qd_max, qdd_max, seed) -> None:
        center = joint_vector(center, "center")
        n = center.shape[0]
        amplitude = _broadcast(amplitude, "amplitude", n)
        if np.any(amplitude <= 0):
            raise ValueError(f"amplitude: expected > 0 per joint, got {amplitude.tolist()}")
        H = check_int(harmonics, "harmonics", minimum=1, maximum=1000)
        f0 = check_finite_scalar(base_frequency, "base_frequency", positive=True)
        bounds = []
        for name, value in (("qd_max", qd_max), ("qdd_max", qdd_max)):
            if value is None:
                bounds.append(None)
                continue
            arr = _broadcast(value, name, n)
            if np.any(arr <= 0):
                raise ValueError(f"{name}: expected > 0 per joint, got {arr.tolist()}")
            bounds.append(arr)
        seed = check_int(seed, "seed", minimum=0)
        rng = np.random.default_rng(seed)
        a, b = rng.normal(size=(2, n, H))
        omega = 2.0 * math.pi * f0 * np.arange(1, H + 1)
        if not omega[-1] <= math.sqrt(VALUE_LIMIT):  # qdd carries (H w0)^2
            raise ValueError(f"base_frequency: {f0!r} Hz with {H} harmonics makes qdd overflow; expected a smaller one")
        scale = amplitude / _sup_bound(a, b, omega, H)
        with np.errstate(over="ignore"):
            if bounds[0] is not None:  # qd = sum l w (a cos - b sin)
                scale = np.minimum(scale, bounds[0] / _sup_bound(-b * omega, a * omega, omega, H))
            if bounds[1] is not None:  # qdd = -sum (l w)^2 (a sin + b cos)
                scale = np.minimum(scale, bounds[1] / _sup_bound(a * omega**2, b * omega**2, omega, H))
        a, b = a * scale[:, None], b * scale[:, None]
        self.n, self.duration = n, math.inf
        self.center, self.amplitude = _readonly(center), _readonly(amplitude)
        self.harmonics, self.base_frequency, self.seed = H, f0, seed
        self.qd_max = None if bounds[0] is None else _readonly(bounds[0])
        self.qdd_max = None if bounds[1] is None else _readonly(bounds[1])
        self.coefficients = _readonly(np.stack([a, b], axis=1))
        self._omega, self._a, self._b = omega, a, b
        self._period = 1.0 / f0

    def evaluate(self, t: float):
        """Return ``(q, qd, qdd)``, each of shape ``(n,)``, at time ``t`` [s]."""
        t = math.fmod(t, self._period)  # periodic: keeps l w t small for any t
        s, c = np.sin(self._omega * t), np.cos(self._omega * t)
        a, b, w = self._a, self._b, self._omega
        q = self.center + a @ s + b @ c
        qd = (a * w) @ c - (b * w) @ s
        qdd = -((a * w**2) @ s + (b * w**2) @ c)
        return q, qd, qdd

    def __repr__(self) -> str:
        return (f"fourier(center={fmt(self.center)}, amplitude={fmt(self.amplitude)}, harmonics={self.harmonics}, "
                f"base_frequency={self.base_frequency:g}, seed={self.seed})")


@strict_kwargs
def fourier(center, amplitude, *, harmonics=5, base_frequency=0.1, qd_max=None, qdd_max=None, seed=0) -> Fourier:
    """An exciting reference for identification: a seeded finite Fourier series per joint.

    ``q_j(t) = center_j + sum_{l=1..H} a_jl sin(2 pi l f0 t) + b_jl cos(2 pi l f0 t)``,
    scaled so that ``|q - center| <= amplitude``, ``|qd| <= qd_max`` and
    ``|qdd| <= qdd_max`` at every t (see :class:`Fourier`). It does not start
    at rest: start a run at ``traj(0).q, traj(0).qd``.

    Parameters
    ----------
    center : array_like, shape (n,)
        Mean joint positions [rad].
    amplitude : float or array_like, shape (n,)
        Largest excursion from ``center`` [rad], > 0.
    harmonics : int
        Number of harmonics H, >= 1. Default 5.
    base_frequency : float
        f0 [Hz], > 0: the period is 1 / f0. Default 0.1.
    qd_max, qdd_max : float or array_like, shape (n,), optional
        Velocity and acceleration bounds, > 0.
    seed : int
        For the coefficients, >= 0. Default 0.

    Returns
    -------
    Fourier

    Examples
    --------
    >>> traj = fourier([0.0, 0.5], 0.3, qd_max=1.0, seed=1)
    >>> bool(abs(traj(3.0).q[1] - 0.5) <= 0.3)
    True
    """
    return Fourier(center, amplitude, harmonics, base_frequency, qd_max, qdd_max, seed)
