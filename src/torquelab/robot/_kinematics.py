"""Robot's kinematics methods: frame poses, Jacobians in the book's words, Jdot qd, IK.

:class:`~torquelab.Robot` inherits them; they validate their arguments and call
the robot's :class:`~torquelab.robot.Kernel` (its ``kinematics`` call is the
fast path: pose, geometric Jacobian and Jdot qd from one forward pass).

Jacobians, in the book's words
------------------------------
``kind="geometric"`` is the book's geometric Jacobian: 6 x n, rows
``[v; omega]``, the linear velocity of the frame's origin first, then the
angular velocity, both in world coordinates (Pinocchio's
``LOCAL_WORLD_ALIGNED``, the same numbers as ``kind="local_world_aligned"``).
``kind="analytic"`` is the derivative of ``X = [p; phi]`` with ``phi`` three
Euler angles (rotations about the moving axes, see
:mod:`torquelab.robot._rotations`): ``J_a = diag(I, T(phi)^-1) J_geometric``,
with ``omega = T(phi) phi_dot``.
"""

from __future__ import annotations

import numpy as np

from .._validation import strict_kwargs
from ._kernel import reference_frame
from ._rotations import _convention, _euler_motion, _rate_matrix, _rotation_to_euler

__all__ = ["RobotKinematics"]


class RobotKinematics:
    """The kinematics part of :class:`~torquelab.Robot` (not used on its own)."""

    @strict_kwargs
    def frame_pose(self, q, frame: str | None = None) -> np.ndarray:
        """Homogeneous transform of ``frame`` in the world frame.

        Parameters
        ----------
        q : array_like, shape (n,)
        frame : str, optional
            One of :attr:`frame_names`; default the tool frame.

        Returns
        -------
        ndarray, shape (4, 4)
        """
        fid = self._frame_id(frame)
        return self._k.frame_pose(self._q(q), fid)

    def _kind(self, kind, euler) -> tuple[str, str | None]:
        """(Pinocchio kind or "analytic", convention or None), checked."""
        if kind == "geometric":
            kind = "local_world_aligned"
        if kind == "analytic":
            return kind, _convention("ZYX" if euler is None else euler)
        if not isinstance(kind, str) or kind not in _KINDS:
            raise ValueError(f"kind: expected one of {list(_KINDS)}, got {kind!r}")
        if euler is not None:
            raise ValueError(f"euler: only for kind='analytic' (Euler angles), got euler={euler!r} with kind={kind!r}")
        reference_frame(kind)
        return kind, None

    @strict_kwargs
    def jacobian(self, q, frame: str | None = None, *, kind: str = "local_world_aligned",
                 euler: str | None = None) -> np.ndarray:
        """Jacobian of ``frame``: ``[v; omega] = J(q) qd`` (geometric) or ``Xdot = J_a(q) qd`` (analytic).

        Parameters
        ----------
        q : array_like, shape (n,)
        frame : str, optional
            One of :attr:`frame_names`; default the tool frame.
        kind : {"local_world_aligned", "geometric", "analytic", "world", "local"}
            ``"geometric"`` (the book's) and ``"local_world_aligned"`` (the
            default) are the same: the twist of the frame's origin in world
            axes. ``"world"``: the spatial twist (at the world origin);
            ``"local"``: in the frame's own axes. ``"analytic"``:
            ``J_a = diag(I, T(phi)^-1) J_geometric`` for ``X = [p; phi]``.
        euler : {"ZYX", "ZYZ", "XYZ"}, optional
            The Euler convention of ``kind="analytic"`` (default ``"ZYX"``:
            ``R = Rz(phi) Ry(theta) Rx(psi)``, X[3:] = (phi, theta, psi)); only
            with that kind.

        Returns
        -------
        ndarray, shape (6, n)
            Linear rows first [m/s per joint rate], then angular [rad/s] (or
            Euler-angle rates [rad/s] for the analytic kind).

        Raises
        ------
        ValueError
            For an unknown frame, kind or convention, and for the analytic
            kind at the representation's singularity (e.g. ZYZ at theta = 0).
        """
        fid = self._frame_id(frame)
        kind, euler = self._kind(kind, euler)
        q = self._q(q)
        if kind != "analytic":
            return self._k.frame_jacobian(q, fid, kind)
        J = self._k.frame_jacobian(q, fid, "local_world_aligned")
        R = self._k.frame_pose(q, fid)[:3, :3]
        T = _rate_matrix(_rotation_to_euler(R, euler), euler, "q")
        J[3:] = np.linalg.solve(T, J[3:])
        return J

    @strict_kwargs
    def jacobian_dot_qd(self, q, qd, frame: str | None = None, *, kind: str = "local_world_aligned",
                        euler: str | None = None) -> np.ndarray:
        """Jdot(q, qd) qd of ``frame``: d/dt (J(q) qd) along qd with qdd = 0.

        So ``d/dt (J qd) = J qdd + Jdot qd`` holds with the Jacobian of the same
        ``kind``, without forming Jdot. For the geometric kind
        (``"local_world_aligned"``) the linear part is the classical
        acceleration of the frame origin (centripetal terms included); for
        ``"world"`` and ``"local"`` it is the spatial acceleration expressed in
        the world or the frame's axes. For ``"analytic"`` the angular part is
        ``phi'' = T^-1 (alpha - Tdot phi')`` with ``alpha`` the geometric
        angular part and ``phi' = T^-1 omega``.

        Parameters
        ----------
        q, qd : array_like, shape (n,)
        frame : str, optional
            Default the tool frame.
        kind : {"local_world_aligned", "geometric", "analytic", "world", "local"}
            As in :meth:`jacobian`.
        euler : {"ZYX", "ZYZ", "XYZ"}, optional
            As in :meth:`jacobian`.

        Returns
        -------
        ndarray, shape (6,)
            Linear [m/s^2] then angular [rad/s^2].
        """
        fid = self._frame_id(frame)
        kind, euler = self._kind(kind, euler)
        q, qd = self._q(q), self._q(qd, "qd")
        with np.errstate(all="ignore"):  # an overflow is refused below, naming qd
            if kind != "analytic":
                out = self._k.frame_acceleration(q, qd, fid, kind)
            else:
                pose, J, acc = self._k.kinematics(q, qd, fid)
                _, _, phidd = _euler_motion(pose[:3, :3], J[3:] @ qd, acc[3:], euler, "q")
                out = np.concatenate([acc[:3], phidd])
        if not np.all(np.isfinite(out)):
            raise ValueError(f"qd: Jdot qd overflows float64 for |qd| up to {np.abs(qd).max():.3g}; "
                             "expected joint velocities of physical size")
        return out

    def _task_jacobian(self, q, frame, position_only) -> np.ndarray:
        if not isinstance(position_only, bool):
            raise ValueError(f"position_only: expected True or False, got {position_only!r}")
        J = self._k.frame_jacobian(self._q(q), self._frame_id(frame), "local_world_aligned")
        return J[:3] if position_only else J

    @strict_kwargs
    def manipulability(self, q, frame: str | None = None, *, position_only: bool = False) -> float:
        """Yoshikawa's manipulability ``sqrt(det(J J'))``: the product of J's singular values.

        ``J`` is the geometric Jacobian (6 x n, or its 3 linear rows with
        ``position_only``); it is 0 exactly at a singularity. Its rows mix
        metres and radians, so compare values of one robot and frame only.

        Parameters
        ----------
        q : array_like, shape (n,)
        frame : str, optional
            Default the tool frame.
        position_only : bool
            Use only the linear rows (a position task).

        Returns
        -------
        float
        """
        s = np.linalg.svd(self._task_jacobian(q, frame, position_only), compute_uv=False)
        d = 3 if position_only else 6
        return float(np.prod(s)) if s.size == d else 0.0

    @strict_kwargs
    def smallest_singular_value(self, q, frame: str | None = None, *, position_only: bool = False) -> float:
        """The smallest of the task's singular values of the geometric Jacobian.

        0 at a singularity; a damped pseudoinverse is needed where it is small
        (``damping`` of :class:`torquelab.control.TaskSpaceInverseDynamics`).
        For an arm with fewer joints than task rows it is 0.

        Parameters
        ----------
        q : array_like, shape (n,)
        frame : str, optional
            Default the tool frame.
        position_only : bool
            Use only the linear rows (a position task).

        Returns
        -------
        float
        """
        J = self._task_jacobian(q, frame, position_only)
        s = np.linalg.svd(J, compute_uv=False)
        return float(s[-1]) if s.size == J.shape[0] else 0.0

    @strict_kwargs
    def reach(self, frame: str | None = None) -> tuple[np.ndarray, float]:
        """A ball that holds every position of ``frame``: centre (the first joint's origin) and radius [m].

        The radius is the sum of the distances between consecutive joint
        origins and from the last joint to the frame, plus the travel of
        prismatic joints: no configuration puts the frame further from the
        first joint's origin (which never moves). A position outside the ball
        is out of the workspace; one inside may still be.

        Parameters
        ----------
        frame : str, optional
            Default the tool frame.

        Returns
        -------
        center : ndarray, shape (3,)
            [m], in the world.
        radius : float
            [m]; inf when a prismatic joint has no limits.
        """
        fid = self._frame_id(frame)
        model = self._model
        f = model.frames[fid]
        if f.parentJoint == 0:  # a frame fixed to the world
            return np.array(f.placement.translation), 0.0
        total = float(np.linalg.norm(f.placement.translation))
        joint = f.parentJoint
        while joint > 1:
            total += float(np.linalg.norm(model.jointPlacements[joint].translation))
            joint = model.parents[joint]
        for j in range(1, model.njoints):
            if model.joints[j].shortname().startswith("JointModelP"):
                idx = model.joints[j].idx_q
                total += float(self._upper[idx] - self._lower[idx])  # inf where unlimited
        return np.array(model.jointPlacements[1].translation), total

    @strict_kwargs
    def inverse_kinematics(self, target_pose, q_guess, *, frame: str | None = None, position_only: bool = False,
                           tolerance: float = 1e-9, max_iterations: int = 200, damping: float = 1e-3):
        """Joint positions that put ``frame`` at ``target_pose``: damped least squares.

        See :func:`torquelab.robot.inverse_kinematics` (the same function, for
        this robot).

        Parameters
        ----------
        target_pose : array_like, shape (4, 4)
            The desired pose in the world (a rigid transform).
        q_guess : array_like, shape (n,)
            Where to start (inside the joint limits, or it is clipped to them).
        frame : str, optional
            Default the tool frame.
        position_only : bool
            Reach the position only; the orientation is free.
        tolerance : float
            Converged when the position error [m] and the orientation error
            [rad] are both below it, > 0.
        max_iterations : int
            >= 1.
        damping : float
            The least-squares damping lambda, > 0 (the step is
            ``J' (J J' + lambda^2 I)^-1 e``); it grows where a step fails.

        Returns
        -------
        IKSolution
        """
        from ._ik import solve

        return solve(self, target_pose, q_guess, frame=frame, position_only=position_only, tolerance=tolerance,
                     max_iterations=max_iterations, damping=damping)


_KINDS = ("local_world_aligned", "geometric", "analytic", "world", "local")
