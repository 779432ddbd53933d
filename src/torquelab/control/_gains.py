"""Gain matrices for the laws of SHV section 8.4-8.5: a scalar, a vector (diagonal) or an SPD matrix."""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from .._validation import _real_array, check_finite_scalar

__all__ = ["spd_gain", "nonnegative", "error_system_P"]

_SYMMETRY = 1e-10  # relative asymmetry accepted in a gain matrix (round-off of a product)


def spd_gain(value, name: str, n: int) -> np.ndarray:
    """``value`` as a symmetric positive definite (n, n) matrix: a scalar is ``s I``, a vector ``diag(v)``."""
    try:
        arr = _real_array(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a positive scalar, a vector of {n} or a symmetric positive definite "
                         f"({n}, {n}) matrix, got {value!r:.60}") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite values, got {arr.tolist()!r:.80}")
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.ndim == 1:
        if arr.shape != (n,):
            raise ValueError(f"{name}: expected a scalar, shape ({n},) or ({n}, {n}), got shape {arr.shape}")
        if np.any(arr <= 0):
            raise ValueError(f"{name}: expected positive entries (a positive definite gain), got {arr.tolist()!r:.80}")
        return np.diag(arr)
    if arr.shape != (n, n):
        raise ValueError(f"{name}: expected a scalar, shape ({n},) or ({n}, {n}), got shape {arr.shape}")
    if not np.allclose(arr, arr.T, rtol=_SYMMETRY, atol=_SYMMETRY * np.abs(arr).max()):
        raise ValueError(f"{name}: expected a symmetric matrix, got one with |G - G'| = {np.abs(arr - arr.T).max():.3g}")
    arr = 0.5 * (arr + arr.T)
    lam = np.linalg.eigvalsh(arr)
    if lam[0] <= 0:
        raise ValueError(f"{name}: expected a positive definite matrix, got smallest eigenvalue {lam[0]:.3g}")
    return arr


def nonnegative(value, name: str) -> float:
    """A finite scalar >= 0."""
    return check_finite_scalar(value, name, nonnegative=True)


def error_system_P(kp: np.ndarray, kd: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """P of ``A' P + P A = -Q`` for ``A = [[0, I], [-Kp, -Kd]]`` (x = [e; edot], e = q - q_des)."""
    n = kp.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-kp, -kd]])
    P = solve_continuous_lyapunov(A.T, -Q)
    return 0.5 * (P + P.T)
