"""The Robot: rigid bodies from Pinocchio, plus actuators and friction.

Equation of motion (the one convention of torquelab)::

    M(q) qdd + C(q, qd) qd + B qd + f_c(qd) + g(q) = u

with ``M = D + diag(r^2 J_m) + J_joint``, ``B = diag(r^2 (B_m + K_b K_m / R)) + B_joint``,
``f_c(qd) = F_c sign(qd)`` (Coulomb, per joint) and ``g(q)`` the torque the
joints must supply to hold the arm still. The rotor inertias are Pinocchio's
``armature``, so CRBA, RNEA and ABA include them exactly.

The checked methods here (``mass_matrix``, ``inverse_dynamics``, ...) validate
their arguments and call the robot's public fast layer, :meth:`Robot.kernel`,
which the simulator, the control laws and users' own laws use directly.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import check_finite_scalar, check_positive, check_vector, strict_kwargs
from . import _spec
from ._actuator import Actuator
from ._kernel import Kernel
from ._kinematics import RobotKinematics
from ._parameters import RobotParameters
from ._poses import Poses

__all__ = ["Robot", "check_mass_matrix", "check_robot"]


def check_robot(value: Any, name: str = "robot") -> "Robot":
    """Return ``value`` if it is a :class:`Robot`, else raise ValueError naming ``name``.

    The one "is this a Robot?" check of torquelab.

    Parameters
    ----------
    value : object
        What the caller passed.
    name : str
        The argument's name, for the message.

    Returns
    -------
    Robot
    """
    if not isinstance(value, Robot):
        raise ValueError(f"{name}: expected a torquelab Robot, got {type(value).__name__}")
    return value


#: Robots with more joints than this are refused, by the builders and by ``Robot`` itself:
#: Pinocchio's scratch memory (``createData``, the kernels' work arrays) grows about as n^2 to n^3
#: (about 0.5 GB per kernel at 200 joints, about 8 GB at 1,000: ``Robot`` of a 2,000-joint model
#: raised MemoryError inside Pinocchio), and no serial manipulator comes near it.
MAX_JOINTS = 200
MAX_MASS_MATRIX_CONDITION = 1e12
MAX_MASS_MATRIX_ENTRY = 1e12


def check_mass_matrix(robot: "Robot", argument: str) -> None:
    """Refuse a freshly built robot whose M at the zero configuration is not usable.

    ``M(0)`` must be finite with entries at most :data:`MAX_MASS_MATRIX_ENTRY`,
    positive definite (a chain of massless links with no rotors has a
    singular M: no torque gives a defined acceleration) and with a condition
    number at most :data:`MAX_MASS_MATRIX_CONDITION`.
    """
    q0 = np.zeros(robot.n)
    with np.errstate(all="ignore"):
        M = robot.kernel().mass(q0)
    if not np.all(np.abs(M) <= MAX_MASS_MATRIX_ENTRY):
        raise ValueError(f"{argument}: the mass matrix M at the zero configuration is not finite or has entries "
                         f"above {MAX_MASS_MATRIX_ENTRY:g} (diagonal {np.diag(M).tolist()}); expected masses and "
                         "inertias of physical size")
    eig = np.linalg.eigvalsh(M)
    if not eig[0] > 0:
        raise ValueError(f"{argument}: the mass matrix M at the zero configuration is singular or not positive "
                         f"definite (smallest eigenvalue {eig[0]:.3g} kg m^2): every joint must move some mass "
                         "or inertia (a massless link with no rotor gives a singular M)")
    if eig[-1] > MAX_MASS_MATRIX_CONDITION * eig[0]:
        raise ValueError(f"{argument}: the mass matrix M at the zero configuration has condition number "
                         f"{eig[-1] / eig[0]:.3g} (eigenvalues {eig[0]:.3g} to {eig[-1]:.3g} kg m^2), above "
                         f"{MAX_MASS_MATRIX_CONDITION:g}: forward dynamics would keep fewer than 4 significant digits; "
                         "expected masses and inertias of comparable physical size")


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


def _finite_result(out: Any, what: str, **inputs: np.ndarray) -> Any:
    """``out`` when finite; else the ValueError of every checked query whose result overflows float64.

    The kernel stays unchecked (the simulator and the laws call it with
    trusted arrays); a checked query computes under ``np.errstate(all="ignore")``
    and hands its result here, so qd = 1e200 is refused naming the arguments
    instead of returning NaN or inf silently.
    """
    if np.all(np.isfinite(out)):
        return out
    units = {"u": " N m", "qd": " rad/s", "v": " rad/s", "qdd": " rad/s^2", "a": " rad/s^2"}
    sizes = " and ".join(f"|{k}| up to {np.abs(v).max():.3g}{units.get(k, '')}" for k, v in inputs.items() if v.size)
    raise ValueError(f"{', '.join(inputs)}: {what} overflows float64 for {sizes}; "
                     "expected arguments of physical size")


def _limits(value: Any, name: str, n: int) -> np.ndarray:
    """A per-joint bound > 0 (inf for none)."""
    if value is None:
        return np.full(n, np.inf)
    arr = check_vector(value, name, n, finite=False)
    if np.any(np.isnan(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name}: expected every entry > 0 (inf for no limit), got {arr.tolist()}")
    return arr


def _rebuild(state: dict[str, Any]) -> "Robot":
    """Unpickle a Robot through its constructor (so it is checked and consistent)."""
    origin = state.pop("origin")
    robot = Robot(**state)
    object.__setattr__(robot, "_origin", origin)
    return robot


class Robot(RobotKinematics, RobotParameters):
    """An immutable serial manipulator model.

    Build one with :meth:`from_dh`, :meth:`from_urdf` or
    ``torquelab.robots.load(name)``; the constructor takes a Pinocchio model
    directly for those who already have one.

    Parameters
    ----------
    model : pinocchio.Model
        Rigid-body model with ``n`` one-degree-of-freedom joints (revolute or
        prismatic, ``nq == nv``), 1 <= n <= ``MAX_JOINTS`` (200; the builders'
        cap, refused before Pinocchio allocates its scratch data). It is
        copied; its armature is replaced.
    name : str
        A label for reports.
    actuators : sequence of Actuator or None, length n
        One motor and gear per joint, or None for a robot driven by joint torques.
    joint_viscous : array_like, shape (n,), optional
        Joint-side viscous friction [N m s/rad], added to B. Default 0.
    joint_coulomb : array_like, shape (n,), optional
        Joint-side Coulomb friction magnitude [N m]. Default 0.
    joint_armature : array_like, shape (n,), optional
        Joint-side inertia added to M's diagonal [kg m^2], besides the
        actuators' ``r^2 J_m`` (e.g. a rotor not modelled as an Actuator).
        Default 0.
    effort_limits : array_like, shape (n,), optional
        Joint torque limits [N m] (a URDF's ``effort``), > 0, inf for none.
        The plant clips to the tighter of these and the actuators' limits.
    velocity_limits : array_like, shape (n,), optional
        Joint speed limits [rad/s or m/s] (a URDF's ``velocity``), > 0, inf
        for none. A run that exceeds one says so; it is not enforced.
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
        joint_armature: Any = None,
        effort_limits: Any = None,
        velocity_limits: Any = None,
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
        if model.nv > MAX_JOINTS:  # before any copy or Data of it: Pinocchio's scratch grows as n^2..n^3
            raise ValueError(f"model: expected at most MAX_JOINTS = {MAX_JOINTS} joints (Pinocchio's scratch memory "
                             f"grows about as n^3), got {model.nv}")
        set_ = object.__setattr__
        model = pin.Model(model)
        n = model.nv
        if not isinstance(name, str):
            raise ValueError(f"name: expected a str, got {type(name).__name__}")

        if actuators is not None:
            if isinstance(actuators, Actuator) or not isinstance(actuators, Sequence):
                raise ValueError(f"actuators: expected a sequence of {n} Actuator objects or None, got {type(actuators).__name__}")
            actuators = tuple(actuators)
            if len(actuators) != n:
                raise ValueError(f"actuators: expected {n} Actuator objects (one per joint), got {len(actuators)}")
            for k, a in enumerate(actuators):
                if not isinstance(a, Actuator):
                    raise ValueError(f"actuators[{k}]: expected an Actuator, got {type(a).__name__}")

        def nonneg(value, label):
            return np.zeros(n) if value is None else check_positive(value, label, n, allow_zero=True)

        viscous = nonneg(joint_viscous, "joint_viscous")
        coulomb = nonneg(joint_coulomb, "joint_coulomb")
        joint_arm = nonneg(joint_armature, "joint_armature")
        effort = _limits(effort_limits, "effort_limits", n)
        speed = _limits(velocity_limits, "velocity_limits", n)

        reflected = np.zeros(n)
        motor_damping = np.zeros(n)
        gain = None
        kinds = ["effort" if np.isfinite(e) else "none" for e in effort]
        u_limit = effort.copy()
        if actuators is not None:
            reflected = np.array([a.reflected_inertia for a in actuators])
            motor_damping = np.array([a.reflected_damping for a in actuators])
            gain = _readonly(np.array([a.voltage_gain for a in actuators]))
            for k, a in enumerate(actuators):
                bound, kind = a.binding_limit()
                if bound < u_limit[k]:
                    u_limit[k], kinds[k] = bound, kind
        model.armature = reflected + joint_arm
        frame_names = tuple(f.name for f in model.frames)
        if tool_frame is None:
            tool_frame = frame_names[-1]
        if not isinstance(tool_frame, str) or not model.existFrame(tool_frame):
            raise ValueError(f"tool_frame: expected one of the robot's frames {list(frame_names)}, got {tool_frame!r}")

        if poses is not None and not isinstance(poses, Mapping):
            raise ValueError(f"poses: expected a mapping of pose name to configuration, got {type(poses).__name__}")
        checked = {}
        for key, value in (poses or {}).items():
            if not isinstance(key, str):
                raise ValueError(f"poses: expected pose names as str, got {key!r}")
            checked[key] = _readonly(check_vector(value, f"poses[{key!r}]", n))

        set_(self, "_model", model)
        set_(self, "name", name)
        set_(self, "n", n)
        set_(self, "actuators", actuators)
        set_(self, "_viscous", _readonly(viscous))
        set_(self, "_joint_armature", _readonly(joint_arm))
        set_(self, "_b", _readonly(motor_damping + viscous))
        set_(self, "_fc", _readonly(coulomb))
        set_(self, "_effort", _readonly(effort))
        set_(self, "voltage_gain", gain)
        set_(self, "torque_limits", _readonly(u_limit))
        set_(self, "torque_limit_kinds", tuple(kinds))
        set_(self, "velocity_limits", _readonly(speed))
        set_(self, "joint_names", tuple(model.names[1:]))
        set_(self, "frame_names", frame_names)
        set_(self, "tool_frame", tool_frame)
        set_(self, "_tool_id", model.getFrameId(tool_frame))
        set_(self, "poses", Poses(name, checked))
        set_(self, "_lower", _readonly(np.array(model.lowerPositionLimit, dtype=float)))
        set_(self, "_upper", _readonly(np.array(model.upperPositionLimit, dtype=float)))
        set_(self, "_k", Kernel(model, self._b, self._fc))
        set_(self, "_origin", None)

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError(f"Robot is immutable: cannot set {key!r} (build a new robot instead)")

    def __delattr__(self, key: str) -> None:
        raise AttributeError(f"Robot is immutable: cannot delete {key!r}")

    def _constructor_arguments(self) -> dict[str, Any]:
        """What the constructor needs to build this robot again."""
        return {
            "model": self._model,
            "name": self.name,
            "actuators": self.actuators,
            "joint_viscous": self._viscous,
            "joint_coulomb": self._fc,
            "joint_armature": self._joint_armature,
            "effort_limits": self._effort,
            "velocity_limits": self.velocity_limits,
            "tool_frame": self.tool_frame,
            "poses": dict(self.poses),
        }

    def _replace(self, **changes: Any) -> "Robot":
        """A new robot with some constructor arguments changed (built and checked anew)."""
        args = self._constructor_arguments()
        args.update(changes)
        new = Robot(**args)
        check_mass_matrix(new, "theta" if "model" in changes else "actuators")
        return new

    def __reduce__(self):
        state = self._constructor_arguments()
        state["origin"] = copy.deepcopy(self._origin)
        return (_rebuild, (state,))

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

    # ------------------------------------------------------------------ fast layer
    def kernel(self) -> Kernel:
        """A new :class:`~torquelab.robot.Kernel`: this robot's unchecked fast calls.

        ``k = robot.kernel()`` then ``k.mass(q)``, ``k.coriolis(q, qd)``,
        ``k.gravity(q)``, ``k.inverse(q, qd, qdd)``, ``k.forward(q, qd, u)``,
        ``k.bias(q, qd)``, ``k.regressor(q, qd, qdd)``, ``k.potential(q)`` and
        ``k.kinematics(q, qd, robot.frame_id(name))`` take float64 arrays of
        shape (n,) and check nothing. Each kernel has its own scratch memory:
        make one per rollout or thread, and one per controller.

        Returns
        -------
        Kernel
        """
        return Kernel(self._model, self._b, self._fc)

    def frame_id(self, frame: str | None = None) -> int:
        """The index of ``frame`` (default the tool frame) for :meth:`Kernel.kinematics`.

        Parameters
        ----------
        frame : str, optional
            One of :attr:`frame_names`.

        Returns
        -------
        int
        """
        return self._frame_id(frame)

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
        """diag(r^2 J_m) + J_joint, shape (n, n) [kg m^2]: the part of M outside the rigid bodies."""
        return np.diag(self._model.armature)

    @property
    def joint_viscous(self) -> np.ndarray:
        """Joint-side viscous friction, shape (n,) [N m s/rad] (B less the actuators' part)."""
        return self._viscous.copy()

    @property
    def joint_armature(self) -> np.ndarray:
        """Joint-side inertia on M's diagonal, shape (n,) [kg m^2] (besides the actuators' rotors)."""
        return self._joint_armature.copy()

    @property
    def effort_limits(self) -> np.ndarray:
        """Joint-side torque limits, shape (n,) [N m] (inf where none); see :attr:`torque_limits`."""
        return self._effort.copy()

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
        return self._k.mass(self._q(q))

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
        qd = self._q(qd, "qd")
        with np.errstate(all="ignore"):
            out = self._k.coriolis(self._q(q), qd)
        return _finite_result(out, "C(q, qd)", qd=qd)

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
        return self._k.gravity(self._q(q))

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
        q, qd, qdd = self._q(q), self._q(qd, "qd"), self._q(qdd, "qdd")
        with np.errstate(all="ignore"):
            out = self._k.inverse(q, qd, qdd)
        return _finite_result(out, "the torque", qd=qd, qdd=qdd)

    @strict_kwargs
    def forward_dynamics(self, q, qd, u) -> np.ndarray:
        """qdd = M^-1 (u - C qd - B qd - f_c(qd) - g), shape (n,) [rad/s^2].

        Parameters
        ----------
        q, qd : array_like, shape (n,)
            Joint positions and velocities.
        u : array_like, shape (n,)
            Joint torques [N m].

        Raises
        ------
        ValueError
            If an argument is bad, or the acceleration overflows (e.g. u = 1e308).
        """
        q, qd, u = self._q(q), self._q(qd, "qd"), self._q(u, "u")
        with np.errstate(all="ignore"):
            qdd = self._k.forward(q, qd, u)
        return _finite_result(qdd, "the acceleration", u=u, qd=qd)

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
        with np.errstate(all="ignore"):
            qdd = self._k.forward(q, qd, u)
        return np.concatenate([qd, _finite_result(qdd, "the acceleration", u=u, qd=qd)])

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
        with np.errstate(all="ignore"):
            out = 0.5 * float(qd @ self._k.mass(q) @ qd)
        return _finite_result(out, "the kinetic energy", qd=qd)

    @strict_kwargs
    def potential_energy(self, q) -> float:
        """Gravitational potential energy P(q) [J], with dP/dq = g(q).

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint positions.
        """
        return self._k.potential(self._q(q))

    # --------------------------------------------------------------- actuators
    def _require_actuators(self, what: str) -> np.ndarray:
        if self.voltage_gain is None:
            raise ValueError(f"{what}: robot {self.name!r} has no actuators (built with actuators=None)")
        return self.voltage_gain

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

    @strict_kwargs
    def with_actuators(self, actuators: Sequence[Actuator] | None) -> "Robot":
        """A copy of this robot with other actuators.

        The joint-side terms (viscous and Coulomb friction, joint armature,
        effort limits) are kept; M and B change by what the actuators change.

        Parameters
        ----------
        actuators : sequence of Actuator (length n) or None
            The new motors and gears; None removes them.
        """
        new = self._replace(actuators=actuators)
        object.__setattr__(new, "_origin", _spec.modified_origin(self._origin, new))
        return new

    @strict_kwargs
    def with_elasticity(self, stiffness, *, damping=0.0, motor_inertia=None, motor_damping=None,
                        measured: str = "link"):
        """This arm with elastic joints: Spong's reduced flexible-joint model.

        The actuators' rotor inertia ``r^2 J_m`` and damping move to a motor
        coordinate q2 per joint, tied to the link coordinate q1 by a spring
        ``K (q1 - q2) + D (q1d - q2d)``; see :class:`~torquelab.robot.FlexibleRobot`.

        Parameters
        ----------
        stiffness : float or array_like, shape (n,)
            Joint stiffness K [N m/rad], finite and > 0.
        damping : float or array_like, shape (n,)
            Spring damping D [N m s/rad], >= 0.
        motor_inertia : float or array_like, shape (n,), optional
            Reflected rotor inertia J [kg m^2], > 0; default the actuators'.
        motor_damping : float or array_like, shape (n,), optional
            Reflected motor damping B_m [N m s/rad], >= 0; default the actuators'.
        measured : {"link", "motor"}
            The coordinate a rigid-model law is given as q, qd.

        Returns
        -------
        FlexibleRobot
        """
        from ._flexible import FlexibleRobot

        return FlexibleRobot(self, stiffness, damping=damping, motor_inertia=motor_inertia,
                             motor_damping=motor_damping, measured=measured)

    # --------------------------------------------------------------- description
    def spec(self) -> dict[str, Any] | None:
        """A JSON-serialisable description that :meth:`from_spec` builds this robot from.

        ``{"source": ..., "modified": None or {...}}``: how the robot was first
        built (``{"library": name, "options": ...}``, ``{"urdf": path, ...}`` or
        ``{"dh": rows, ...}``) and, when it was changed since
        (:meth:`with_parameters`, :meth:`with_actuators`, ...), the rigid-body
        parameters, actuators and joint-side terms it has now. None for a robot built directly from a
        Pinocchio model, which no file can describe.

        Returns
        -------
        dict or None
        """
        return copy.deepcopy(self._origin)

    @staticmethod
    def from_spec(spec: Mapping[str, Any]) -> "Robot":
        """Build the robot a :meth:`spec` describes (nothing in it is executed).

        Parameters
        ----------
        spec : mapping
            As returned by :meth:`spec`.

        Returns
        -------
        Robot
        """
        return _spec.robot_from_spec(spec)
