"""The public fast layer of a Robot: unchecked model calls for trusted arrays.

``Robot.kernel()`` returns a :class:`Kernel`: the same dynamics as the checked
methods of :class:`~torquelab.Robot` (``mass_matrix``, ``inverse_dynamics``,
...), without the argument checks, for code that calls the model thousands of
times with arrays it built itself — the simulator, the built-in control laws,
the analysis, and users' own laws alike. Nothing in torquelab has a faster
private path.

Each kernel owns its Pinocchio ``Data`` (scratch memory), so two kernels of one
robot never share it: a rollout, a thread or a controller makes its own. A
kernel is not safe to share between threads. Every call returns a new array
(Pinocchio 4 copies its results), so a result never changes behind the caller's
back when the next call runs.
"""

from __future__ import annotations

from functools import partial

import numpy as np
import pinocchio as pin

__all__ = ["Kernel"]

_FRAMES = {
    "world": pin.ReferenceFrame.WORLD,
    "local": pin.ReferenceFrame.LOCAL,
    "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
}


def reference_frame(kind) -> pin.ReferenceFrame:
    """Pinocchio's reference frame for a Jacobian ``kind``, or a ValueError naming it."""
    if not isinstance(kind, str) or kind not in _FRAMES:
        raise ValueError(f"kind: expected one of {sorted(_FRAMES)}, got {kind!r}")
    return _FRAMES[kind]


class Kernel:
    """Fast model calls on trusted float64 arrays of fixed shape (no checks).

    Get one with :meth:`torquelab.Robot.kernel`. Arguments must be float64
    NumPy arrays of shape ``(n,)`` (frame ids from
    :meth:`torquelab.Robot.frame_id`); anything else is undefined behaviour.
    The convention is the robot's:
    ``M(q) qdd + C(q, qd) qd + B qd + f_c(qd) + g(q) = u``.

    Parameters
    ----------
    model : pinocchio.Model
        The robot's rigid-body model, armature included (shared, never modified).
    damping : ndarray, shape (n,)
        Viscous damping B's diagonal [N m s/rad].
    coulomb : ndarray, shape (n,)
        Coulomb friction magnitudes [N m].

    Attributes
    ----------
    n : int
        Number of joints.

    Methods
    -------
    mass(q) -> (n, n)
        M(q) [kg m^2], symmetric.
    coriolis(q, qd) -> (n, n)
        C(q, qd) from the Christoffel symbols [N m s/rad].
    gravity(q) -> (n,)
        g(q) [N m], the torque that holds the arm still.
    inverse(q, qd, qdd) -> (n,)
        u = M qdd + C qd + B qd + f_c(qd) + g [N m].
    forward(q, qd, u) -> (n,)
        qdd = M^-1 (u - C qd - B qd - f_c(qd) - g) [rad/s^2].
    bias(q, qd) -> (n,)
        C qd + B qd + f_c(qd) + g: ``inverse`` at qdd = 0 [N m].
    regressor(q, qd, qdd) -> (n, 13 n)
        Y with ``Y @ robot.parameters == inverse(q, qd, qdd)``.
    reference_regressor(q, qd, v, a) -> (n, 13 n)
        Y with ``Y @ robot.parameters == M a + C(q, qd) v + B v + F_c sign(qd) + g``
        (the passivity-based laws' regressor; ``v = qd, a = qdd`` is ``regressor``).
    rigid_regressor(q, qd, qdd) -> (n, 10 n)
        Pinocchio's rigid-body regressor alone (the first 10 n columns).
    potential(q) -> float
        P(q) [J].
    kinematics(q, qd, frame_id) -> (pose (4, 4), J (6, n), Jdot_qd (6,))
        One forward pass: the frame's pose in the world, its geometric
        Jacobian and Jdot qd, both ``"local_world_aligned"`` (linear rows
        first), as :meth:`Robot.frame_pose`, :meth:`Robot.jacobian` and
        :meth:`Robot.jacobian_dot_qd` give them.
    """

    def __init__(self, model: pin.Model, damping: np.ndarray, coulomb: np.ndarray) -> None:
        self._model = model  # shared, never modified
        self._data = data = model.createData()
        self.n = n = model.nv
        self._damping = b = np.array(damping, dtype=float)
        self._coulomb = fc = np.array(coulomb, dtype=float)
        self._zero = zero = np.zeros(n)
        zero.flags.writeable = False
        damped, rubbing = bool(np.any(b != 0)), bool(np.any(fc != 0))
        # partial objects call straight into Pinocchio: no Python frame in between
        self.mass = partial(pin.crba, model, data)
        self.coriolis = partial(pin.computeCoriolisMatrix, model, data)
        self.gravity = partial(pin.computeGeneralizedGravity, model, data)
        rnea, aba = partial(pin.rnea, model, data), partial(pin.aba, model, data)
        self._rnea = rnea
        if not damped and not rubbing:
            self.inverse = rnea
            self.forward = aba
        elif not rubbing:
            self.inverse = lambda q, qd, qdd: rnea(q, qd, qdd) + b * qd
            self.forward = lambda q, qd, u: aba(q, qd, u - b * qd)
        else:
            sign = np.sign
            self.inverse = lambda q, qd, qdd: rnea(q, qd, qdd) + (b * qd + fc * sign(qd))
            self.forward = lambda q, qd, u: aba(q, qd, u - (b * qd + fc * sign(qd)))
        # Pinocchio's rigid-body regressor alone, (n, 10 n): the first 10 n columns of regressor
        self.rigid_regressor = partial(pin.computeJointTorqueRegressor, model, data)
        self._nframes = len(model.frames)
        if n == 1:  # eigenpy returns an (N, 1) or (1, N) matrix as a vector: keep the documented shapes
            bare = self.rigid_regressor
            self.rigid_regressor = lambda q, qd, qdd: bare(q, qd, qdd).reshape(1, 10)
        idx = np.arange(n)
        self._diag = idx * 13 * n + 10 * n + idx

    def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C qd + B qd + f_c(qd) + g, shape (n,) [N m]: ``inverse`` at qdd = 0.

        Parameters
        ----------
        q, qd : ndarray, shape (n,)
            Joint positions and velocities.
        """
        return self.inverse(q, qd, self._zero)

    def regressor(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Y(q, qd, qdd), shape (n, 13 n): rigid-body columns, then armature, damping, Coulomb.

        Parameters
        ----------
        q, qd, qdd : ndarray, shape (n,)
            Joint positions, velocities and accelerations.
        """
        n = self.n
        Y = np.zeros((n, 13 * n))
        Y[:, : 10 * n] = self.rigid_regressor(q, qd, qdd)
        flat = Y.reshape(-1)  # a view: the diagonals of the last three blocks by flat index
        flat[self._diag] = qdd
        flat[self._diag + n] = qd
        flat[self._diag + 2 * n] = np.sign(qd)
        return Y

    def reference_regressor(self, q: np.ndarray, qd: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Y(q, qd, v, a), shape (n, 13 n): ``Y theta = M a + C(q, qd) v + B v + F_c sign(qd) + g``.

        The Christoffel symbols c_ijk are symmetric in j, k, so C(q, x) y is a
        symmetric bilinear form N(x, y) with N(x, x) = C(q, x) x. With
        ``R(x, a) = M a + N(x, x) + g`` (Pinocchio's regressor at (q, x, a)),
        ``N((qd+v)/2, (qd+v)/2) - N((qd-v)/2, (qd-v)/2) = N(qd, v)``, so

            R((qd + v)/2, a) - R((qd - v)/2, 0) + R(0, 0) = M a + C(q, qd) v + g

        exactly: three rigid-body regressor calls.

        Parameters
        ----------
        q, qd : ndarray, shape (n,)
            Joint positions and velocities (qd sets C and the sign of the Coulomb friction).
        v, a : ndarray, shape (n,)
            The velocity C and B multiply and the acceleration M multiplies.
        """
        n = self.n
        reg, zero = self.rigid_regressor, self._zero
        Y = np.zeros((n, 13 * n))
        half_sum, half_diff = 0.5 * (qd + v), 0.5 * (qd - v)
        rigid = Y[:, : 10 * n]
        rigid += np.reshape(reg(q, half_sum, a), (n, 10 * n))
        rigid -= np.reshape(reg(q, half_diff, zero), (n, 10 * n))
        rigid += np.reshape(reg(q, zero, zero), (n, 10 * n))
        flat = Y.reshape(-1)
        flat[self._diag] = a
        flat[self._diag + n] = v
        flat[self._diag + 2 * n] = np.sign(qd)
        return Y

    def potential(self, q: np.ndarray) -> float:
        """Gravitational potential energy P(q) [J].

        Parameters
        ----------
        q : ndarray, shape (n,)
            Joint positions.
        """
        return float(pin.computePotentialEnergy(self._model, self._data, q))

    def kinematics(self, q: np.ndarray, qd: np.ndarray, frame_id: int):
        """Pose (4, 4), Jacobian (6, n) and Jdot qd (6,) of a frame, from one forward pass.

        Both the Jacobian and Jdot qd are ``"local_world_aligned"``: the twist
        of the frame origin in world axes, linear rows first; Jdot qd is the
        classical acceleration of the frame at qdd = 0 (centripetal terms
        included), so ``d/dt (J qd) = J qdd + Jdot qd``.

        Parameters
        ----------
        q, qd : ndarray, shape (n,)
            Joint positions and velocities.
        frame_id : int
            From :meth:`torquelab.Robot.frame_id`.

        Returns
        -------
        pose : ndarray, shape (4, 4)
        J : ndarray, shape (6, n)
        Jdot_qd : ndarray, shape (6,)
        """
        model, data = self._model, self._data
        self._check_frame(frame_id)
        pin.forwardKinematics(model, data, q, qd, self._zero)
        pin.computeJointJacobians(model, data)
        placement = pin.updateFramePlacement(model, data, frame_id)
        J = pin.getFrameJacobian(model, data, frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        acc = pin.getFrameClassicalAcceleration(model, data, frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return placement.homogeneous, J.reshape(6, self.n), acc.vector

    def frame_jacobian(self, q: np.ndarray, frame_id: int, kind: str = "local_world_aligned") -> np.ndarray:
        """Geometric Jacobian (6, n) of a frame, in the ``kind`` of :meth:`Robot.jacobian`.

        Parameters
        ----------
        q : ndarray, shape (n,)
            Joint positions.
        frame_id : int
            From :meth:`torquelab.Robot.frame_id`.
        kind : {"local_world_aligned", "world", "local"}
            Where the twist is expressed.
        """
        model, data = self._model, self._data
        self._check_frame(frame_id)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacement(model, data, frame_id)
        return pin.getFrameJacobian(model, data, frame_id, reference_frame(kind)).reshape(6, self.n)

    def frame_acceleration(self, q: np.ndarray, qd: np.ndarray, frame_id: int,
                           kind: str = "local_world_aligned") -> np.ndarray:
        """Jdot qd (6,) of a frame, in the ``kind`` of :meth:`Robot.jacobian_dot_qd`.

        Parameters
        ----------
        q, qd : ndarray, shape (n,)
            Joint positions and velocities.
        frame_id : int
            From :meth:`torquelab.Robot.frame_id`.
        kind : {"local_world_aligned", "world", "local"}
            Where the acceleration is expressed.
        """
        model, data = self._model, self._data
        ref = reference_frame(kind)
        self._check_frame(frame_id)
        pin.forwardKinematics(model, data, q, qd, self._zero)
        pin.updateFramePlacement(model, data, frame_id)
        if kind == "local_world_aligned":
            return pin.getFrameClassicalAcceleration(model, data, frame_id, ref).vector
        # the twist's own coordinates: its time derivative is the spatial acceleration
        return pin.getFrameAcceleration(model, data, frame_id, ref).vector

    def frame_pose(self, q: np.ndarray, frame_id: int) -> np.ndarray:
        """Homogeneous transform (4, 4) of a frame in the world.

        Parameters
        ----------
        q : ndarray, shape (n,)
            Joint positions.
        frame_id : int
            From :meth:`torquelab.Robot.frame_id`.
        """
        self._check_frame(frame_id)
        pin.forwardKinematics(self._model, self._data, q)
        return pin.updateFramePlacement(self._model, self._data, frame_id).homogeneous

    def _check_frame(self, frame_id) -> None:
        # the one check the kernel makes: Pinocchio reads out of bounds (and crashes) on a bad index
        if not 0 <= frame_id < self._nframes:
            raise ValueError(f"frame_id: expected an index from Robot.frame_id (0 to {self._nframes - 1}), got {frame_id!r}")

    def __reduce__(self):
        # the scratch Data is rebuilt, never shipped
        return (Kernel, (self._model, self._damping, self._coulomb))

    def __repr__(self) -> str:
        return f"Kernel(n={self.n})"
