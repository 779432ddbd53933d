"""Base (identifiable) parameters: a minimal set of combinations of theta.

Many columns of the regressor Y(q, qd, qdd) are zero or linear combinations of
others for every motion (a link's mass about a joint axis that only turns, the
armature of joint 1 and the inertia of link 1 about the same axis, ...). The
base parameters are the standard way out (Gautier and Khalil): stack Y at many
random states into W, keep the columns that are independent of the columns
before them (an unpivoted QR of the column-normalised W: |R_jj| is the distance
of column j from the span of the earlier ones), and write each dropped column
as a combination of the kept ones, ``W_d = W_b K``. Then for every motion

    Y theta = Y_b theta_b,    theta_b = theta_kept + K theta_dropped = P theta,

with Y_b = Y[:, kept] of full column rank. The relations depend on the
kinematics and the direction of gravity only, not on the inertial values: two
robots that differ by ``with_parameters``, ``with_payload`` or ``perturbed``
share their base parameters' definition.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

__all__ = ["BaseParameters", "base_parameters"]

_SAMPLES_PER_PARAMETER = 3  # random states per parameter (rows n * S >> 13 n columns)
_INDEPENDENT = 1e-7  # a unit column this far from the span of the earlier ones is independent
_ZERO_COLUMN = 1e-10  # a column this small against the largest is round-off (e.g. 1e-15 vs 10)
_ZERO_COEFF = 1e-9  # |K_ij| below this (relative to the largest) is an exact zero, round-off removed


@dataclass(frozen=True, eq=False)
class BaseParameters:
    """The base parameters of a robot: ``Y theta == Y[:, independent] @ (P @ theta)``.

    Get them with :meth:`torquelab.Robot.base_parameters`.

    Attributes
    ----------
    names : tuple of str
        One per base parameter: the combination of standard parameters it is,
        e.g. ``"Izz_j1 + armature_j1 + 0.18 m_j2"``.
    independent : ndarray of int, shape (p,)
        Indices into theta (and into the regressor's columns) of the kept parameters.
    P : ndarray, shape (p, 13 n)
        The map from theta to the base parameters: ``theta_b = P @ theta``.
    standard_names : tuple of str
        The names of theta (``Robot.parameter_names``).
    """

    names: tuple[str, ...]
    independent: np.ndarray
    P: np.ndarray
    standard_names: tuple[str, ...]

    @property
    def size(self) -> int:
        """Number of base parameters p."""
        return len(self.names)

    def values(self, theta) -> np.ndarray:
        """theta_b = P theta, shape (p,).

        Parameters
        ----------
        theta : array_like, shape (13 n,)
            Standard parameters (``Robot.parameters``).

        Returns
        -------
        ndarray, shape (p,)
        """
        from .._validation import check_vector

        return self.P @ check_vector(theta, "theta", self.P.shape[1])

    def regressor(self, Y) -> np.ndarray:
        """Y_b, the base columns of a regressor: shape (..., p) from (..., 13 n).

        Parameters
        ----------
        Y : array_like, shape (..., 13 n)
            A regressor (``Robot.regressor``), or stacked regressors.

        Returns
        -------
        ndarray, shape (..., p)
        """
        Y = np.asarray(Y, dtype=float)
        if Y.ndim < 1 or Y.shape[-1] != self.P.shape[1]:
            raise ValueError(f"Y: expected a last axis of {self.P.shape[1]} columns, got shape {Y.shape}")
        return Y[..., self.independent]

    def __repr__(self) -> str:
        return f"BaseParameters(p={self.size} of {self.P.shape[1]})"


def _format(coeff: float, name: str) -> str:
    if abs(coeff - 1.0) < _ZERO_COEFF:
        return name
    if abs(coeff + 1.0) < _ZERO_COEFF:
        return f"-{name}"
    return f"{coeff:.6g} {name}"


def base_parameters(kernel, n: int, lower: np.ndarray, upper: np.ndarray, names: tuple[str, ...],
                    seed: int = 0) -> BaseParameters:
    """The base parameters from a kernel's regressor at random states (see the module docstring)."""
    rng = np.random.default_rng(seed)
    p_all = 13 * n
    S = max(10, _SAMPLES_PER_PARAMETER * p_all // n)
    lo = np.where(np.isfinite(lower), lower, -np.pi)
    hi = np.where(np.isfinite(upper), upper, np.pi)
    W = np.empty((S * n, p_all))
    for s in range(S):
        q = rng.uniform(lo, hi)
        qd, qdd = rng.normal(size=(2, n))
        W[s * n : (s + 1) * n] = kernel.regressor(q, qd, qdd)
    norms = np.linalg.norm(W, axis=0)
    nonzero = norms > _ZERO_COLUMN * norms.max()  # a column of round-off is a zero column
    Wn = np.where(nonzero, W / np.where(nonzero, norms, 1.0), 0.0)
    R = scipy.linalg.qr(Wn, mode="r")[0]
    diag = np.abs(np.diag(R))
    kept = np.nonzero(nonzero & (diag > _INDEPENDENT))[0]
    dropped = np.setdiff1d(np.arange(p_all), kept)
    Wb = W[:, kept]
    K = np.linalg.lstsq(Wb, W[:, dropped], rcond=None)[0] if dropped.size else np.zeros((kept.size, 0))
    K[np.abs(K) < _ZERO_COEFF * max(1.0, float(np.abs(K).max(initial=0.0)))] = 0.0
    P = np.zeros((kept.size, p_all))
    P[np.arange(kept.size), kept] = 1.0
    P[:, dropped] = K
    base_names = []
    for i, j in enumerate(kept):
        terms = [names[j]] + [_format(K[i, d], names[col]) for d, col in enumerate(dropped) if K[i, d] != 0.0]
        base_names.append(" + ".join(terms).replace("+ -", "- "))
    kept.setflags(write=False)
    P.setflags(write=False)
    return BaseParameters(names=tuple(base_names), independent=kept, P=P, standard_names=tuple(names))
