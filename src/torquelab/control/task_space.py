"""Task-space laws: inverse dynamics with a task-space outer loop (SHV), and Khatib's operational space.

Both command a task acceleration ``a`` with which the tool's error obeys
``e'' + K1 e' + K0 e = 0`` (see :mod:`torquelab.control._task` for the error
of each variant and its derivation) and turn it into joint torques with the
controller's own model:

- :class:`TaskSpaceInverseDynamics` (the lecture's inner loop/outer loop):
  ``qdd* = J# (a - Jdot qd) + (I - J# J) a_0``, ``u = M qdd* + C qd + B qd + f_c + g``
  with ``J#`` the (damped) pseudoinverse.
- :class:`OperationalSpace` (Khatib): ``Lambda = (J M^-1 J')^-1``,
  ``u = J' Lambda (a - Jdot qd) + h + N' M a_0`` with ``h = C qd + B qd + f_c + g``
  and the dynamically consistent null-space projector ``N' = I - J' Jbar'``,
  ``Jbar = M^-1 J' Lambda``. Since ``J' Lambda = M Jbar``, this is
  ``u = M [Jbar (a - Jdot qd) + (I - Jbar J) a_0] + h``: the same law as the
  first with the pseudoinverse weighted by the inertia, ``Jbar``, in place
  of ``J#``. On a non-redundant arm away from singularities both are
  ``u = M J^-1 (a - Jdot qd) + h``; on a redundant one they give the same
  tool motion and different joint motions.

With an exact model, ``J qdd + Jdot qd = a`` in either case, so the task
error follows the linear dynamics set by K0, K1.
"""

from __future__ import annotations

import numpy as np

from .._validation import strict_kwargs
from ._task import _TaskLaw, operational_space_step, task_inverse_dynamics_step

__all__ = ["TaskSpaceInverseDynamics", "OperationalSpace"]

_PARAMETERS = """
    Parameters
    ----------
    model : Robot
        The controller's model of the robot (may differ from the plant).
    kp : float, array_like (d,) or (d, d)
        K0 [1/s^2]: a scalar, a diagonal or a symmetric positive definite
        matrix; d = 6 (rows [position; orientation]) or 3 with ``position_only``.
    kd : float, array_like (d,) or (d, d)
        K1 [1/s], as ``kp``.
    frame : str, optional
        The controlled frame; default the model's tool frame.
    jacobian : {"geometric", "analytic"}
        ``"geometric"``: orientation error ``log(R R_d')`` (rotation vector,
        world axes), tracks through any orientation. ``"analytic"``: the
        lecture's difference of Euler angles; a ValueError is raised if the
        tool reaches the convention's singularity.
    euler : {"ZYX", "ZYZ", "XYZ"}
        Euler convention of the analytic variant (rotations about the moving
        axes); unused by the geometric one.
    position_only : bool
        Track the position only (3 task rows); the orientation is free.
    posture : array_like, shape (n,), optional
        Joint configuration the null-space term pulls toward (redundant arms;
        near singularities). None: the null-space term only damps joint
        velocity.
    k_posture : float or array_like, shape (n,)
        Null-space stiffness [1/s^2], > 0; its damping is ``2 sqrt(k_posture)``.
    damping : float
        Singular values below this are damped (``s / damping^2`` instead of
        ``1 / s``), >= 0; 0 is the plain inverse, unbounded near a singularity.
"""


class TaskSpaceInverseDynamics(_TaskLaw):
    __doc__ = """Task-space inverse dynamics: ``a_q = J# (a_X - Jdot qd) + (I - J# J) a_0``, ``u = model.inverse_dynamics(q, qd, a_q)``.

    The lecture's inner loop (``qdd = a_q`` with an exact model) and outer
    loop ``a_X = Xdd_d - K0 (X - X_d) - K1 (Xdot - Xdot_d)``, with the
    orientation error of ``jacobian`` and J# the damped pseudoinverse (the
    inverse on a 6-joint arm away from singularities).
    """ + _PARAMETERS + """
    Notes
    -----
    With an exact model and singular values above ``damping``, the task
    error obeys ``e'' + K1 e' + K0 e = 0``; the null-space term does not
    disturb the tool.
    """

    @strict_kwargs
    def __init__(self, model, kp, kd, *, frame=None, jacobian="geometric", euler="ZYX", position_only=False,
                 posture=None, k_posture=25.0, damping=1e-2) -> None:
        super().__init__(model, kp, kd, frame=frame, jacobian=jacobian, euler=euler, position_only=position_only,
                         posture=posture, k_posture=k_posture, damping=damping)

    step = task_inverse_dynamics_step

    def __repr__(self) -> str:
        return (f"TaskSpaceInverseDynamics(model={self.model.name!r}, jacobian={self.jacobian!r}, "
                f"position_only={self.position_only}, damping={self.damping:g})")


class OperationalSpace(_TaskLaw):
    __doc__ = """Khatib's operational-space law: ``u = J' Lambda (a_X - Jdot qd) + h + N' M a_0``, ``Lambda = (J M^-1 J')^-1``.

    Dynamically consistent: the null-space torque ``N' M a_0``
    (``N' = I - J' Jbar'``, ``Jbar = M^-1 J' Lambda``) produces no tool
    acceleration. Computed as ``u = M [Jbar (a - Jdot qd) + (I - Jbar J) a_0] + h``
    through the Cholesky factor ``M = L L'``: ``Jbar = L^-T (J L^-T)#``, with
    the damping applied to the singular values of ``J L^-T`` (the
    mass-weighted Jacobian, so ``damping`` has other units than in
    :class:`TaskSpaceInverseDynamics`).
    """ + _PARAMETERS + """
    Notes
    -----
    With an exact model and singular values above ``damping``, the task
    error obeys ``e'' + K1 e' + K0 e = 0``, as with
    :class:`TaskSpaceInverseDynamics`; on a redundant arm the joint motion
    differs (the inertia-weighted pseudoinverse).
    """

    @strict_kwargs
    def __init__(self, model, kp, kd, *, frame=None, jacobian="geometric", euler="ZYX", position_only=False,
                 posture=None, k_posture=25.0, damping=1e-2) -> None:
        super().__init__(model, kp, kd, frame=frame, jacobian=jacobian, euler=euler, position_only=position_only,
                         posture=posture, k_posture=k_posture, damping=damping)

    step = operational_space_step

    def __repr__(self) -> str:
        return (f"OperationalSpace(model={self.model.name!r}, jacobian={self.jacobian!r}, "
                f"position_only={self.position_only}, damping={self.damping:g})")
