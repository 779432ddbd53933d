"""The Robot: rigid bodies from Pinocchio, plus actuators and friction.

Equation of motion (the one convention of torquelab)::

    M(q) qdd + C(q, qd) qd + B qd + f_c(qd) + g(q) = u

with ``M = D + diag(r^2 J_m)``, ``B = diag(r^2 (B_m + K_b K_m / R)) + B_joint``,
``f_c(qd) = F_c sign(qd)`` (Coulomb, per joint) and ``g(q)`` the torque the
joints must supply to hold the arm still. The rotor inertias are Pinocchio's
``armature``, so CRBA, RNEA and ABA include them exactly.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import check_finite_scalar, check_positive, check_vector, strict_kwargs
from . import _parameters as _params
from ._actuator import Actuator

__all__ = ["Robot"]

_JACOBIAN_KINDS = {
    "world": pin.ReferenceFrame.WORLD,
    "local": pin.ReferenceFrame.LOCAL,
    "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
}


def _reference_frame(kind: Any) -> pin.ReferenceFrame:
    """Pinocchio's reference frame for a Jacobian ``kind``, or a ValueError naming it."""
    if not isinstance(kind, str) or kind not in _JACOBIAN_KINDS:
        raise ValueError(f"kind: expected one of {sorted(_JACOBIAN_KINDS)}, got {kind!r}")
    return _JACOBIAN_KINDS[kind]


class Robot:
    """An immutable serial manipulator model.

    Build one with :meth:`from_dh`, :meth:`from_urdf` or
    ``torquelab.robots.load(name)``; the constructor takes a Pinocchio model
    directly for those who already have one.

    Parameters
    ----------
    model : pinocchio.Model
        Rigid-body model with ``n`` one-degree-of-freedom joints (revolute or
        prismatic, ``nq == nv``). It is copied; its armature is replaced.
    name : str
        A label for reports.
    actuators : sequence of Actuator or None, length n
        One motor and gear per joint, or None for a robot driven by joint torques.
    joint_viscous : array_like, shape (n,), optional
        Joint-side viscous friction [N m s/rad], added to B. Default 0.
    joint_coulomb : array_like, shape (n,), optional
        Joint-side Coulomb friction magnitude [N m]. Default 0.
    tool_frame : str, optional
        The frame :meth:`frame_pose` reports by default (the end effector).
        Default: the last frame of the model.
    poses : mapping of str to array_like (n,), optional
        Named configurations, e.g. ``{"qz": zeros}``.
    """

    @strict_kwargs
    def __init__(
        self,
        model: pin.Model,
        *,
        name: str = "robot",
        actuators: Sequence[Actuator] | None = None,
        joint_viscous: Any = None,
        joint_coulomb: Any = None,
        tool_frame: str | None = None,
        poses: Mapping[str, Any] | None = None,
    ) -> None:
        if not isinstance(model, pin.Model):
            raise ValueError(f"model: expected a pinocchio.Model, got {type(model).__name__}")
        if model.nq != model.nv:
            raise ValueError(
                "model: expected only one-degree-of-freedom joints (nq == nv); got "
                f"nq={model.nq}, nv={model.nv} (continuous or free joints are not supported)"
            )
        if model.nv == 0:
            raise ValueError("model: expected at least one joint, got none")
        self._model = pin.Model(model)
        n = self._model.nv
        if not isinstance(name, str):
            raise ValueError(f"name: expected a str, got {type(name).__name__}")
        self.name = name
        self.n = n

        if actuators is not None:
            if isinstance(actuators, Actuator) or not isinstance(actuators, Sequence):
                raise ValueError(f"actuators: expected a sequence of {n} Actuator objects or None, got {type(actuators).__name__}")
            actuators = tuple(actuators)
            if len(actuators) != n:
                raise ValueError(f"actuators: expected {n} Actuator objects (one per joint), got {len(actuators)}")
            for k, a in enumerate(actuators):
                if not isinstance(a, Actuator):
                    raise ValueError(f"actuators[{k}]: expected an Actuator, got {type(a).__name__}")
        self.actuators: tuple[Actuator, ...] | None = actuators

        viscous = np.zeros(n) if joint_viscous is None else check_positive(joint_viscous, "joint_viscous", n, allow_zero=True)
        coulomb = np.zeros(n) if joint_coulomb is None else check_positive(joint_coulomb, "joint_coulomb", n, allow_zero=True)
        armature = np.zeros(n)
        motor_damping = np.zeros(n)
        self._gain = None  # r K_m / R per joint
        if actuators is not None:
            armature = np.array([a.reflected_inertia for a in actuators])
            motor_damping = np.array([a.reflected_damping for a in actuators])
            self._gain = np.array([a.voltage_gain for a in actuators])
            self._gain.setflags(write=False)
        self._model.armature = armature
        self._data = self._model.createData()
        self._viscous = viscous
        self._b = motor_damping + viscous
        self._fc = coulomb
        self._has_coulomb = bool(np.any(coulomb > 0))
        self._has_damping = bool(np.any(self._b != 0))
        # |u| bound the plant itself enforces (voltage, current, torque limits)
        self._u_limit = np.array([a.torque_limit() for a in actuators]) if actuators else np.full(n, np.inf)
        for arr in (self._b, self._fc, self._viscous, self._u_limit):
            arr.setflags(write=False)

        self.joint_names: tuple[str, ...] = tuple(self._model.names[1:])
        self.frame_names: tuple[str, ...] = tuple(f.name for f in self._model.frames)
        if tool_frame is None:
            tool_frame = self.frame_names[-1]
        self._tool_id = self._frame_id(tool_frame, "tool_frame")
        self.tool_frame = tool_frame

        if poses is not None and not isinstance(poses, Mapping):
            raise ValueError(f"poses: expected a mapping of pose name to configuration, got {type(poses).__name__}")
        checked = {}
        for key, value in (poses or {}).items():
            arr = check_vector(value, f"poses[{key!r}]", n)
            arr.setflags(write=False)
            checked[str(key)] = arr
        self.poses: Mapping[str, np.ndarray] = MappingProxyType(checked)
        self._lower = np.array(self._model.lowerPositionLimit, dtype=float)
        self._upper = np.array(self._model.upperPositionLimit, dtype=float)
        self._frozen = True

    def __setattr__(self, key: str, value: Any) -> None:
        # public attributes are fixed once built (private scratch may change)
        if not key.startswith("_") and getattr(self, "_frozen", False):
            raise AttributeError(f"Robot is immutable: cannot set {key!r} (build a new robot instead)")
        object.__setattr__(self, key, value)

    @classmethod
    def _from_parts(cls, like: "Robot", model: pin.Model, *, armature, damping, coulomb) -> "Robot":
        """A robot like ``like`` with another rigid-body model and explicit armature, B and F_c.

        The actuators are kept for their voltage map and limits; M and B
        come from the numbers given (they need not match r^2 J_m any more).
        """
        new = cls(model, name=like.name, actuators=like.actuators, tool_frame=like.tool_frame, poses=like.poses)
        new._model.armature = np.asarray(armature, dtype=float).copy()
        new._data = new._model.createData()
        new._viscous = np.asarray(damping, dtype=float) - (like._b - like._viscous)
        new._b = np.asarray(damping, dtype=float).copy()
        new._fc = np.asarray(coulomb, dtype=float).copy()
        new._has_coulomb = bool(np.any(new._fc > 0))
        new._has_damping = bool(np.any(new._b != 0))
        for arr in (new._b, new._fc, new._viscous):
            arr.setflags(write=False)
        return new

    # ------------------------------------------------------------------ builders
    @classmethod
    def from_dh(cls, links, **options) -> "Robot":
        """Build a robot from a Denavit-Hartenberg table; see :func:`torquelab.robot.from_dh`."""
        from ._dh import from_dh

        return from_dh(links, **options)

    @classmethod
    def from_urdf(cls, path, **options) -> "Robot":
        """Build a robot from a URDF file; see :func:`torquelab.robot.from_urdf`."""
        from ._urdf import from_urdf

        return from_urdf(path, **options)

    # --------------------------------------------------------------- attributes
    @property
    def damping(self) -> np.ndarray:
        """B, shape (n, n) [N m s/rad]: reflected motor damping plus joint viscous friction."""
        return np.diag(self._b)

    @property
    def coulomb(self) -> np.ndarray:
        """Coulomb friction magnitudes F_c, shape (n,) [N m]."""
        return self._fc.copy()

    @property
    def rotor_inertia(self) -> np.ndarray:
        """J = diag(r^2 J_m), shape (n, n) [kg m^2]: the actuators' part of M."""
        return np.diag(self._model.armature)

    @property
    def torque_limits(self) -> np.ndarray:
        """Bound on |u| per joint, shape (n,) [N m], from the actuators' limits (inf where none).

        The simulator clips the applied torque to it, whatever a controller asks for.
        """
        return self._u_limit.copy()

    @property
    def gravity(self) -> np.ndarray:
        """Gravity acceleration vector in the world frame, shape (3,) [m/s^2]."""
        return np.array(self._model.gravity.linear)

    @property
    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper joint limits, each shape (n,) (+-inf where none)."""
        return self._lower.copy(), self._upper.copy()

    def pinocchio_model(self) -> pin.Model:
        """A copy of the Pinocchio model (with the rotor inertias as armature)."""
        return pin.Model(self._model)

    def __repr__(self) -> str:
        motors = "with actuators" if self.actuators is not None else "torque-driven"
        return f"Robot({self.name!r}, n={self.n}, {motors})"

    # --------------------------------------------------------------- checks
    def _q(self, q: Any, name: str = "q") -> np.ndarray:
        return check_vector(q, name, self.n)

    def _frame_id(self, frame: str | None, name: str = "frame") -> int:
        if frame is None:
            return self._tool_id
        if not isinstance(frame, str) or not self._model.existFrame(frame):
            raise ValueError(f"{name}: expected one of the robot's frames {list(self.frame_names)}, got {frame!r}")
        return self._model.getFrameId(frame)

    # --------------------------------------------------------------- dynamics
    @strict_kwargs
    def mass_matrix(self, q) -> np.ndarray:
        """Inertia matrix M(q) = D(q) + diag(r^2 J_m).

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint positions [rad or m].

        Returns
        -------
        ndarray, shape (n, n)
            Symmetric positive definite [kg m^2].
        """
        return self._mass(self._q(q))

    def _mass(self, q: np.ndarray) -> np.ndarray:
        M = pin.crba(self._model, self._data, q)
        return np.triu(M) + np.triu(M, 1).T

    @strict_kwargs
    def coriolis_matrix(self, q, qd) -> np.ndarray:
        """Coriolis and centrifugal matrix C(q, qd) from the Christoffel symbols.

        ``C_ij = sum_k c_ijk qd_k`` with ``c_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2``,
        so that ``Mdot - 2C`` is skew-symmetric.

        Parameters
        ----------
        q, qd : array_like, shape (n,)
            Joint positions [rad] and velocities [rad/s].

        Returns
        -------
        ndarray, shape (n, n)
            [N m s/rad]
        """
        return self._coriolis(self._q(q), self._q(qd, "qd"))

    def _coriolis(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return np.array(pin.computeCoriolisMatrix(self._model, self._data, q, qd))

    @strict_kwargs
    def gravity_torque(self, q) -> np.ndarray:
        """g(q), shape (n,) [N m]: the joint torque that holds the arm still at q.

        ``u = gravity_torque(q)`` keeps a robot at rest at ``q`` (with no
        Coulomb friction to help it).

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint positions.
        """
        return self._gravity(self._q(q))

    def _gravity(self, q: np.ndarray) -> np.ndarray:
        return np.array(pin.computeGeneralizedGravity(self._model, self._data, q))

    @strict_kwargs
    def friction_torque(self, qd) -> np.ndarray:
        """Coulomb friction f_c(qd) = F_c sign(qd), shape (n,) [N m].

        Viscous friction is not included here: it is part of B (:attr:`damping`).

        Parameters
        ----------
        qd : array_like, shape (n,)
            Joint velocities.
        """
        return self._fc * np.sign(self._q(qd, "qd"))

    @strict_kwargs
    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """u = M qdd + C qd + B qd + f_c(qd) + g, shape (n,) [N m].

        Parameters
        ----------
        q, qd, qdd : array_like, shape (n,)
            Joint positions, velocities and accelerations.
        """
        return self._inverse(self._q(q), self._q(qd, "qd"), self._q(qdd, "qdd"))

    def _inverse(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        u = pin.rnea(self._model, self._data, q, qd, qdd) + self._b * qd
        if self._has_coulomb:
            u += self._fc * np.sign(qd)
        return u

    @strict_kwargs
    def forward_dynamics(self, q, qd, u) -> np.ndarray:
        """qdd = M^-1 (u - C qd - B qd - f_c(qd) - g), shape (n,) [rad/s^2].

        Parameters
        ----------
        q, qd : array_like, shape (n,)
            Joint positions and velocities.
        u : array_like, shape (n,)
            Joint torques [N m].
        """
        return self._forward(self._q(q), self._q(qd, "qd"), self._q(u, "u"))

    def _forward(self, q: np.ndarray, qd: np.ndarray, u: np.ndarray) -> np.ndarray:
        # never in place: u may be the caller's (or the controller's) array
        tau = u - self._b * qd if self._has_damping else u
        if self._has_coulomb:
            tau = tau - self._fc * np.sign(qd)
        return pin.aba(self._model, self._data, q, qd, tau)

    @strict_kwargs
    def state_derivative(self, t: float, z, u) -> np.ndarray:
        """The lecture's ``stateder``: zdot = [qd; qdd] for z = [q; qd].

        Parameters
        ----------
        t : float
            Time [s] (the model is time-invariant; kept for ``solve_ivp``).
        z : array_like, shape (2n,)
            State [q; qd].
        u : array_like, shape (n,)
            Joint torques [N m].

        Returns
        -------
        ndarray, shape (2n,)
        """
        check_finite_scalar(t, "t")
        z = check_vector(z, "z", 2 * self.n)
        u = self._q(u, "u")
        q, qd = z[: self.n], z[self.n :]
        return np.concatenate([qd, self._forward(q, qd, u)])

    # --------------------------------------------------------------- parameters
    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the entries of :attr:`parameters`, length 13 n."""
        return _params.parameter_names(self)

    @property
    def parameters(self) -> np.ndarray:
        """The parameter vector theta, shape (13 n,), with ``regressor(q, qd, qdd) @ theta == inverse_dynamics``.

        Per link (Pinocchio's dynamic parameters about the joint frame origin):
        m, m c (3), I_xx, I_xy, I_yy, I_xz, I_yz, I_zz; then the rotor
        inertias r^2 J_m (n), the viscous damping B (n) and the Coulomb
        magnitudes F_c (n). See :attr:`parameter_names`.
        """
        return _params.parameters(self)

    @strict_kwargs
    def regressor(self, q, qd, qdd) -> np.ndarray:
        """Y(q, qd, qdd), shape (n, 13 n): the dynamics are linear in the parameters.

        Parameters
        ----------
        q, qd, qdd : array_like, shape (n,)
            Joint positions, velocities and accelerations.

        Returns
        -------
        ndarray, shape (n, 13 n)
            With ``Y @ robot.parameters == robot.inverse_dynamics(q, qd, qdd)``.
        """
        return _params.regressor(self, self._q(q), self._q(qd, "qd"), self._q(qdd, "qdd"))

    @strict_kwargs
    def with_parameters(self, theta) -> "Robot":
        """A copy of this robot with the parameter vector ``theta`` (model mismatch, payloads).

        Parameters
        ----------
        theta : array_like, shape (13 n,)
            As :attr:`parameters`. Masses, rotor inertias, damping and Coulomb
            friction must be >= 0 and each link's inertia about its centre of
            mass positive semi-definite.

        Returns
        -------
        Robot
        """
        theta = check_vector(theta, "theta", 13 * self.n)
        return _params.with_parameters(self, theta)

    # --------------------------------------------------------------- energy
    @strict_kwargs
    def kinetic_energy(self, q, qd) -> float:
        """1/2 qd' M(q) qd [J], rotor kinetic energy included.

        Parameters
        ----------
        q, qd : array_like, shape (n,)
            Joint positions and velocities.
        """
        q, qd = self._q(q), self._q(qd, "qd")
        return 0.5 * float(qd @ self._mass(q) @ qd)

    @strict_kwargs
    def potential_energy(self, q) -> float:
        """Gravitational potential energy P(q) [J], with dP/dq = g(q).

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint positions.
        """
        return float(pin.computePotentialEnergy(self._model, self._data, self._q(q)))

    # --------------------------------------------------------------- actuators
    def _require_actuators(self, what: str) -> np.ndarray:
        if self._gain is None:
            raise ValueError(f"{what}: robot {self.name!r} has no actuators (built with actuators=None)")
        return self._gain

    @strict_kwargs
    def voltage_to_torque(self, V) -> np.ndarray:
        """Joint torques u = r K_m / R V, shape (n,) [N m], from motor voltages.

        Parameters
        ----------
        V : array_like, shape (n,)
            Motor voltages [V].
        """
        gain = self._require_actuators("voltage_to_torque")
        return gain * self._q(V, "V")

    @strict_kwargs
    def torque_to_voltage(self, u) -> np.ndarray:
        """Motor voltages V = R / (r K_m) u, shape (n,) [V], that give joint torques u.

        Parameters
        ----------
        u : array_like, shape (n,)
            Joint torques [N m].
        """
        gain = self._require_actuators("torque_to_voltage")
        return self._q(u, "u") / gain

    # --------------------------------------------------------------- kinematics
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
        q = self._q(q)
        pin.framesForwardKinematics(self._model, self._data, q)
        return np.array(self._data.oMf[fid].homogeneous)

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
        ref = _reference_frame(kind)
        q = self._q(q)
        pin.computeJointJacobians(self._model, self._data, q)
        pin.updateFramePlacements(self._model, self._data)
        return np.array(pin.getFrameJacobian(self._model, self._data, fid, ref))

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
        ref = _reference_frame(kind)
        q, qd = self._q(q), self._q(qd, "qd")
        pin.forwardKinematics(self._model, self._data, q, qd, np.zeros(self.n))
        pin.updateFramePlacements(self._model, self._data)
        if kind == "local_world_aligned":
            acc = pin.getFrameClassicalAcceleration(self._model, self._data, fid, ref)
        else:  # the twist's own coordinates: its time derivative is the spatial acceleration
            acc = pin.getFrameAcceleration(self._model, self._data, fid, ref)
        return np.array(acc.vector)

    @strict_kwargs
    def with_actuators(self, actuators: Sequence[Actuator] | None) -> "Robot":
        """A copy of this robot with other actuators.

        Parameters
        ----------
        actuators : sequence of Actuator (length n) or None
            The new motors and gears; None removes them.
        """
        if np.any(self._viscous < 0):
            raise ValueError(
                "actuators: this robot's damping B (set by with_parameters) is below what its own actuators "
                "contribute, so it cannot be split into actuators plus joint friction; change B with "
                "with_parameters after with_actuators instead"
            )
        return Robot(
            self._model,
            name=self.name,
            actuators=actuators,
            joint_viscous=self._viscous,
            joint_coulomb=self._fc,
            tool_frame=self.tool_frame,
            poses=self.poses,
        )
