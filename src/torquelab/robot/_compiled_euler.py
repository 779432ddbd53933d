"""The Euler-angle kinematics, compiled (numba): the one definition behind :mod:`torquelab.robot._rotations`.

:func:`euler_motion` (angles, rates and second derivatives of a rotating
frame) and :func:`euler_rate_matrix` (T(phi)) run inside the task-space laws'
compiled steps, and the public Python functions (``rotation_to_euler``,
``euler_rate_matrix``, ``euler_motion`` and the robot's analytic Jacobian)
call them from Python. The convention is an int code (its index in
``EULER_CONVENTIONS``: 0 ``"ZYX"``, 1 ``"ZYZ"``, 2 ``"XYZ"``), results go into
arrays the caller owns, nothing is allocated, and at the representation's
singularity (``|det T| < EULER_SINGULARITY``) these return False (the Python
functions then raise). The inputs are not validated (the public Python
functions check R, omega and omega_dot once).

The two linear solves ``T^-1 omega`` and ``T^-1 (omega_dot - Tdot phi')`` are
Cramer's rule in closed form: with ``T = [c1, c2, c3]``,
``det T = c1 . (c2 x c3)`` and the rows of ``T^-1`` are
``(c2 x c3, c3 x c1, c1 x c2) / det T``; backward stable on these
well-scaled unit columns (tests/robot/test_compiled_twins.py compares them with
LU on random and near-singular inputs, an independent path written there).

Its numba cache is stamped with all of torquelab's compiled files
(``torquelab._jit``), so the laws that call it recompile when it changes.
"""

from __future__ import annotations

import math

import numpy as np
from .._jit import jit

from ._rotations import _GIMBAL, EULER_CONVENTIONS, EULER_SINGULARITY

__all__ = ["CONVENTION_CODES", "euler_motion", "euler_rate_matrix"]

#: The int code of each convention name: its index in ``EULER_CONVENTIONS``.
CONVENTION_CODES = {name: code for code, name in enumerate(EULER_CONVENTIONS)}
_ZYX, _ZYZ, _XYZ = CONVENTION_CODES["ZYX"], CONVENTION_CODES["ZYZ"], CONVENTION_CODES["XYZ"]
# the axes (i, j, k) of each code, as ``_AXIS[c] for c in convention``
_AXES = np.array([[{"X": 0, "Y": 1, "Z": 2}[c] for c in name] for name in EULER_CONVENTIONS], dtype=np.int64)
_AXES.setflags(write=False)


@jit
def _axis_rotation(axis, angle):
    """``_rotations._axis_rotation`` as a row-major 9-tuple."""
    c, s = math.cos(angle), math.sin(angle)
    if axis == 0:
        return (1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
    if axis == 1:
        return (c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
    return (c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)


@jit
def _angles(R, conv):
    """``_rotations._rotation_to_euler`` (same operations): ``(phi, theta, psi)`` [rad]."""
    if conv == _ZYX:
        c = math.hypot(R[0, 0], R[1, 0])
        theta = math.atan2(-R[2, 0], c)
        if c > _GIMBAL:
            return math.atan2(R[1, 0], R[0, 0]), theta, math.atan2(R[2, 1], R[2, 2])
        return math.atan2(-R[0, 1], R[1, 1]), theta, 0.0
    if conv == _ZYZ:
        s = math.hypot(R[0, 2], R[1, 2])
        theta = math.atan2(s, R[2, 2])
        if s > _GIMBAL:
            return math.atan2(R[1, 2], R[0, 2]), theta, math.atan2(R[2, 1], -R[2, 0])
        return math.atan2(-R[0, 1], R[1, 1]), theta, 0.0
    c = math.hypot(R[0, 0], R[0, 1])
    theta = math.atan2(R[0, 2], c)
    if c > _GIMBAL:
        return math.atan2(-R[1, 2], R[2, 2]), theta, math.atan2(-R[0, 1], R[0, 0])
    return math.atan2(R[2, 1], R[1, 1]), theta, 0.0


@jit
def _columns(a0, a1, conv):
    """``_rotations._columns``: the columns e_i, R_i(a0) e_j, R_i(a0) R_j(a1) e_k of T, as 9 scalars."""
    i, j, k = _AXES[conv, 0], _AXES[conv, 1], _AXES[conv, 2]
    Ri = _axis_rotation(i, a0)
    Rj = _axis_rotation(j, a1)
    x1 = 1.0 if i == 0 else 0.0
    y1 = 1.0 if i == 1 else 0.0
    z1 = 1.0 if i == 2 else 0.0
    x2, y2, z2 = Ri[j], Ri[3 + j], Ri[6 + j]
    # column k of Ri @ Rj, each entry summed over the inner index 0, 1, 2 as a matrix product does
    x3 = Ri[0] * Rj[k] + Ri[1] * Rj[3 + k] + Ri[2] * Rj[6 + k]
    y3 = Ri[3] * Rj[k] + Ri[4] * Rj[3 + k] + Ri[5] * Rj[6 + k]
    z3 = Ri[6] * Rj[k] + Ri[7] * Rj[3 + k] + Ri[8] * Rj[6 + k]
    return x1, y1, z1, x2, y2, z2, x3, y3, z3


@jit
def euler_rate_matrix(phi, conv, T_out):
    """T(phi) with ``omega = T(phi) phi_dot``: the compiled ``_rotations._rate_matrix``.

    ``T = [e_i, R_i(phi_0) e_j, R_i(phi_0) R_j(phi_1) e_k]`` for the axes
    ``i, j, k`` of the convention.

    Parameters
    ----------
    phi : ndarray, shape (3,)
        Euler angles ``(phi, theta, psi)`` [rad], float64.
    conv : int
        The convention's index in ``EULER_CONVENTIONS``: 0 ``"ZYX"``, 1 ``"ZYZ"``,
        2 ``"XYZ"`` (``CONVENTION_CODES``).
    T_out : ndarray, shape (3, 3)
        Written with T [dimensionless] whenever ``conv`` is valid, also at the
        singularity (where the Python raises instead of returning it).

    Returns
    -------
    bool
        False where ``_rate_matrix`` raises: at the representation's
        singularity, ``|det T| < EULER_SINGULARITY`` (ZYX and XYZ at
        ``theta = +-pi/2``, ZYZ at ``theta = 0, pi``); also for an unknown
        ``conv`` (T_out then untouched). True otherwise.
    """
    if conv < 0 or conv > 2:
        return False
    x1, y1, z1, x2, y2, z2, x3, y3, z3 = _columns(phi[0], phi[1], conv)
    T_out[0, 0], T_out[0, 1], T_out[0, 2] = x1, x2, x3
    T_out[1, 0], T_out[1, 1], T_out[1, 2] = y1, y2, y3
    T_out[2, 0], T_out[2, 1], T_out[2, 2] = z1, z2, z3
    det = x1 * (y2 * z3 - z2 * y3) + y1 * (z2 * x3 - x2 * z3) + z1 * (x2 * y3 - y2 * x3)
    return not abs(det) < EULER_SINGULARITY  # the Python's test, NaN included (NaN is not refused there)


@jit
def euler_motion(R, omega, omega_dot, conv, phi_out, phid_out, phidd_out):
    """Euler angles, rates and second derivatives of a rotating frame: the compiled ``_rotations._euler_motion``.

    ``phi`` as ``rotation_to_euler`` gives it, ``phi' = T^-1 omega`` and
    ``phi'' = T^-1 (omega' - Tdot phi')`` with
    ``Tdot phi' = a' b' (c1 x c2) + c' (a' c1 + b' c2) x c3`` (``T = [c1, c2, c3]``,
    ``phi' = (a', b', c')``; see the ``_rotations`` module docstring).

    Parameters
    ----------
    R : ndarray, shape (3, 3)
        The frame's orientation, a rotation matrix (not checked), float64.
    omega : ndarray, shape (3,)
        Its angular velocity in world coordinates [rad/s].
    omega_dot : ndarray, shape (3,)
        Its angular acceleration in world coordinates [rad/s^2].
    conv : int
        The convention's index in ``EULER_CONVENTIONS``: 0 ``"ZYX"``, 1 ``"ZYZ"``,
        2 ``"XYZ"`` (``CONVENTION_CODES``).
    phi_out : ndarray, shape (3,)
        Written with the angles ``(phi, theta, psi)`` [rad], also at the singularity.
    phid_out : ndarray, shape (3,)
        Written with the rates [rad/s]; NaN where False is returned.
    phidd_out : ndarray, shape (3,)
        Written with the second derivatives [rad/s^2]; NaN where False is returned.

    Returns
    -------
    bool
        False where ``_euler_motion`` raises: at the representation's
        singularity, ``|det T| < EULER_SINGULARITY``; also for an unknown
        ``conv`` (the outputs then untouched). True otherwise.
    """
    if conv < 0 or conv > 2:
        return False
    a0, a1, a2 = _angles(R, conv)
    phi_out[0], phi_out[1], phi_out[2] = a0, a1, a2
    x1, y1, z1, x2, y2, z2, x3, y3, z3 = _columns(a0, a1, conv)
    # c2 x c3, c3 x c1, c1 x c2: det T times the rows of T^-1
    px, py, pz = y2 * z3 - z2 * y3, z2 * x3 - x2 * z3, x2 * y3 - y2 * x3
    qx, qy, qz = y3 * z1 - z3 * y1, z3 * x1 - x3 * z1, x3 * y1 - y3 * x1
    rx, ry, rz = y1 * z2 - z1 * y2, z1 * x2 - x1 * z2, x1 * y2 - y1 * x2
    det = x1 * px + y1 * py + z1 * pz
    if abs(det) < EULER_SINGULARITY:
        for m in range(3):
            phid_out[m] = np.nan
            phidd_out[m] = np.nan
        return False
    w0, w1, w2 = omega[0], omega[1], omega[2]
    d0 = (px * w0 + py * w1 + pz * w2) / det
    d1 = (qx * w0 + qy * w1 + qz * w2) / det
    d2 = (rx * w0 + ry * w1 + rz * w2) / det
    # Tdot phi' = d0 d1 (c1 x c2) + d2 (d0 c1 + d1 c2) x c3, in the Python's order
    d01 = d0 * d1
    ux, uy, uz = d0 * x1 + d1 * x2, d0 * y1 + d1 * y2, d0 * z1 + d1 * z2
    tx = d01 * rx + d2 * (uy * z3 - uz * y3)
    ty = d01 * ry + d2 * (uz * x3 - ux * z3)
    tz = d01 * rz + d2 * (ux * y3 - uy * x3)
    b0, b1, b2 = omega_dot[0] - tx, omega_dot[1] - ty, omega_dot[2] - tz
    phid_out[0], phid_out[1], phid_out[2] = d0, d1, d2
    phidd_out[0] = (px * b0 + py * b1 + pz * b2) / det
    phidd_out[1] = (qx * b0 + qy * b1 + qz * b2) / det
    phidd_out[2] = (rx * b0 + ry * b1 + rz * b2) / det
    return True
