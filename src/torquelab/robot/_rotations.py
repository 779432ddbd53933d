"""Rotations: Euler angles in the book's sense, the SO(3) log and exp, and pose checks.

Euler angles here are rotations about the current (moving) axes, as in
Spong, Hutchinson & Vidyasagar: ``"ZYX"`` is ``R = Rz(phi) Ry(theta) Rx(psi)``
with angles ``(phi, theta, psi)`` (roll-pitch-yaw read right to left), ``"ZYZ"``
is the book's Euler angles ``R = Rz(phi) Ry(theta) Rz(psi)``, ``"XYZ"`` is
``R = Rx(phi) Ry(theta) Rz(psi)``.

Angular velocity and Euler rates
--------------------------------
For ``R = R_i(a) R_j(b) R_k(c)`` (axes ``e_i, e_j, e_k``) the angular velocity
in world coordinates is, differentiating the product term by term,

    omega = e_i a' + R_i(a) e_j b' + R_i(a) R_j(b) e_k c' = T(phi) phi'

so ``T = [e_i, R_i(a) e_j, R_i(a) R_j(b) e_k]`` (:func:`euler_rate_matrix`).
Its determinant is ``-cos(theta)`` (ZYX, XYZ) or ``-sin(theta)`` (ZYZ) up to
sign: the representation is singular where the first and last axes line up
(ZYX and XYZ at ``theta = +-pi/2``, ZYZ at ``theta = 0, pi``), and there no
angle rates give a given omega. Differentiating once more,

    omega' = T phi'' + Tdot phi',
    Tdot phi' = a' b' (e_i x R_i e_j) + c' (a' e_i + b' R_i e_j) x (R_i R_j e_k),

which :func:`euler_motion` inverts for ``phi''``. The analytic Jacobian of
the book is then ``J_a = diag(I, T(phi)^-1) J_geometric``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import check_matrix, check_vector, strict_kwargs

__all__ = [
    "EULER_CONVENTIONS",
    "check_pose",
    "check_rotation",
    "euler_motion",
    "euler_rate_matrix",
    "euler_to_rotation",
    "rotation_angle",
    "rotation_exp",
    "rotation_log",
    "rotation_to_euler",
]

#: The Euler conventions torquelab knows: rotation axes, first to last, about the moving axes.
EULER_CONVENTIONS = ("ZYX", "ZYZ", "XYZ")
_AXIS = {"X": 0, "Y": 1, "Z": 2}
_EYE = np.eye(3)

# |det T(phi)| below this (|cos theta| or |sin theta|: the angular distance in
# rad to the representation's singularity, to first order) is refused: the
# Euler rates would be larger than 1e6 times the angular velocity.
EULER_SINGULARITY = 1e-6
# A rotation matrix may be off orthonormal by this much (max |R'R - I|, and
# |det R - 1|): room for a pose computed in float64 and printed with 8+ digits,
# far below any real modelling error.
ORTHONORMAL_TOL = 1e-6
# At gimbal lock (cos theta or sin theta below this) the first and last angles
# are not separate: the last is set to 0.
_GIMBAL = 1e-12


def _convention(value: Any, name: str = "euler") -> str:
    if not isinstance(value, str) or value not in EULER_CONVENTIONS:
        raise ValueError(f"{name}: expected one of {list(EULER_CONVENTIONS)} (rotations about the moving axes), "
                         f"got {value!r}")
    return value


def _axis_rotation(axis: int, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    if axis == 0:
        return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    if axis == 1:
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors (np.cross costs ten times more on vectors this small)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def check_rotation(value: Any, name: str = "rotation") -> np.ndarray:
    """Return ``value`` as a float64 rotation matrix, or raise ValueError naming ``name``.

    Parameters
    ----------
    value : array_like, shape (3, 3)
        Orthonormal with determinant +1 (to within 1e-6).
    name : str
        The argument's name, for the message.

    Returns
    -------
    ndarray, shape (3, 3)
        A copy.
    """
    R = check_matrix(value, name, (3, 3))
    off = float(np.abs(R.T @ R - _EYE).max())
    det = float(R[:, 0] @ _cross(R[:, 1], R[:, 2]))
    if off > ORTHONORMAL_TOL or abs(det - 1.0) > ORTHONORMAL_TOL:
        raise ValueError(f"{name}: expected a rotation matrix (R'R = I, det R = +1, to {ORTHONORMAL_TOL:g}), "
                         f"got max|R'R - I| = {off:.3g}, det R = {det:.6g}")
    return R


def check_pose(value: Any, name: str = "pose") -> np.ndarray:
    """Return ``value`` as a float64 rigid transform, or raise ValueError naming ``name``.

    Parameters
    ----------
    value : array_like, shape (4, 4)
        ``[[R, p], [0, 0, 0, 1]]`` with R a rotation matrix (to within 1e-6)
        and p [m].
    name : str
        The argument's name, for the message.

    Returns
    -------
    ndarray, shape (4, 4)
        A copy.
    """
    T = check_matrix(value, name, (4, 4))
    if not np.array_equal(T[3], [0.0, 0.0, 0.0, 1.0]):
        raise ValueError(f"{name}: expected a homogeneous transform with last row [0, 0, 0, 1], got {T[3].tolist()}")
    check_rotation(T[:3, :3], f"{name}[:3, :3]")
    return T


@strict_kwargs
def euler_to_rotation(angles, convention: str = "ZYX") -> np.ndarray:
    """The rotation matrix of three Euler angles (rotations about the moving axes).

    Parameters
    ----------
    angles : array_like, shape (3,)
        ``(phi, theta, psi)`` [rad].
    convention : {"ZYX", "ZYZ", "XYZ"}
        ``"ZYX"``: ``Rz(phi) Ry(theta) Rx(psi)``; ``"ZYZ"``: ``Rz(phi) Ry(theta) Rz(psi)``;
        ``"XYZ"``: ``Rx(phi) Ry(theta) Rz(psi)``.

    Returns
    -------
    ndarray, shape (3, 3)
    """
    convention = _convention(convention, "convention")
    a = check_vector(angles, "angles", 3)
    return _euler_to_rotation(a, convention)


def _euler_to_rotation(a: np.ndarray, convention: str) -> np.ndarray:
    i, j, k = (_AXIS[c] for c in convention)
    return _axis_rotation(i, a[0]) @ _axis_rotation(j, a[1]) @ _axis_rotation(k, a[2])


@strict_kwargs
def rotation_to_euler(rotation, convention: str = "ZYX") -> np.ndarray:
    """Euler angles of a rotation matrix: the inverse of :func:`euler_to_rotation`.

    The middle angle is in ``[-pi/2, pi/2]`` (ZYX, XYZ) or ``[0, pi]`` (ZYZ),
    the others in ``(-pi, pi]``. At the representation's singularity (gimbal
    lock: ZYX and XYZ at ``theta = +-pi/2``, ZYZ at ``theta = 0, pi``) only the
    sum or difference of the first and last angles is defined; the last is
    then returned as 0.

    Parameters
    ----------
    rotation : array_like, shape (3, 3)
        A rotation matrix.
    convention : {"ZYX", "ZYZ", "XYZ"}
        As in :func:`euler_to_rotation`.

    Returns
    -------
    ndarray, shape (3,)
        ``(phi, theta, psi)`` [rad].
    """
    convention = _convention(convention, "convention")
    return _rotation_to_euler(check_rotation(rotation), convention)


def _rotation_to_euler(R: np.ndarray, convention: str) -> np.ndarray:
    """The angles of R: the compiled ``_compiled_euler._angles`` (the one definition), called from Python."""
    from ._compiled_euler import CONVENTION_CODES, _angles

    return np.array(_angles(np.ascontiguousarray(R, dtype=float), CONVENTION_CODES[convention]))


def _singular(a: np.ndarray, convention: str, name: str, det: float) -> ValueError:
    where = "theta = 0 or pi" if convention == "ZYZ" else "theta = +-pi/2"
    return ValueError(
        f"{name}: the {convention} Euler angles {np.asarray(a).tolist()} are at the representation's singularity "
        f"({where}; |det T| = {abs(det):.3g} < {EULER_SINGULARITY:g}), where no angle rates give the "
        "angular velocity; use the geometric Jacobian (a rotation-vector error) or another convention")


def _rate_matrix(a: np.ndarray, convention: str, name: str) -> np.ndarray:
    """T(a), by the compiled ``_compiled_euler.euler_rate_matrix``; ValueError at the singularity."""
    from ._compiled_euler import CONVENTION_CODES, euler_rate_matrix

    T = np.empty((3, 3))
    if not euler_rate_matrix(np.ascontiguousarray(a, dtype=float), CONVENTION_CODES[convention], T):
        raise _singular(a, convention, name, float(np.linalg.det(T)))
    return T


@strict_kwargs
def euler_rate_matrix(angles, convention: str = "ZYX") -> np.ndarray:
    """T(phi) with ``omega = T(phi) phi_dot`` (omega in world coordinates).

    ``T = [e_i, R_i(phi) e_j, R_i(phi) R_j(theta) e_k]`` for the convention's
    axes ``i, j, k``. Raises ValueError at the representation's singularity.

    Parameters
    ----------
    angles : array_like, shape (3,)
        ``(phi, theta, psi)`` [rad].
    convention : {"ZYX", "ZYZ", "XYZ"}
        As in :func:`euler_to_rotation`.

    Returns
    -------
    ndarray, shape (3, 3)
    """
    convention = _convention(convention, "convention")
    return _rate_matrix(check_vector(angles, "angles", 3), convention, "angles")


def _euler_motion(R: np.ndarray, omega: np.ndarray, omega_dot: np.ndarray, convention: str, name: str):
    """``(angles, rates, accelerations)`` by the compiled ``_compiled_euler.euler_motion`` (the one definition);
    ValueError at the singularity."""
    from ._compiled_euler import CONVENTION_CODES, euler_motion as compiled_motion

    a, rates, accel = np.empty(3), np.empty(3), np.empty(3)
    R = np.ascontiguousarray(R, dtype=float)
    if not compiled_motion(R, np.ascontiguousarray(omega, dtype=float), np.ascontiguousarray(omega_dot, dtype=float),
                           CONVENTION_CODES[convention], a, rates, accel):
        _rate_matrix(a, convention, name)  # raises, with |det T|
    return a, rates, accel


@strict_kwargs
def euler_motion(rotation, omega, omega_dot, convention: str = "ZYX"):
    """Euler angles, rates and second derivatives of a rotating frame.

    From ``omega = T(phi) phi'`` and ``omega' = T phi'' + Tdot phi'`` (see the
    module docstring): ``phi' = T^-1 omega`` and
    ``phi'' = T^-1 (omega' - Tdot phi')``.

    Parameters
    ----------
    rotation : array_like, shape (3, 3)
        The frame's orientation R.
    omega : array_like, shape (3,)
        Its angular velocity in world coordinates [rad/s].
    omega_dot : array_like, shape (3,)
        Its angular acceleration in world coordinates [rad/s^2].
    convention : {"ZYX", "ZYZ", "XYZ"}
        As in :func:`euler_to_rotation`.

    Returns
    -------
    angles : ndarray, shape (3,)
        [rad], as :func:`rotation_to_euler` gives them.
    rates : ndarray, shape (3,)
        [rad/s].
    accelerations : ndarray, shape (3,)
        [rad/s^2].

    Raises
    ------
    ValueError
        At the representation's singularity.
    """
    convention = _convention(convention, "convention")
    R = check_rotation(rotation)
    w = check_vector(omega, "omega", 3)
    wd = check_vector(omega_dot, "omega_dot", 3)
    return _euler_motion(R, w, wd, convention, "rotation")


@strict_kwargs
def rotation_log(rotation) -> np.ndarray:
    """The rotation vector of R (the SO(3) log map): ``R = exp([w]x)``, ``|w| <= pi``.

    Parameters
    ----------
    rotation : array_like, shape (3, 3)
        A rotation matrix.

    Returns
    -------
    ndarray, shape (3,)
        Axis times angle [rad].
    """
    return np.array(pin.log3(check_rotation(rotation)))


@strict_kwargs
def rotation_exp(vector) -> np.ndarray:
    """The rotation matrix ``exp([w]x)`` of a rotation vector (Rodrigues' formula).

    Parameters
    ----------
    vector : array_like, shape (3,)
        Axis times angle [rad].

    Returns
    -------
    ndarray, shape (3, 3)
    """
    return np.array(pin.exp3(check_vector(vector, "vector", 3)))


@strict_kwargs
def rotation_angle(rotation_a, rotation_b) -> float:
    """The angle of the relative rotation ``R_a' R_b``, in [0, pi] [rad].

    Parameters
    ----------
    rotation_a, rotation_b : array_like, shape (3, 3)
        Rotation matrices.

    Returns
    -------
    float
    """
    Ra = check_rotation(rotation_a, "rotation_a")
    Rb = check_rotation(rotation_b, "rotation_b")
    return _angle(Ra.T @ Rb)


def _angle(R: np.ndarray) -> float:
    """The angle of R, accurate near 0 and pi (from |log|, not acos of the trace)."""
    return float(np.linalg.norm(pin.log3(R)))

