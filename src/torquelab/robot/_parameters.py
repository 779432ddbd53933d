"""The inertial parameter vector and the regressor: Y(q, qd, qdd) theta = u.

theta stacks, for each link i = 1..n (Pinocchio's dynamic parameters, about
the joint frame origin, in the joint frame):

    m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz

then the rotor inertias (Pinocchio's armature: r_k^2 J_mk plus any joint-side
inertia, n), the total viscous damping B_kk (n) and the Coulomb friction
magnitudes F_ck (n): 13 n numbers in all, so that

    Y = [Y_rigid(q, qd, qdd) | diag(qdd) | diag(qd) | diag(sign qd)]

reproduces the full ``inverse_dynamics`` exactly.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

from .._validation import check_vector, strict_kwargs

__all__ = ["RobotParameters", "parameter_names", "parameters", "with_parameters", "rigid_model"]

LINK_FIELDS = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
_PSD_TOL = 1e-9  # relative round-off allowed on the inertia about the centre of mass


def parameter_names(joint_names) -> tuple[str, ...]:
    names = [f"{f}_{j}" for j in joint_names for f in LINK_FIELDS]
    for prefix in ("armature", "damping", "coulomb"):
        names += [f"{prefix}_{j}" for j in joint_names]
    return tuple(names)


def parameters(model: pin.Model, damping: np.ndarray, coulomb: np.ndarray) -> np.ndarray:
    rigid = [np.asarray(model.inertias[i].toDynamicParameters()) for i in range(1, model.njoints)]
    return np.concatenate(rigid + [np.asarray(model.armature, dtype=float), damping, coulomb])


def _inertia_from_parameters(p: np.ndarray, name: str) -> pin.Inertia:
    """Pinocchio's FromDynamicParameters, also for a massless link (c undefined)."""
    m, mc = p[0], p[1:4]
    I_o = np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])
    if m > 0:
        return pin.Inertia.FromDynamicParameters(p)
    if np.abs(mc).max() > 0:
        raise ValueError(f"{name}: a massless link must have m c = 0, got {mc.tolist()}")
    return pin.Inertia(0.0, np.zeros(3), I_o)


def rigid_model(model: pin.Model, rigid: np.ndarray, joint_names, label: str = "theta") -> pin.Model:
    """A copy of ``model`` with the 10 n rigid-body parameters ``rigid`` (checked)."""
    names = parameter_names(joint_names)
    model = pin.Model(model)
    for k in range(len(joint_names)):
        p = rigid[10 * k : 10 * k + 10]
        if p[0] < 0:
            raise ValueError(f"{label}[{10 * k}] ({names[10 * k]}): expected a mass >= 0, got {p[0]}")
        inertia = _inertia_from_parameters(p, f"{label}[{10 * k}:{10 * k + 10}]")
        I_c = np.asarray(inertia.inertia)
        eig = np.linalg.eigvalsh(0.5 * (I_c + I_c.T))
        if eig.min() < -_PSD_TOL * max(1.0, np.abs(eig).max()):
            raise ValueError(
                f"{label}[{10 * k}:{10 * k + 10}] (link {joint_names[k]!r}): the inertia about the centre "
                f"of mass is not positive semi-definite (eigenvalues {eig.tolist()})"
            )
        model.inertias[k + 1] = inertia
    return model


def with_parameters(robot, theta: np.ndarray):
    """The model and constructor changes that give ``robot`` the parameters ``theta``.

    ``theta`` is already shape-checked. Returns ``(model, changes)`` for
    ``Robot._replace``: the actuators follow the new armature and damping
    (see ``Robot.with_parameters``), so the result describes one set of motors.
    """
    n = robot.n
    names = robot.parameter_names
    model = rigid_model(robot._model, theta[: 10 * n], robot.joint_names)
    tail = theta[10 * n :]
    for block, label in enumerate(("armature", "damping", "coulomb")):
        values = tail[block * n : (block + 1) * n]
        if np.any(values < 0):
            k = int(np.argmin(values))
            raise ValueError(f"theta[{10 * n + block * n + k}] ({names[10 * n + block * n + k]}): expected >= 0, got {values[k]}")
    armature, damping, coulomb = tail[:n], tail[n : 2 * n], tail[2 * n :]
    joint_arm = np.minimum(robot.joint_armature, armature)
    viscous = np.minimum(robot.joint_viscous, damping)
    actuators = robot.actuators
    if actuators is None:
        joint_arm, viscous = armature.copy(), damping.copy()
    else:
        actuators = tuple(
            _motor_with(a, armature[k] - joint_arm[k], damping[k] - viscous[k]) for k, a in enumerate(actuators)
        )
    return model, {"actuators": actuators, "joint_armature": joint_arm, "joint_viscous": viscous,
                   "joint_coulomb": coulomb.copy()}


def _motor_with(motor, reflected_inertia: float, reflected_damping: float):
    """``motor`` with r^2 J_m and r^2 (B_m + K_b K_m / R) set, voltage map and limits kept."""
    r2 = motor.r**2
    electrical = r2 * motor.K_b * motor.K_m / motor.R
    if reflected_damping >= electrical:
        B_m, K_b = (reflected_damping - electrical) / r2, motor.K_b
    else:  # less damping than the back-emf gives: a motor with a smaller back-emf constant
        B_m, K_b = 0.0, reflected_damping * motor.R / (r2 * motor.K_m)
    return dataclasses.replace(motor, J_m=max(reflected_inertia, 0.0) / r2, B_m=B_m, K_b=K_b)


class RobotParameters:
    """The parameter part of :class:`~torquelab.Robot` (not used on its own)."""

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the entries of :attr:`parameters`, length 13 n."""
        return parameter_names(self.joint_names)

    @property
    def parameters(self) -> np.ndarray:
        """The parameter vector theta, shape (13 n,), with ``regressor(q, qd, qdd) @ theta == inverse_dynamics``.

        Per link (Pinocchio's dynamic parameters about the joint frame origin):
        m, m c (3), I_xx, I_xy, I_yy, I_xz, I_yz, I_zz; then the rotor
        inertias (the armature, n), the viscous damping B (n) and the Coulomb
        magnitudes F_c (n). See :attr:`parameter_names`.
        """
        return parameters(self._model, self._b, self._fc)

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
        return self._k.regressor(self._q(q), self._q(qd, "qd"), self._q(qdd, "qdd"))

    @strict_kwargs
    def with_parameters(self, theta) -> "Robot":
        """A copy of this robot with the parameter vector ``theta`` (model mismatch, payloads).

        The actuators follow the parameters, so the robot never describes two
        different motors: a joint's new armature goes to its motor's rotor
        (``J_m = (armature - J_joint) / r^2``; the joint-side part is kept
        while it fits), its new damping to the motor's viscous friction
        ``B_m`` (the joint-side viscous friction is kept while it fits), and
        below the back-emf damping the motor's ``K_b`` is lowered. The voltage
        map ``r K_m / R`` and the limits are unchanged.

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
        from ._spec import modified_origin

        model, changes = with_parameters(self, theta)
        new = self._replace(model=model, **changes)
        object.__setattr__(new, "_origin", modified_origin(self._origin, new))
        return new

