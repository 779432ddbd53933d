"""Periodic joint references, for tracking tests."""

from __future__ import annotations

import math

import numpy as np

from .._validation import check_finite_scalar, check_gain, check_vector, strict_kwargs
from ._piecewise import VALUE_LIMIT, _readonly, fmt, joint_vector
from ._reference import Trajectory

__all__ = ["Sinusoid", "sinusoid"]


def _broadcast(value, name: str, n: int) -> np.ndarray:
    """A scalar applies to every joint; otherwise a vector of length n."""
    try:
        scalar = np.ndim(value) == 0
    except (TypeError, ValueError):
        scalar = False
    if scalar:
        return np.full(n, check_finite_scalar(value, name))
    return check_vector(value, name, n)


class Sinusoid(Trajectory):
    """``q_j(t) = offset_j + amplitude_j sin(2 pi frequency_j t + phase_j)``.

    Defined for every ``t``, negative included (it never holds): a periodic
    reference has no end, so ``duration`` is ``math.inf``. Build one with
    :func:`sinusoid`.

    Parameters
    ----------
    amplitude : array_like, shape (n,)
        Amplitudes [rad or m], at least one joint.
    frequency : array_like, shape (n,)
        Frequencies [Hz], > 0.
    offset : array_like, shape (n,)
        Mean positions [rad or m].
    phase : array_like, shape (n,)
        Phases at ``t = 0`` [rad].

    Raises
    ------
    ValueError
        Naming the parameter, when a shape is wrong, a value is not finite,
        a frequency is not > 0, or ``(2 pi f)^2 A`` would overflow float64
        (the reference's values are finite at every finite ``t``).

    Attributes
    ----------
    n : int
        Number of joints.
    duration : float
        ``math.inf``.
    amplitude, frequency, offset, phase : ndarray, shape (n,)
        Read-only copies of the parameters.
    """

    def __init__(self, amplitude: np.ndarray, frequency: np.ndarray, offset: np.ndarray, phase: np.ndarray) -> None:
        amplitude = joint_vector(amplitude, "amplitude")
        n = amplitude.shape[0]
        frequency = check_gain(frequency, "frequency", n)
        offset = joint_vector(offset, "offset", n)
        phase = check_vector(phase, "phase", n)
        omega = 2.0 * math.pi * frequency
        with np.errstate(over="ignore"):
            gain = np.stack([amplitude, amplitude * omega, amplitude * omega**2])
        too_fast = ~np.all(np.abs(gain) <= VALUE_LIMIT, axis=0)
        if np.any(too_fast):
            j = int(np.argmax(too_fast))
            raise ValueError(
                f"frequency: expected frequencies for which qd = 2 pi f A and qdd = -(2 pi f)^2 A stay within "
                f"+-{VALUE_LIMIT:.4g} (finite in float64), got {float(frequency[j])!r} Hz for joint {j} of "
                f"amplitude {float(amplitude[j])!r}"
            )
        self.n = n
        self.duration = math.inf
        self.amplitude = _readonly(amplitude)
        self.frequency = _readonly(frequency)
        self.offset = _readonly(offset)
        self.phase = _readonly(phase)
        # q, qd and qdd are one sinusoid each, shifted by a quarter and a half
        # period: rows of gain * sin(omega t + phase) + bias (the compiled
        # evaluator trajectory._compiled.sinusoid, also behind evaluate). The phase is reduced to (-2 pi, 2 pi) (exactly:
        # fmod is exact), so that omega t + phase cannot overflow.
        p = np.fmod(phase, 2.0 * math.pi)
        self._omega = np.stack([omega, omega, omega])
        self._phase = np.stack([p, p + 0.5 * math.pi, p + math.pi])
        self._gain = gain
        self._bias = np.stack([offset, np.zeros(n), np.zeros(n)])
        # Beyond |t| = _t_wrap, omega t could overflow to inf (sin(inf) is
        # NaN): there t is first reduced modulo each joint's period. Below it
        # the formula is evaluated as written.
        self._t_wrap = VALUE_LIMIT / float(np.max(omega))
        self._period = np.stack([1.0 / frequency] * 3)

    def compiled(self, n: int, t_final: float):
        """``(evaluate, data)`` for the compiled loop (see ``trajectory._compiled``), or None: not compiled."""
        from . import _compiled

        if not _compiled.exact(self, Sinusoid):
            return None
        return self._evaluator()

    def _evaluator(self):
        from . import _compiled

        sine = np.zeros((6, 3, self.n))
        sine[0], sine[1], sine[2], sine[3] = self._gain, self._omega, self._phase, self._bias
        sine[4], sine[5] = self._period, self._t_wrap
        return _compiled.sinusoid, _compiled.data(c=sine)

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(q, qd, qdd)``, each of shape ``(n,)``, at time ``t`` [s] (new arrays)."""
        out = self._rows(t, self.n)
        return out[0], out[1], out[2]

    def __repr__(self) -> str:
        return (
            f"sinusoid(amplitude={fmt(self.amplitude)}, frequency={fmt(self.frequency)}, "
            f"offset={fmt(self.offset)}, phase={fmt(self.phase)})"
        )


@strict_kwargs
def sinusoid(amplitude, frequency, *, offset=None, phase=0.0) -> Sinusoid:
    """A sinusoidal reference per joint, for tracking tests.

    ``q_j(t) = offset_j + amplitude_j sin(2 pi frequency_j t + phase_j)``,
    with ``qd`` and ``qdd`` its exact derivatives; defined for all ``t``.

    Parameters
    ----------
    amplitude : array_like, shape (n,)
        Amplitudes [rad or m]; a scalar means one joint. Zero keeps a joint at
        its offset.
    frequency : float or array_like, shape (n,)
        Frequencies [Hz] (cycles per second, not rad/s), > 0; a scalar
        applies to every joint.
    offset : array_like, shape (n,), optional
        Mean positions [rad or m]; default zero.
    phase : float or array_like, shape (n,), optional
        Phases at ``t = 0`` [rad]; a scalar applies to every joint. Default 0,
        so every joint starts at its offset moving with velocity
        ``2 pi frequency amplitude``.

    Returns
    -------
    Sinusoid
        ``traj(t)`` gives the :class:`Reference` at ``t`` [s].

    Examples
    --------
    >>> traj = sinusoid([0.5, 0.2], 1.0, offset=[0.0, 1.0], phase=np.pi / 2)
    >>> np.round(traj(0.0).q, 12).tolist()
    [0.5, 1.2]
    """
    a = joint_vector(amplitude, "amplitude")
    n = a.shape[0]
    f = check_gain(frequency, "frequency", n)
    c = np.zeros(n) if offset is None else joint_vector(offset, "offset", n)
    p = _broadcast(phase, "phase", n)
    return Sinusoid(a, f, c, p)  # checks the combination (qdd finite)
