"""The inertial parameter vector and the regressor: Y(q, qd, qdd) theta = u.

theta stacks, for each link i = 1..n (Pinocchio's dynamic parameters, about
the joint frame origin, in the joint frame):

    m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz

then the rotor inertias (Pinocchio's armature: r_k^2 J_mk plus any joint-side
inertia, n), the total viscous damping B_kk (n) and the Coulomb friction
magnitudes F_ck (n): 13 n numbers in all, so that

    Y = [Y_rigid(q, qd, qdd) | diag(qdd) | diag(qd) | diag(sign qd)]

reproduces the full ``inverse_dynamics`` exactly. The four-argument form
``Y(q, qd, v, a)`` gives ``M a + C(q, qd) v + B v + F_c sign(qd) + g`` (see
``Kernel.reference_regressor``), what the passivity-based laws need.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

from .._validation import check_finite_scalar, check_int, check_vector, strict_kwargs
from ._uncertain import check_body, is_lumped

__all__ = ["RobotParameters", "parameter_names", "parameters", "with_parameters", "rigid_model"]

LINK_FIELDS = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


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
    # links whose own data already break the triangle inequality (lumped data, e.g. Corke's
    # Puma 560 links 1 and 3) keep that freedom: checked for positive semi-definiteness only
    lumped = {k for k in range(len(joint_names)) if is_lumped(model.inertias[k + 1])}
    model = pin.Model(model)
    for k in range(len(joint_names)):
        p = rigid[10 * k : 10 * k + 10]
        if p[0] < 0:
            raise ValueError(f"{label}[{10 * k}] ({names[10 * k]}): expected a mass >= 0, got {p[0]}")
        inertia = _inertia_from_parameters(p, f"{label}[{10 * k}:{10 * k + 10}]")
        check_body(p, f"{label}[{10 * k + 4}:{10 * k + 10}]", joint_names[k], triangle=k not in lumped)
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
    def regressor(self, q, qd, v, a=None) -> np.ndarray:
        """Y, shape (n, 13 n): the dynamics are linear in the parameters.

        Two forms:

        - ``regressor(q, qd, qdd)``: ``Y @ theta == inverse_dynamics(q, qd, qdd)``
          (the third argument is the acceleration);
        - ``regressor(q, qd, v, a)``:
          ``Y @ theta == M(q) a + C(q, qd) v + B v + F_c sign(qd) + g(q)``,
          the form the passivity-based laws use (C multiplies v, not qd).
          ``regressor(q, qd, qd, qdd)`` equals ``regressor(q, qd, qdd)``.

        Parameters
        ----------
        q, qd : array_like, shape (n,)
            Joint positions [rad] and velocities [rad/s].
        v : array_like, shape (n,)
            With ``a``: the velocity C(q, qd) and B multiply [rad/s]. Without
            ``a``: the joint accelerations qdd [rad/s^2].
        a : array_like, shape (n,), optional
            The acceleration M multiplies [rad/s^2].

        Returns
        -------
        ndarray, shape (n, 13 n)
            With ``Y @ robot.parameters`` the torque above [N m].
        """
        from ._robot import _finite_result

        q, qd = self._q(q), self._q(qd, "qd")
        if a is None:
            qdd = self._q(v, "qdd")
            with np.errstate(all="ignore"):
                out = self._k.regressor(q, qd, qdd)
            return _finite_result(out, "the regressor Y", qd=qd, qdd=qdd)
        v, a = self._q(v, "v"), self._q(a, "a")
        with np.errstate(all="ignore"):
            out = self._k.reference_regressor(q, qd, v, a)
        return _finite_result(out, "the regressor Y", qd=qd, v=v, a=a)

    @strict_kwargs
    def base_parameters(self, *, seed=0):
        """The base (identifiable) parameters: a minimal set of combinations of theta.

        ``Y @ theta == Y[:, b.independent] @ (b.P @ theta)`` for every motion,
        with ``Y[:, b.independent]`` of full column rank for a generic
        trajectory. Found from the regressor at random states (Gautier and
        Khalil's numerical method); the combinations depend on the
        kinematics only, so a robot and its ``with_parameters``,
        ``with_payload`` and ``perturbed`` copies share them.

        Parameters
        ----------
        seed : int
            For the random states, >= 0.

        Returns
        -------
        BaseParameters
            ``names``, ``independent``, ``P``; ``values(theta)`` and ``regressor(Y)``.
        """
        from ._base_parameters import base_parameters

        seed = check_int(seed, "seed", minimum=0)
        return base_parameters(self._k, self.n, self._lower, self._upper, self.parameter_names, seed)

    def _modified(self, model, changes=None) -> "Robot":
        from ._spec import modified_origin

        new = self._replace(model=model, **(changes or {}))
        object.__setattr__(new, "_origin", modified_origin(self._origin, new))
        return new

    @strict_kwargs
    def with_payload(self, mass, *, com=(0.0, 0.0, 0.0), inertia=None, frame=None) -> "Robot":
        """This robot carrying a rigid object fixed to a frame (default: the tool frame).

        The object's spatial inertia, given in ``frame``, is moved into the
        frame's parent joint through the frame's placement and added to that
        link: ``m`` to the mass, the first moment and the inertia about the
        joint origin by the parallel-axis theorem. Kinematics, actuators and
        friction are unchanged.

        Parameters
        ----------
        mass : float
            Mass [kg], >= 0.
        com : array_like, shape (3,)
            Its centre of mass in ``frame`` [m]. Default the frame's origin.
        inertia : array_like, shape (3, 3) or (3,), optional
            Its inertia about its centre of mass, in ``frame``'s axes
            [kg m^2] (a vector: principal moments along those axes);
            positive semi-definite and satisfying the triangle inequality.
            Default 0 (a point mass).
        frame : str, optional
            One of :attr:`frame_names` on a moving link; default :attr:`tool_frame`.

        Returns
        -------
        Robot
            Its :meth:`spec` rebuilds it.
        """
        from ._uncertain import payload_model

        return self._modified(payload_model(self, mass, com, inertia, frame))

    @strict_kwargs
    def perturbed(self, relative=0.2, *, seed, which="inertial") -> "Robot":
        """A copy with random, physically consistent parameter errors (a wrong model).

        Each link's mass, each coordinate of its centre of mass, and each of
        the second moments of its mass distribution about the centre of mass
        along the principal axes (``s_i = (I_j + I_k - I_i) / 2``) is
        multiplied by its own ``1 + U(-relative, relative)``; the principal
        axes are kept. So masses stay positive and the principal moments
        ``I_i = s_j + s_k`` satisfy the triangle inequality; a moment's
        relative error is at most ``relative``. With ``which="all"`` the
        armature, damping and Coulomb friction are scaled the same way (the
        actuators follow, as in :meth:`with_parameters`).

        Parameters
        ----------
        relative : float
            The largest relative error, in [0, 1).
        seed : int
            For ``numpy.random.default_rng``, >= 0: same seed, same model.
        which : {"inertial", "all"}
            The rigid-body parameters only, or friction and armature too.

        Returns
        -------
        Robot
            Its :meth:`spec` rebuilds it.
        """
        from ._uncertain import perturbed_parameters

        relative = check_finite_scalar(relative, "relative", nonnegative=True)
        if relative >= 1.0:
            raise ValueError(f"relative: expected a relative error in [0, 1) (masses stay positive), got {relative!r}")
        seed = check_int(seed, "seed", minimum=0)
        if not isinstance(which, str) or which not in ("inertial", "all"):
            raise ValueError(f"which: expected 'inertial' or 'all', got {which!r}")
        return self.with_parameters(perturbed_parameters(self, relative, seed, which))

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
            mass positive semi-definite with principal moments that satisfy
            the triangle inequality (``I_3 <= I_1 + I_2``): a ``ValueError``
            names the entries and the link otherwise.

        Returns
        -------
        Robot
        """
        theta = check_vector(theta, "theta", 13 * self.n)
        model, changes = with_parameters(self, theta)
        return self._modified(model, changes)
