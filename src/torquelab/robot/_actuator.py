"""One joint's motor and gear: the lecture's electromechanical model.

Derivation (armature inductance neglected, theta_m = r q):

    motor current   i   = (V - K_b thetadot_m) / R
    motor shaft     J_m thetaddot_m + B_m thetadot_m = K_m i - tau / r

where tau is the torque the gear delivers to the link; a gear of ratio r
turns a link torque tau into tau / r on the motor side. (The lecture writes
``- tau_k r_k``; with theta_m = r q that is a slip: energy balance
tau qdot = (tau / r) thetadot_m requires tau / r.) Solving for tau with
thetadot_m = r qdot:

    tau = r K_m / R V - r^2 J_m qddot - r^2 (B_m + K_b K_m / R) qdot

and substituting into D(q) qddot + C qdot + g = tau gives the lecture's
stated result, which is right:

    (D + r^2 J_m) qddot + C qdot + r^2 (B_m + K_b K_m / R) qdot + g = r K_m / R V.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import check_finite_scalar, strict_kwargs

__all__ = ["Actuator"]


@dataclass(frozen=True)
class Actuator:
    """A DC motor with a gear, driving one joint (theta_m = r q).

    Parameters
    ----------
    J_m : float
        Rotor inertia [kg m^2], motor side. >= 0.
    B_m : float
        Motor viscous friction [N m s/rad], motor side. >= 0.
    K_m : float
        Torque constant [N m/A]. > 0.
    K_b : float
        Back-emf constant [V s/rad]. >= 0 (equal to K_m in SI for a DC motor).
    R : float
        Armature resistance [ohm]. > 0.
    r : float
        Gear ratio theta_m / q (may be negative, never 0).
    V_max : float or None
        Voltage limit [V]: the amplifier saturates at +-V_max. None for none.
    i_max : float or None
        Current limit [A], or None. Enforced as the stall-torque bound
        |u| <= |r| K_m i_max (exact at rest; in motion the back-emf term sits
        in B, so this is an approximation of a current-limited amplifier).
    tau_max : float or None
        Joint torque limit [N m], or None.
    """

    J_m: float
    B_m: float
    K_m: float
    K_b: float
    R: float
    r: float
    V_max: float | None = None
    i_max: float | None = None
    tau_max: float | None = None

    def __post_init__(self) -> None:
        for name in ("J_m", "B_m", "K_b"):
            object.__setattr__(self, name, check_finite_scalar(getattr(self, name), name, nonnegative=True))
        for name in ("K_m", "R"):
            object.__setattr__(self, name, check_finite_scalar(getattr(self, name), name, positive=True))
        r = check_finite_scalar(self.r, "r")
        if r == 0:
            raise ValueError("r: expected a nonzero gear ratio (theta_m = r q), got 0")
        object.__setattr__(self, "r", r)
        for name in ("V_max", "i_max", "tau_max"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, check_finite_scalar(value, name, positive=True))

    @property
    def reflected_inertia(self) -> float:
        """r^2 J_m [kg m^2]: the rotor inertia seen at the joint."""
        return self.r**2 * self.J_m

    @property
    def reflected_damping(self) -> float:
        """r^2 (B_m + K_b K_m / R) [N m s/rad]: friction plus back-emf damping at the joint."""
        return self.r**2 * (self.B_m + self.K_b * self.K_m / self.R)

    @property
    def voltage_gain(self) -> float:
        """r K_m / R [N m/V]: joint torque u per volt."""
        return self.r * self.K_m / self.R

    def torque_limit(self) -> float:
        """The tightest bound on |u| [N m] implied by the voltage, current and torque limits.

        Returns ``inf`` when the actuator has no limit. The voltage bound is the
        stall bound |r K_m / R| V_max (back-emf only lowers it in motion; the
        simulator applies the voltage limit itself).
        """
        return self.binding_limit()[0]

    def binding_limit(self) -> tuple[float, str]:
        """The tightest bound on |u| [N m] and which limit it is.

        Returns
        -------
        bound : float
            As :meth:`torque_limit` (inf when there is none).
        kind : {"voltage", "current", "torque", "none"}
            The limit that sets it (the first of these on a tie).
        """
        bounds = [(np.inf, "none")]
        if self.V_max is not None:
            bounds.append((abs(self.voltage_gain) * self.V_max, "voltage"))
        if self.i_max is not None:
            bounds.append((abs(self.r) * self.K_m * self.i_max, "current"))
        if self.tau_max is not None:
            bounds.append((self.tau_max, "torque"))
        bound, kind = min(bounds, key=lambda b: b[0])
        return float(bound), kind


# an unknown field name is a ValueError naming it, as everywhere in torquelab
Actuator.__init__ = strict_kwargs(Actuator.__init__)  # type: ignore[method-assign]
