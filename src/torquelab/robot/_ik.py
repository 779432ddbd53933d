"""Inverse kinematics by damped least squares (Levenberg-Marquardt), joint limits respected.

The error of a configuration is ``e = [p* - p; log(R* R')]`` (position [m],
rotation vector of the remaining rotation [rad], both in world axes), or its
first three rows for a position task. A step is

    dq = J' (J J' + lambda^2 I)^-1 e

with J the geometric Jacobian (``[v; omega]`` in world axes: a rotation
``omega dt`` changes ``log(R* R')`` by ``-omega dt`` to first order), then
clipped to the joint limits. A step that does not reduce ``|e|`` is refused
and lambda grows four-fold; one that does is kept and lambda halves (never
below the ``damping`` given). Near a singularity or an unreachable target the
damping keeps steps bounded; the solver stops when the error is within the
tolerance (converged), when steps no longer change q, or after
``max_iterations``, and says which.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .._validation import check_finite_scalar, check_int, check_vector
from ._rotations import check_pose

__all__ = ["IKSolution", "inverse_kinematics", "solve"]

_LAMBDA_MAX = 1e8  # damping beyond which no step can reduce the error any more: stop (a local minimum)
_STEP_FLOOR = 1e-15  # relative change of q below which the iteration has stalled


@dataclass(frozen=True, eq=False)
class IKSolution:
    """What :func:`inverse_kinematics` found.

    Attributes
    ----------
    q : ndarray, shape (n,)
        The best configuration found (within the joint limits).
    converged : bool
        Whether the position and orientation errors are within the tolerance.
    position_error : float
        ``|p* - p(q)|`` [m].
    orientation_error : float
        Angle of ``R* R(q)'`` [rad] (0 for a position-only task is not
        implied: it is the actual angle, which that task leaves free).
    residual : float
        ``|e|`` of the task's rows (3 for a position task, 6 otherwise).
    iterations : int
        Jacobian evaluations made.
    message : str
        Why the solver stopped.
    """

    q: np.ndarray
    converged: bool
    position_error: float
    orientation_error: float
    residual: float
    iterations: int
    message: str


def inverse_kinematics(robot, target_pose, q_guess, *, frame=None, position_only=False, tolerance=1e-9,
                       max_iterations=200, damping=1e-3) -> IKSolution:
    """Joint positions that put ``frame`` of ``robot`` at ``target_pose`` (damped least squares).

    Parameters
    ----------
    robot : Robot
        The arm.
    target_pose : array_like, shape (4, 4)
        The desired pose in the world (a rigid transform).
    q_guess : array_like, shape (n,)
        Where to start; clipped to the joint limits.
    frame : str, optional
        Default the robot's tool frame.
    position_only : bool
        Reach the position only; the orientation is free.
    tolerance : float
        Converged when the position error [m] and (unless
        ``position_only``) the orientation error [rad] are below it, > 0.
    max_iterations : int
        >= 1.
    damping : float
        The smallest least-squares damping lambda, > 0.

    Returns
    -------
    IKSolution
        ``converged`` False (and the best q found) for a target out of reach
        or a guess too far away; never a LinAlgError.
    """
    from ._robot import check_robot

    return solve(check_robot(robot), target_pose, q_guess, frame=frame, position_only=position_only,
                 tolerance=tolerance, max_iterations=max_iterations, damping=damping)


def solve(robot, target_pose, q_guess, *, frame, position_only, tolerance, max_iterations, damping) -> IKSolution:
    target = check_pose(target_pose, "target_pose")
    fid = robot.frame_id(frame)
    q = check_vector(q_guess, "q_guess", robot.n)
    if not isinstance(position_only, bool):
        raise ValueError(f"position_only: expected True or False, got {position_only!r}")
    tol = check_finite_scalar(tolerance, "tolerance", positive=True)
    iters = check_int(max_iterations, "max_iterations", minimum=1)
    lam_min = check_finite_scalar(damping, "damping", positive=True)
    lo, hi = robot.position_limits
    k = robot.kernel()
    rows = 3 if position_only else 6
    p_t, R_t = target[:3, 3], target[:3, :3]

    def error(q):
        pose = k.frame_pose(q, fid)
        e = np.empty(6)
        e[:3] = p_t - pose[:3, 3]
        e[3:] = pin.log3(R_t @ pose[:3, :3].T)
        return e

    q = np.clip(q, lo, hi)
    center, radius = robot.reach(frame)
    gap = math.hypot(*(p_t - center))
    if gap > radius:  # no iteration can reach it: say so (and never square a huge distance)
        pose = k.frame_pose(q, fid)
        pos_err = math.hypot(*(p_t - pose[:3, 3]))
        ori_err = float(np.linalg.norm(pin.log3(R_t @ pose[:3, :3].T)))
        return IKSolution(q=q, converged=False, position_error=pos_err, orientation_error=ori_err,
                          residual=pos_err if position_only else math.hypot(pos_err, ori_err), iterations=0, message=f"out of reach: the target is {gap:.4g} m from the first joint, "
                          f"beyond the arm's reach of {radius:.4g} m")
    e = error(q)
    norm = float(np.linalg.norm(e[:rows]))
    lam = lam_min
    message = f"reached max_iterations = {iters}"
    done = 0
    for done in range(1, iters + 1):
        if _within(e, tol, position_only):
            message = "converged"
            done -= 1
            break
        J = k.frame_jacobian(q, fid, "local_world_aligned")[:rows]
        JJt = J @ J.T
        while True:
            dq = J.T @ np.linalg.solve(JJt + lam * lam * np.eye(rows), e[:rows])
            q_new = np.clip(q + dq, lo, hi)
            e_new = error(q_new)
            norm_new = float(np.linalg.norm(e_new[:rows]))
            if norm_new < norm:
                break
            lam *= 4.0
            if lam > _LAMBDA_MAX:
                break
        if lam > _LAMBDA_MAX:
            message = "stalled: no step reduces the error (a target out of reach, or a local minimum)"
            break
        step = float(np.abs(q_new - q).max())
        q, e, norm = q_new, e_new, norm_new
        lam = max(lam_min, 0.5 * lam)
        if step <= _STEP_FLOOR * (1.0 + float(np.abs(q).max())) and not _within(e, tol, position_only):
            message = "stalled: the steps no longer change q (a target out of reach, or a joint limit in the way)"
            break
    else:
        if _within(e, tol, position_only):
            message = "converged"
    converged = _within(e, tol, position_only)
    return IKSolution(q=q, converged=converged, position_error=float(np.linalg.norm(e[:3])),
                      orientation_error=float(np.linalg.norm(e[3:])), residual=float(np.linalg.norm(e[:rows])),
                      iterations=done, message=message)


def _within(e: np.ndarray, tol: float, position_only: bool) -> bool:
    if math.sqrt(float(e[:3] @ e[:3])) >= tol:
        return False
    return position_only or math.sqrt(float(e[3:] @ e[3:])) < tol
