"""Flexible joints: Spong's reduced model of an arm whose gears are springs.

Each joint k has a link coordinate ``q1_k`` and a motor coordinate ``q2_k``
(the rotor angle divided by the gear ratio, so both are link-side angles),
coupled by a torsional spring of stiffness ``K_k`` and damping ``D_k``::

    M(q1) q1dd + C(q1, q1d) q1d + B_l q1d + f_c(q1d) + g(q1) + tau_s = 0
    J q2dd + B_m q2d - tau_s = u,       tau_s = K (q1 - q2) + D (q1d - q2d)

``M, C, B_l, f_c, g`` are the link side's rigid-body terms (the robot's,
without the rotors), ``J = diag(r^2 J_m)`` the reflected rotor inertias and
``B_m`` the reflected motor damping (the actuators' ``r^2 (B_m + K_b K_m / R)``).
The reduced model (Spong 1987) neglects the rotors' gyroscopic coupling to
the links, so ``J`` sits on the motor side only. The state is
``x = [q1; q2; q1d; q2d]``, shape (4n,). As K grows without bound, q2 -> q1
and the model becomes the rigid robot ``M + J``, ``B_l + B_m``
(:meth:`FlexibleRobot.rigid_limit`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import check_finite_scalar, check_vector, strict_kwargs

__all__ = ["FlexibleRobot", "MEASURED"]

#: Where a rigid-model law's encoder sits: on the link (``q1``) or on the motor (``q2``).
MEASURED = ("link", "motor")


def _per_joint(value: Any, name: str, n: int, *, allow_zero: bool) -> np.ndarray:
    """A scalar (broadcast) or (n,) vector of finite entries > 0 (>= 0 with allow_zero), named in errors."""
    if np.ndim(value) == 0 and not isinstance(value, (str, bytes)):
        value = [value] * n
    arr = check_vector(value, name, n, finite=False)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite entries (a rigid joint is the Robot itself, without "
                         f"with_elasticity), got {arr.tolist()}")
    bad = arr < 0 if allow_zero else arr <= 0
    if np.any(bad):
        rel = ">= 0" if allow_zero else "> 0"
        extra = " (a stiffness of 0 leaves the link unactuated)" if name == "stiffness" else ""
        raise ValueError(f"{name}: expected every entry {rel}{extra}, got {arr.tolist()}")
    arr = np.array(arr, dtype=float)
    arr.setflags(write=False)
    return arr


class FlexibleRobot:
    """A robot with elastic joints (Spong's reduced model); build it with :meth:`Robot.with_elasticity`.

    Parameters
    ----------
    rigid : Robot
        The arm as a rigid robot. Its actuators' rotor inertia and damping move
        to the motor side; everything else (links, joint friction, joint
        armature, limits, the voltage map) stays where it is.
    stiffness : float or array_like, shape (n,)
        Joint stiffness K [N m/rad], finite and > 0.
    damping : float or array_like, shape (n,)
        Spring damping D [N m s/rad], >= 0. Default 0.
    motor_inertia : float or array_like, shape (n,), optional
        Reflected rotor inertia J [kg m^2], > 0. Default: the actuators'
        ``r^2 J_m`` (required for a robot without actuators).
    motor_damping : float or array_like, shape (n,), optional
        Reflected motor damping B_m [N m s/rad], >= 0. Default: the
        actuators' ``r^2 (B_m + K_b K_m / R)``, or 0 without actuators.
    measured : {"link", "motor"}
        Which coordinate a rigid-model law is given as its ``q, qd``: the link
        angle (an encoder after the gear) or the motor angle (an encoder on
        the motor shaft, the usual case). A law that declares
        ``measures = "state"`` is given the full state instead.

    Attributes
    ----------
    n : int
        Joints (links); the state has 4n entries.
    links : Robot
        The link side: the rigid robot without its rotors.
    stiffness, damping, motor_inertia, motor_damping : ndarray, shape (n,)
        K, D, J, B_m (read-only).
    """

    @strict_kwargs
    def __init__(self, rigid, stiffness: Any, *, damping: Any = 0.0, motor_inertia: Any = None,
                 motor_damping: Any = None, measured: str = "link") -> None:
        from ._robot import Robot, check_robot

        rigid = check_robot(rigid, "rigid")
        n = rigid.n
        K = _per_joint(stiffness, "stiffness", n, allow_zero=False)
        D = _per_joint(damping, "damping", n, allow_zero=True)
        if motor_inertia is None:
            if rigid.actuators is None:
                raise ValueError(f"motor_inertia: robot {rigid.name!r} has no actuators, so the rotor inertia J "
                                 "[kg m^2] of each joint must be given (> 0)")
            motor_inertia = [a.reflected_inertia for a in rigid.actuators]
        J = _per_joint(motor_inertia, "motor_inertia", n, allow_zero=False)
        if motor_damping is None:
            motor_damping = 0.0 if rigid.actuators is None else [a.reflected_damping for a in rigid.actuators]
        Bm = _per_joint(motor_damping, "motor_damping", n, allow_zero=True)
        if measured not in MEASURED:
            raise ValueError(f"measured: expected one of {list(MEASURED)}, got {measured!r:.40}")
        # the link side: the rotors leave M and B (they sit on the motor side now)
        links = rigid._replace(actuators=None, effort_limits=np.full(n, np.inf))
        set_ = object.__setattr__
        set_(self, "rigid", rigid)
        set_(self, "links", links)
        set_(self, "n", n)
        set_(self, "stiffness", K)
        set_(self, "damping", D)
        set_(self, "motor_inertia", J)
        set_(self, "motor_damping", Bm)
        set_(self, "measured", measured)
        assert isinstance(links, Robot)

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError(f"FlexibleRobot is immutable: cannot set {key!r} (build a new one instead)")

    def __reduce__(self):
        return (_rebuild, (self.rigid, self.stiffness, self.damping, self.motor_inertia, self.motor_damping,
                           self.measured))

    def __repr__(self) -> str:
        return (f"FlexibleRobot({self.rigid.name!r}, n={self.n}, stiffness={self.stiffness.tolist()}, "
                f"measured={self.measured!r})")

    # what the simulator and the log read off a plant: the rigid robot's (the motors drive the motor side)
    @property
    def name(self) -> str:
        """The robot's label (the rigid robot's)."""
        return self.rigid.name

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names, n of them."""
        return self.rigid.joint_names

    @property
    def torque_limits(self) -> np.ndarray:
        """Bound on the motor torque |u| [N m], shape (n,): the rigid robot's (inf where none)."""
        return self.rigid.torque_limits

    @property
    def torque_limit_kinds(self) -> tuple[str, ...]:
        """Which limit binds per joint (the rigid robot's)."""
        return self.rigid.torque_limit_kinds

    @property
    def velocity_limits(self) -> np.ndarray:
        """Link speed limits [rad/s], shape (n,) (the rigid robot's)."""
        return self.rigid.velocity_limits

    @property
    def voltage_gain(self) -> np.ndarray | None:
        """``r K_m / R`` of the actuators, shape (n,), or None: the voltage map of the motor side."""
        return self.rigid.voltage_gain

    @property
    def actuators(self):
        """The rigid robot's actuators (or None)."""
        return self.rigid.actuators

    def kernel(self):
        """The link side's :class:`~torquelab.robot.Kernel` (M, C, g of the links, without rotors).

        Returns
        -------
        Kernel
        """
        return self.links.kernel()

    def with_measured(self, measured: str) -> "FlexibleRobot":
        """This arm with the rigid-model laws' encoder on the other side.

        Parameters
        ----------
        measured : {"link", "motor"}

        Returns
        -------
        FlexibleRobot
        """
        return FlexibleRobot(self.rigid, self.stiffness, damping=self.damping, motor_inertia=self.motor_inertia,
                             motor_damping=self.motor_damping, measured=measured)

    def rigid_limit(self):
        """The rigid robot this arm becomes as the stiffness grows without bound.

        The links with the rotor inertia J on M's diagonal and B_m added to
        the joint viscous friction (q2 = q1): the rigid robot itself when J
        and B_m came from its actuators.

        Returns
        -------
        Robot
        """
        from . import _spec

        new = self.links._replace(joint_armature=self.links.joint_armature + self.motor_inertia,
                                  joint_viscous=self.links.joint_viscous + self.motor_damping)
        object.__setattr__(new, "_origin", _spec.modified_origin(self.rigid.spec(), new))
        return new

    # ------------------------------------------------------------------ dynamics
    def _x(self, x: Any) -> np.ndarray:
        return check_vector(x, "x", 4 * self.n)

    def spring_torque(self, x) -> np.ndarray:
        """tau_s = K (q1 - q2) + D (q1d - q2d), shape (n,) [N m]: what the spring pulls the links back with.

        Parameters
        ----------
        x : array_like, shape (4n,)
            State [q1; q2; q1d; q2d].

        Returns
        -------
        ndarray, shape (n,)
        """
        x = self._x(x)
        return self._spring(x)

    def _spring(self, x: np.ndarray) -> np.ndarray:
        n = self.n
        return self.stiffness * (x[:n] - x[n:2 * n]) + self.damping * (x[2 * n:3 * n] - x[3 * n:])

    @strict_kwargs
    def state_derivative(self, t: float, x, u) -> np.ndarray:
        """xdot = [q1d; q2d; q1dd; q2dd] of the reduced model for x = [q1; q2; q1d; q2d].

        Parameters
        ----------
        t : float
            Time [s] (the model is time-invariant; kept for ``solve_ivp``).
        x : array_like, shape (4n,)
            State.
        u : array_like, shape (n,)
            Motor torques (link side) [N m].

        Returns
        -------
        ndarray, shape (4n,)
        """
        check_finite_scalar(t, "t")
        x = self._x(x)
        u = check_vector(u, "u", self.n)
        return self.derivative(x, u, self.links.kernel().forward)

    def derivative(self, x: np.ndarray, u: np.ndarray, forward) -> np.ndarray:
        """The unchecked derivative of :meth:`state_derivative`, with the link side's ``Kernel.forward``.

        Parameters
        ----------
        x : ndarray, shape (4n,)
            State (trusted).
        u : ndarray, shape (n,)
            Motor torques [N m] (trusted).
        forward : callable
            ``forward(q, qd, tau) -> qdd`` of :attr:`links` (``links.kernel().forward``).

        Returns
        -------
        ndarray, shape (4n,)
        """
        n = self.n
        tau_s = self._spring(x)
        q1dd = forward(x[:n], x[2 * n:3 * n], -tau_s)
        q2dd = (u + tau_s - self.motor_damping * x[3 * n:]) / self.motor_inertia
        return np.concatenate([x[2 * n:], q1dd, q2dd])

    @strict_kwargs
    def energy(self, x) -> float:
        """Total energy [J]: links' kinetic and gravitational, rotors' kinetic, springs' elastic.

        ``1/2 q1d' M q1d + P(q1) + 1/2 q2d' J q2d + 1/2 (q1 - q2)' K (q1 - q2)``;
        constant along a run with no input, damping or friction.

        Parameters
        ----------
        x : array_like, shape (4n,)
            State [q1; q2; q1d; q2d].

        Returns
        -------
        float
        """
        x = self._x(x)
        n = self.n
        q1, q2, v1, v2 = x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:]
        d = q1 - q2
        return (self.links.kinetic_energy(q1, v1) + self.links.potential_energy(q1)
                + 0.5 * float(v2 @ (self.motor_inertia * v2)) + 0.5 * float(d @ (self.stiffness * d)))

    @strict_kwargs
    def resting_motor_position(self, q) -> np.ndarray:
        """q2 = q1 + K^-1 g(q1), shape (n,): the motor angle whose spring holds the links at rest at q1.

        Parameters
        ----------
        q : array_like, shape (n,)
            Link positions [rad].

        Returns
        -------
        ndarray, shape (n,)
        """
        q = check_vector(q, "q", self.n)
        return q + self.links.gravity_torque(q) / self.stiffness

    # ------------------------------------------------------------------ description
    def spec(self) -> dict[str, Any] | None:
        """The rigid robot's :meth:`Robot.spec` with an ``"elasticity"`` entry (None if the robot has none).

        Returns
        -------
        dict or None
        """
        base = self.rigid.spec()
        if base is None:
            return None
        base["elasticity"] = {"stiffness": self.stiffness.tolist(), "damping": self.damping.tolist(),
                              "motor_inertia": self.motor_inertia.tolist(),
                              "motor_damping": self.motor_damping.tolist(), "measured": self.measured}
        return base


def _rebuild(rigid, stiffness, damping, motor_inertia, motor_damping, measured) -> FlexibleRobot:
    return FlexibleRobot(rigid, stiffness, damping=damping, motor_inertia=motor_inertia,
                         motor_damping=motor_damping, measured=measured)
