"""Robot's kinematics methods: frame poses, Jacobians and Jdot qd, checked, over the kernel.

:class:`~torquelab.Robot` inherits them; they validate their arguments and call
the robot's :class:`~torquelab.robot.Kernel`.
"""

from __future__ import annotations

import numpy as np

from .._validation import strict_kwargs
from ._kernel import reference_frame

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

    @strict_kwargs
    def jacobian(self, q, frame: str | None = None, *, kind: str = "local_world_aligned") -> np.ndarray:
        """Geometric Jacobian of ``frame``: [v; omega] = J(q) qd.

        Parameters
        ----------
        q : array_like, shape (n,)
        frame : str, optional
            Default the tool frame.
        kind : {"local_world_aligned", "world", "local"}
            Where the twist is expressed: at the frame origin with world axes
            (default), at the world origin (spatial), or in the frame's own axes.

        Returns
        -------
        ndarray, shape (6, n)
            Linear rows first [m/s per joint rate], then angular [rad/s].
        """
        fid = self._frame_id(frame)
        reference_frame(kind)
        return self._k.frame_jacobian(self._q(q), fid, kind)

    @strict_kwargs
    def jacobian_dot_qd(self, q, qd, frame: str | None = None, *, kind: str = "local_world_aligned") -> np.ndarray:
        """Jdot(q, qd) qd of ``frame``: d/dt (J(q) qd) along qd with qdd = 0.

        So ``d/dt (J qd) = J qdd + Jdot qd`` holds with the Jacobian of the same
        ``kind``. For ``"local_world_aligned"`` the linear part is the classical
        acceleration of the frame origin (centripetal terms included); for
        ``"world"`` and ``"local"`` it is the spatial acceleration expressed in
        the world or the frame's axes.

        Parameters
        ----------
        q, qd : array_like, shape (n,)
        frame : str, optional
            Default the tool frame.
        kind : {"local_world_aligned", "world", "local"}
            As in :meth:`jacobian`.

        Returns
        -------
        ndarray, shape (6,)
            Linear [m/s^2] then angular [rad/s^2].
        """
        fid = self._frame_id(frame)
        reference_frame(kind)
        return self._k.frame_acceleration(self._q(q), self._q(qd, "qd"), fid, kind)

