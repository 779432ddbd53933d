"""Compiled (numba) twin of :func:`torquelab.control.adaptive.project_physical`.

:func:`project_physical_into` projects each link's 10 inertial parameters onto
the realisable rigid bodies (its 4x4 pseudo-inertia ``J`` positive
semi-definite: the negative eigenvalues of ``J`` clipped at zero, the nearest
such ``J`` in the Frobenius norm) and clips the 3 n joint parameters
(armature, damping, Coulomb) at zero, with the same rules as the Python: a
link whose smallest computed eigenvalue is ``>= 0`` is copied bit for bit,
any other is rebuilt from the clipped ``J``. The eigendecomposition is
``np.linalg.eigh`` (LAPACK ``syevd`` on the lower triangle, as NumPy's), the
one allocation per link; ``V diag(max(w, 0)) V'`` is summed over the
eigenvalues in ascending order, as the Python's matrix product, so the two
agree to round-off (~1e-16 of the link's largest parameter). The result does
not depend on the signs (or, for a repeated eigenvalue, the basis) of the
eigenvectors: each term ``max(w_c, 0) v_c v_c'`` is invariant.

Its numba cache is stamped with all of torquelab's compiled files
(``torquelab._jit``), so the laws that call it recompile when it changes.
"""

from __future__ import annotations

import numpy as np
from .._jit import jit

__all__ = ["project_physical_into"]


@jit
def project_physical_into(theta, n, out):
    """The nearest physically consistent parameter vector, written into ``out``.

    The compiled ``torquelab.control.adaptive.project_physical(theta, n)``;
    ``out`` may be ``theta`` itself (in place).

    Parameters
    ----------
    theta : ndarray, shape (13 n,)
        Parameters as ``Robot.parameters``, float64, finite: per link
        ``m`` [kg], ``m c`` [kg m] (3), ``I_o`` [kg m^2] (``Ixx, Ixy, Iyy, Ixz,
        Iyz, Izz``), then armature [kg m^2], damping [N m s/rad] and Coulomb
        [N m] per joint. NaN or inf makes ``eigh`` raise (``LinAlgError``),
        as in the Python.
    n : int
        Number of joints (links).
    out : ndarray, shape (13 n,)
        Written with the projected parameters, in the units of ``theta``.

    Returns
    -------
    None
    """
    for m in range(theta.shape[0]):
        out[m] = theta[m]
    J = np.zeros((4, 4))
    for k in range(n):
        b = 10 * k
        mass, hx, hy, hz = out[b], out[b + 1], out[b + 2], out[b + 3]
        ixx, ixy, iyy, ixz, iyz, izz = out[b + 4], out[b + 5], out[b + 6], out[b + 7], out[b + 8], out[b + 9]
        half = 0.5 * (ixx + iyy + izz)  # 0.5 * np.trace(I_o)
        # J = [[tr(I_o)/2 1 - I_o, h], [h', m]], written as the Python's 0.5 tr 1 - I_o
        J[0, 0], J[0, 1], J[0, 2] = half * 1.0 - ixx, half * 0.0 - ixy, half * 0.0 - ixz
        J[1, 0], J[1, 1], J[1, 2] = half * 0.0 - ixy, half * 1.0 - iyy, half * 0.0 - iyz
        J[2, 0], J[2, 1], J[2, 2] = half * 0.0 - ixz, half * 0.0 - iyz, half * 1.0 - izz
        J[0, 3], J[1, 3], J[2, 3] = hx, hy, hz
        J[3, 0], J[3, 1], J[3, 2] = hx, hy, hz
        J[3, 3] = mass
        w, V = np.linalg.eigh(J)
        if w[0] >= 0.0:
            continue
        # the entries of (V * max(w, 0)) @ V' that the Python reads: S = J[:3, :3], J[:3, 3], J[3, 3]
        s00 = s01 = s11 = s02 = s12 = s22 = 0.0
        j03 = j13 = j23 = j33 = 0.0
        for c in range(4):
            lam = max(w[c], 0.0)
            a0, a1, a2, a3 = V[0, c] * lam, V[1, c] * lam, V[2, c] * lam, V[3, c] * lam
            v0, v1, v2, v3 = V[0, c], V[1, c], V[2, c], V[3, c]
            s00 += a0 * v0
            s01 += a0 * v1
            s11 += a1 * v1
            s02 += a0 * v2
            s12 += a1 * v2
            s22 += a2 * v2
            j03 += a0 * v3
            j13 += a1 * v3
            j23 += a2 * v3
            j33 += a3 * v3
        tr = s00 + s11 + s22  # I_o = tr(S) 1 - S inverts S = tr(I_o)/2 1 - I_o, since tr(S) = tr(I_o)/2
        out[b], out[b + 1], out[b + 2], out[b + 3] = j33, j03, j13, j23
        out[b + 4], out[b + 5], out[b + 6] = tr * 1.0 - s00, tr * 0.0 - s01, tr * 1.0 - s11
        out[b + 7], out[b + 8], out[b + 9] = tr * 0.0 - s02, tr * 0.0 - s12, tr * 1.0 - s22
    for m in range(10 * n, theta.shape[0]):
        if out[m] < 0.0:  # np.maximum(x, 0): NaN stays NaN
            out[m] = 0.0
