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

from .._compiled_linalg import cholesky, filtered_pinv, log3, mv, skew_into, so3_coefficients
from .._jit import jit
from .._validation import check_finite_scalar, check_gain, check_matrix, check_vector
from ..robot import EULER_CONVENTIONS, check_robot
from ..robot._compiled_euler import euler_motion, euler_rate_matrix
from ..robot._compiled_kinematics import frame_kinematics
from ..robot._compiled_dynamics import crba
from ..robot.compiled import frame_arrays, inverse, model_arrays
from ._compiled import CompiledLaw

__all__ = ["_TaskLaw", "left_jacobian", "left_jacobian_dot", "task_acceleration_into", "task_inverse_dynamics_step",
           "operational_space_step"]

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


@jit
def task_acceleration_into(q, v, ref, p, K, b):
    """b (d,) = a - Jdot qd, the task's demand on J qdd; returns J's task rows (d, n) (see the module docstring).

    p = (head (joint, d, damping, has posture, analytic, convention), Rf (3, 3), pf (3,), K0 (6, 6), K1 (6, 6),
    posture (n,), k_posture (n,), kd_posture (n,)); a 3-row task uses K0, K1's upper-left 3 x 3.
    """
    head, Rf, pf, K0, K1 = p[0], p[1], p[2], p[3], p[4]
    oR, op, pose, J6, jdq, _ = K[2]
    joint, d, analytic, conv = int(head[0]), int(head[1]), head[4] != 0.0, int(head[5])
    frame_kinematics(K[0], K[1], q, v, joint, Rf, pf, oR, op, pose, J6, jdq)
    tw = mv(J6, v)  # [v; omega] of the tool, world axes
    e = np.empty(6)
    ed = np.empty(6)
    for i in range(3):
        e[i] = pose[i, 3] - ref[0, 4 * i + 3]
        ed[i] = tw[i] - ref[1, i]
    if d == 3:
        for i in range(3):
            acc = 0.0
            for c in range(3):
                acc += K0[i, c] * e[c] + K1[i, c] * ed[c]
            b[i] = ref[2, i] - acc - jdq[i]
        return np.ascontiguousarray(J6[:3])
    if analytic:
        R, Rd = np.empty((3, 3)), np.empty((3, 3))
        for r in range(3):
            for c in range(3):
                R[r, c], Rd[r, c] = pose[r, c], ref[0, 4 * r + c]
        zero = np.zeros(3)
        phi, phid, phidd0 = np.empty(3), np.empty(3), np.empty(3)
        phi_d, phid_d, phidd_d = np.empty(3), np.empty(3), np.empty(3)
        ok = euler_motion(R, tw[3:].copy(), zero, conv, phi, phid, phidd0)  # phidd0 = -T^-1 Tdot phi'
        ok = euler_motion(Rd, ref[1, 3:6].copy(), ref[2, 3:6].copy(), conv, phi_d, phid_d, phidd_d) and ok
        if not ok:
            raise ValueError("jacobian='analytic': the tool's Euler angles (or the reference's) are at the "
                             "convention's singularity, where no angle rates give the angular velocity; use the "
                             "geometric Jacobian (a rotation-vector error) or another convention")
        for i in range(3):
            e[3 + i] = (phi[i] - phi_d[i] + math.pi) % (2.0 * math.pi) - math.pi
            ed[3 + i] = phid[i] - phid_d[i]
        edd = np.empty(6)
        for i in range(6):
            acc0, acc1 = 0.0, 0.0
            for c in range(6):
                acc0 += K0[i, c] * e[c]
                acc1 += K1[i, c] * ed[c]
            edd[i] = -acc0 - acc1
        T = np.empty((3, 3))
        euler_rate_matrix(phi, conv, T)  # omega' = T phi'' + Tdot phi' = T (phi'' - phidd0)
        for i in range(3):
            b[i] = ref[2, i] + edd[i] - jdq[i]
            acc = 0.0
            for c in range(3):
                acc += T[i, c] * (phidd_d[c] + edd[3 + c] - phidd0[c])
            b[3 + i] = acc - jdq[3 + i]
        return np.ascontiguousarray(J6)
    Re = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            Re[r, c] = pose[r, 0] * ref[0, 4 * c] + pose[r, 1] * ref[0, 4 * c + 1] + pose[r, 2] * ref[0, 4 * c + 2]
    phi = np.empty(3)
    log3(Re, phi)
    wd = np.empty(3)
    we = np.empty(3)
    for r in range(3):
        wd[r] = Re[r, 0] * ref[1, 3] + Re[r, 1] * ref[1, 4] + Re[r, 2] * ref[1, 5]
        we[r] = tw[3 + r] - wd[r]
    theta = math.sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2])
    ca, cb, cda, cdb = so3_coefficients(theta)
    S, S2, Jl = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    skew_into(phi[0], phi[1], phi[2], S)
    for r in range(3):
        for c in range(3):
            S2[r, c] = S[r, 0] * S[0, c] + S[r, 1] * S[1, c] + S[r, 2] * S[2, c]
    for r in range(3):
        for c in range(3):
            Jl[r, c] = (1.0 if r == c else 0.0) + ca * S[r, c] + cb * S2[r, c]
    edo = np.linalg.solve(Jl, we)
    for i in range(3):
        e[3 + i], ed[3 + i] = phi[i], edo[i]
    edd = np.empty(6)
    for i in range(6):
        acc = 0.0
        for c in range(6):
            acc += K0[i, c] * e[c] + K1[i, c] * ed[c]
        edd[i] = -acc
    rate = phi[0] * edo[0] + phi[1] * edo[1] + phi[2] * edo[2]
    Sd, Jld = np.empty((3, 3)), np.empty((3, 3))
    skew_into(edo[0], edo[1], edo[2], Sd)
    for r in range(3):
        for c in range(3):
            SdS = Sd[r, 0] * S[0, c] + Sd[r, 1] * S[1, c] + Sd[r, 2] * S[2, c]
            SSd = S[r, 0] * Sd[0, c] + S[r, 1] * Sd[1, c] + S[r, 2] * Sd[2, c]
            Jld[r, c] = (cda * rate) * S[r, c] + ca * Sd[r, c] + (cdb * rate) * S2[r, c] + cb * (SdS + SSd)
    cx = we[1] * wd[2] - we[2] * wd[1], we[2] * wd[0] - we[0] * wd[2], we[0] * wd[1] - we[1] * wd[0]
    for i in range(3):
        b[i] = ref[2, i] + edd[i] - jdq[i]
        b[3 + i] = (Jl[i, 0] * edd[3] + Jl[i, 1] * edd[4] + Jl[i, 2] * edd[5]
                    + (Jld[i, 0] * edo[0] + Jld[i, 1] * edo[1] + Jld[i, 2] * edo[2]) + cx[i]
                    + (Re[i, 0] * ref[2, 3] + Re[i, 1] * ref[2, 4] + Re[i, 2] * ref[2, 5])) - jdq[3 + i]
    return np.ascontiguousarray(J6)


@jit
def _null_acceleration(q, v, p, a0):
    """a0 = k_posture (posture - q) - 2 sqrt(k_posture) qd (velocity damping alone without a posture)."""
    head, posture, kp, kdp = p[0], p[5], p[6], p[7]
    for j in range(q.shape[0]):
        a0[j] = -kdp[j] * v[j]
        if head[3] != 0.0:
            a0[j] = a0[j] + kp[j] * (posture[j] - q[j])


@jit
def _joint_command(q, v, p, K, b, J, Jp, u):
    """u = inverse dynamics at qdd* = Jp b + a0 - Jp J a0 (Jp: the law's generalised inverse of J)."""
    n = q.shape[0]
    a0 = np.empty(n)
    _null_acceleration(q, v, p, a0)
    Ja0 = mv(J, a0)
    Jpa, Jpj = mv(Jp, b), mv(Jp, Ja0)
    aq = np.empty(n)
    for j in range(n):
        aq[j] = Jpa[j] + a0[j] - Jpj[j]
    inverse(K, q, v, aq, u)


@jit
def task_inverse_dynamics_step(t, q, qd, ref, z, p, K, u, z_out):
    """TaskSpaceInverseDynamics: qdd* = J# b + (I - J# J) a0, J# the filtered pseudoinverse; u = inverse dynamics."""
    b = np.empty(int(p[0][1]))
    J = task_acceleration_into(q, qd, ref, p, K, b)
    Jp = filtered_pinv(J, p[0][2])
    _joint_command(q, qd, p, K, b, J, Jp, u)


@jit
def operational_space_step(t, q, qd, ref, z, p, K, u, z_out):
    """OperationalSpace: as TaskSpaceInverseDynamics with Jbar = L^-T (J L^-T)#, M = L L' (the inertia-weighted
    inverse); NaN where M is not positive definite (no physical model)."""
    n = q.shape[0]
    d = int(p[0][1])
    b = np.empty(d)
    J = task_acceleration_into(q, qd, ref, p, K, b)
    M = K[2][5]
    crba(K[0], K[1], q, M)
    L = np.empty((n, n))
    if not cholesky(M, 0.0, L):  # M is positive definite for every physical model
        for j in range(n):
            u[j] = np.nan
        return
    Jw = np.empty((d, n))  # J L^-T: row r solves L x = J[r]'
    for r in range(d):
        for c in range(n):
            acc = J[r, c]
            for k in range(c):
                acc -= L[c, k] * Jw[r, k]
            Jw[r, c] = acc / L[c, c]
    Jp = filtered_pinv(Jw, p[0][2])  # then L^-T (J L^-T)#: L' x = each column
    for c in range(d):
        for r in range(n - 1, -1, -1):
            acc = Jp[r, c]
            for k in range(r + 1, n):
                acc -= L[k, r] * Jp[k, c]
            Jp[r, c] = acc / L[r, r]
    _joint_command(q, qd, p, K, b, J, Jp, u)


class _TaskLaw(CompiledLaw):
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
        self._fid = fid
        self._d = d

    @classmethod
    def default_gains(cls, model, q0, *, bandwidth, damping_ratio):
        """``K0 = omega^2``, ``K1 = 2 zeta omega`` on every task row: the gains multiply accelerations, as
        computed torque's (the error obeys ``e'' + K1 e' + K0 e = 0``)."""
        from ._defaults import acceleration_gains

        return {k: v[0] for k, v in acceleration_gains(1, bandwidth, damping_ratio).items()}

    def parameters(self, n: int) -> tuple:
        """``task_acceleration_into``'s parameters: the frame on its joint, the gains, the null-space term."""
        key = (id(self.model), self._fid)
        cached = self.__dict__.get("_frame_cache")
        if cached is None or cached[0] != key or cached[1] is not self.model:  # read once per model and frame
            arrays = model_arrays(self.model)
            cached = (key, self.model, None if arrays is None else frame_arrays(self.model, self._fid, arrays))
            self.__dict__["_frame_cache"] = cached
        where = cached[2]
        if where is None:
            raise ValueError(f"frame: {self.frame!r} is fixed to the world (no joint moves it): no task to control")
        joint, Rf, pf = where
        d = self._d
        K0, K1 = np.zeros((6, 6)), np.zeros((6, 6))
        K0[:d, :d], K1[:d, :d] = self._K0, self._K1
        posture = np.zeros(n) if self.posture is None else np.ascontiguousarray(self.posture, dtype=float)
        head = np.array([joint, d, self.damping, self.posture is not None, self.jacobian == "analytic",
                         EULER_CONVENTIONS.index(self.euler)], dtype=float)
        return (head, np.ascontiguousarray(Rf), np.ascontiguousarray(pf), K0, K1, posture,
                np.ascontiguousarray(self.k_posture, dtype=float), np.ascontiguousarray(self._kd_posture))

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
        from ._compiled import reference_rows

        n = self.n
        _, _, params, K, rows, _ = self._bound(n)
        reference_rows(ref, "task", n, rows)
        b = np.empty(self._d)
        J = task_acceleration_into(np.array(q, dtype=float), np.array(qd, dtype=float), rows, params, K, b)
        return b, J
