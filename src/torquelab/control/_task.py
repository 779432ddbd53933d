"""What the task-space laws share: the task error, the task acceleration a_X, the damped inverses.

Task error and the desired task acceleration
--------------------------------------------
With the tool's pose (R, p), twist ``[v; omega] = J qd`` (geometric Jacobian,
world axes) and the reference's (R_d, p_d), ``[v_d; omega_d]`` and
``[v_d'; omega_d']``, every variant commands a geometric task acceleration
``a = [p''; omega']`` chosen so that, if the arm achieves it, the task error
``e`` obeys ``e'' + K1 e' + K0 e = 0`` exactly:

- position: ``e_p = p - p_d``, so ``p'' = p_d'' - K0 e - K1 e'`` (the lecture's).
- orientation, analytic Jacobian (the lecture's form): ``e_o = phi - phi_d``,
  the difference of the Euler angles (wrapped to (-pi, pi]); with
  ``omega = T(phi) phi'`` and ``omega' = T phi'' + Tdot phi'`` the command
  ``phi'' = phi_d'' - K0 e - K1 e'`` is ``omega' = T phi'' + Tdot phi'``. This
  is the lecture's ``a_q = J_a^-1 (a_X - Jdot_a qd)`` written through the
  geometric Jacobian (``J_a = diag(I, T^-1) J``: the same a_q).
- orientation, geometric Jacobian: ``e_o = log(R R_d')``, the rotation vector
  of the error rotation ``R_e = R R_d'`` in world axes (|e_o| <= pi: every
  orientation, not only small errors). ``R_e' = [omega_e] R_e`` with
  ``omega_e = omega - R_e omega_d``, and ``omega_e = J_l(e_o) e_o'`` with
  ``J_l`` the left Jacobian of SO(3). Differentiating,
  ``omega' = J_l e_o'' + Jdot_l e_o' + omega_e x (R_e omega_d) + R_e omega_d'``,
  so ``e_o'' = -K0 e - K1 e'`` gives the commanded ``omega'``. For small errors
  it is the usual ``omega_d' - K0 e_o - K1 (omega - omega_d)``.

Gains may couple position and orientation (6 x 6 matrices); they must be
symmetric positive definite (then the linear error dynamics are stable).

From a to joint accelerations
-----------------------------
``qdd = J# (a - Jdot qd) + (I - J# J) a_0`` with ``a_0 = k_posture (posture - q)
- 2 sqrt(k_posture) qd`` (the null-space term: posture PD, or velocity damping
alone when ``posture`` is None). ``J#`` is a damped pseudoinverse by
singular-value filtering: ``J = U S V'``, ``J# = V diag(s_i / max(s_i^2,
damping^2)) U'``. Singular values at or above ``damping`` are inverted
exactly (so away from singularities, J# J = I on the task and the error
dynamics above hold); smaller ones are damped (``lambda_i^2 = damping^2 -
s_i^2``), so no gain exceeds ``1 / damping``. ``damping = 0`` is the plain
(pseudo)inverse, unbounded near a singularity.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import check_finite_scalar, check_gain, check_matrix, check_vector
from ..robot import EULER_CONVENTIONS, check_robot, euler_motion, euler_rate_matrix
from ._base import Controller

__all__ = ["_TaskLaw", "left_jacobian", "left_jacobian_dot"]

_EMPTY = np.zeros(0)
_JACOBIANS = ("geometric", "analytic")
_SYMMETRY_TOL = 1e-9  # relative asymmetry of a gain matrix accepted as round-off of a symmetric one
_SERIES = 0.05  # rad: below this angle the SO(3) Jacobian coefficients use their Taylor series (error < 1e-13)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _coefficients(theta: float) -> tuple[float, float, float, float]:
    """a = (1 - cos)/th^2, b = (th - sin)/th^3, and a'(th)/th, b'(th)/th."""
    if theta < _SERIES:
        t2 = theta * theta
        a = 0.5 - t2 / 24.0 + t2 * t2 / 720.0
        b = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0
        da = -1.0 / 12.0 + t2 / 180.0 - t2 * t2 / 6720.0
        db = -1.0 / 60.0 + t2 / 1260.0 - t2 * t2 / 60480.0
        return a, b, da, db
    s, c = math.sin(theta), math.cos(theta)
    t2 = theta * theta
    a = (1.0 - c) / t2
    b = (theta - s) / (t2 * theta)
    da = s / (t2 * theta) - 2.0 * (1.0 - c) / (t2 * t2)
    db = (1.0 - c) / (t2 * t2) - 3.0 * (theta - s) / (t2 * t2 * theta)
    return a, b, da, db


def left_jacobian(phi: np.ndarray) -> np.ndarray:
    """J_l(phi) with ``d/dt exp([phi]) = [J_l(phi) phi'] exp([phi])``, shape (3, 3).

    Parameters
    ----------
    phi : ndarray, shape (3,)
        Rotation vector [rad].
    """
    a, b, _, _ = _coefficients(float(np.linalg.norm(phi)))
    S = _skew(phi)
    return np.eye(3) + a * S + b * (S @ S)


def left_jacobian_dot(phi: np.ndarray, phi_dot: np.ndarray) -> np.ndarray:
    """d/dt J_l(phi(t)), shape (3, 3).

    Parameters
    ----------
    phi, phi_dot : ndarray, shape (3,)
        Rotation vector [rad] and its rate [rad/s].
    """
    a, b, da, db = _coefficients(float(np.linalg.norm(phi)))
    rate = float(phi @ phi_dot)  # theta theta'
    S, Sd = _skew(phi), _skew(phi_dot)
    return (da * rate) * S + a * Sd + (db * rate) * (S @ S) + b * (Sd @ S + S @ Sd)


def _task_gain(value: Any, name: str, d: int) -> tuple[np.ndarray, np.ndarray]:
    """(what to keep as the attribute, the d x d matrix) for a scalar, d-vector or d x d gain."""
    try:
        ndim = np.ndim(value)
    except (TypeError, ValueError):
        ndim = -1
    if ndim == 2:
        raw = check_matrix(value, name, (d, d))
        scale = max(float(np.abs(raw).max()), 1e-300)
        if float(np.abs(raw - raw.T).max()) > _SYMMETRY_TOL * scale:
            raise ValueError(f"{name}: expected a symmetric matrix, got {raw.tolist()}")
        K = 0.5 * (raw + raw.T)
        low = float(np.linalg.eigvalsh(K).min())
        if not low > 0:
            raise ValueError(f"{name}: expected a positive definite matrix, got smallest eigenvalue {low:.6g}")
        return K.copy(), K
    vec = check_gain(value, name, d)
    return vec, np.diag(vec)


def _filtered_pinv(J: np.ndarray, damping: float) -> np.ndarray:
    """V diag(s / max(s^2, damping^2)) U' (see the module docstring); 0 for a zero singular value."""
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    s2 = s * s
    if damping > 0:
        inv = s / np.maximum(s2, damping * damping)
    else:
        with np.errstate(divide="ignore"):
            inv = np.where(s > 0, 1.0 / np.where(s > 0, s, 1.0), 0.0)
    return (Vt.T * inv) @ U.T


class _TaskLaw(Controller):
    """Shared constructor and task acceleration of the task-space laws (not a law itself)."""

    reference_kind = "task"

    def __init__(self, model, kp, kd, *, frame=None, jacobian="geometric", euler="ZYX", position_only=False,
                 posture=None, k_posture=25.0, damping=1e-2) -> None:
        model = check_robot(model, "model")
        n = model.n
        fid = model.frame_id(frame)
        if not isinstance(jacobian, str) or jacobian not in _JACOBIANS:
            raise ValueError(f"jacobian: expected one of {list(_JACOBIANS)}, got {jacobian!r}")
        if not isinstance(euler, str) or euler not in EULER_CONVENTIONS:
            raise ValueError(f"euler: expected one of {list(EULER_CONVENTIONS)} (rotations about the moving axes), "
                             f"got {euler!r}")
        if not isinstance(position_only, bool):
            raise ValueError(f"position_only: expected True or False, got {position_only!r}")
        d = 3 if position_only else 6
        if n < d:
            if position_only:
                raise ValueError(f"model: a 3-D position task needs at least 3 joints; robot {model.name!r} has {n}")
            raise ValueError(f"position_only: a 6-D task (position and orientation) needs at least 6 joints; robot "
                             f"{model.name!r} has {n}: use position_only=True for a position task")
        self.model = model
        self.n = n
        self.n_states = 0
        self.frame = frame
        self.jacobian = jacobian
        self.euler = euler
        self.position_only = position_only
        self.kp, self._K0 = _task_gain(kp, "kp", d)
        self.kd, self._K1 = _task_gain(kd, "kd", d)
        self.posture = None if posture is None else check_vector(posture, "posture", n)
        self.k_posture = check_gain(k_posture, "k_posture", n)
        self.damping = check_finite_scalar(damping, "damping", nonnegative=True)
        for arr in (self.kp, self.kd, self.k_posture) + (() if self.posture is None else (self.posture,)):
            arr.setflags(write=False)
        self._kd_posture = 2.0 * np.sqrt(self.k_posture)
        self._kernel = model.kernel()
        self._fid = fid
        self._d = d
        self._eye = np.eye(n)

    def _null_acceleration(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        a0 = -self._kd_posture * qd
        if self.posture is not None:
            a0 = a0 + self.k_posture * (self.posture - q)
        return a0

    def task_acceleration(self, q: np.ndarray, qd: np.ndarray, ref: Any):
        """``(a - Jdot qd, J)``: what the task asks of ``J qdd`` and the task's rows of J.

        Parameters
        ----------
        q, qd : ndarray, shape (n,)
            Joint positions and velocities.
        ref : TaskReference
            Desired pose, twist and acceleration (world axes).

        Returns
        -------
        b : ndarray, shape (d,)
            ``a - Jdot qd`` (d = 3 for a position task, else 6).
        J : ndarray, shape (d, n)
            The geometric Jacobian's task rows.
        """
        pose, J, Jdq = self._kernel.kinematics(q, qd, self._fid)
        v = J @ qd
        Rd, vd, ad = ref.pose[:3, :3], ref.velocity, ref.acceleration
        e_p = pose[:3, 3] - ref.pose[:3, 3]
        ed_p = v[:3] - vd[:3]
        if self.position_only:
            a = ad[:3] - self._K0 @ e_p - self._K1 @ ed_p
            return a - Jdq[:3], J[:3]
        R = pose[:3, :3]
        if self.jacobian == "geometric":
            Re = R @ Rd.T
            e_o = np.array(pin.log3(Re))
            wd_rot = Re @ vd[3:]
            w_e = v[3:] - wd_rot
            Jl = left_jacobian(e_o)
            ed_o = np.linalg.solve(Jl, w_e)
            edd = -self._K0 @ np.concatenate([e_p, e_o]) - self._K1 @ np.concatenate([ed_p, ed_o])
            a_ang = Jl @ edd[3:] + left_jacobian_dot(e_o, ed_o) @ ed_o + _cross(w_e, wd_rot) + Re @ ad[3:]
        else:
            conv = self.euler
            phi, phid, phidd0 = euler_motion(R, v[3:], np.zeros(3), conv)  # phidd0 = -T^-1 Tdot phi'
            phi_d, phid_d, phidd_d = euler_motion(Rd, vd[3:], ad[3:], conv)
            e_o = np.mod(phi - phi_d + math.pi, 2.0 * math.pi) - math.pi
            edd = -self._K0 @ np.concatenate([e_p, e_o]) - self._K1 @ np.concatenate([ed_p, phid - phid_d])
            # omega' = T phi'' + Tdot phi' = T (phi'' - phidd0)
            a_ang = euler_rate_matrix(phi, conv) @ (phidd_d + edd[3:] - phidd0)
        a = np.concatenate([ad[:3] + edd[:3], a_ang])
        return a - Jdq, J
