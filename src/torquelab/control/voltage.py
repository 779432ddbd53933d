"""Voltage-level control: any torque law driving the motors through their amplifiers.

With the actuator model of :class:`torquelab.Actuator` (inductance neglected,
back-emf folded into the damping B) the joint torque is linear in the motor
voltage, ``u_k = r_k K_mk / R_k V_k``. A drive therefore commands

    V_k = R_k / (r_k K_mk) u_k

for the torque ``u`` a torque law wants, computed with the drive's *own*
actuator data (which may differ from the plant's). The amplifier saturates at
``+-V_max``: the simulator applies the plant's real limits, so the
:class:`~torquelab.Result` of a run reports both the voltages commanded
(``V_commanded``) and applied (``V``), and the torques they give
(``u_commanded``, ``u``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._jit import jit
from .._validation import strict_kwargs
from ..robot import Actuator
from ._base import check_protocol, sized
from ._base import Controller as CompiledLawSpec
from .combinators import Around

__all__ = ["VoltageDrive", "voltage_step"]


@jit
def voltage_step(t, q, qd, ref, z, p, K, u, z_out):
    """V = u / (r K_m / R) of the inner torque law's u; p = (inner step, inner parameters, 1 / gain)."""
    inner, ip, inv_gain = p
    inner(t, q, qd, ref, z, ip, K, u, z_out)
    for j in range(u.shape[0]):
        u[j] = inv_gain[j] * u[j]


class VoltageDrive(Around):
    """Turn a torque law into motor voltages: ``V = u / (r K_m / R)``, per joint.

    The controller's output is a voltage (``output == "voltage"``): the
    simulator turns it into joint torque with the *plant's* actuators,
    ``u = r K_m / R clip(V, -V_max, V_max)``, then applies the plant's other
    limits (current, torque).

    Parameters
    ----------
    torque_controller : Controller
        Any torque law (PD, PID, computed torque, your own). Its state is
        the drive's state.
    actuators : sequence of Actuator, length n
        The drive's model of the motors and gears (``plant.actuators`` for an
        exact one).

    Attributes
    ----------
    output : str
        ``"voltage"``.
    gain : ndarray, shape (n,)
        ``r K_m / R`` per joint [N m/V].
    V_max : ndarray, shape (n,)
        The actuators' voltage limits [V] (inf where an actuator has none).
    """

    output = "voltage"
    step = voltage_step

    @strict_kwargs
    def __init__(self, torque_controller, actuators: Sequence[Actuator]) -> None:
        if isinstance(actuators, Sequence) and not isinstance(actuators, (str, bytes)) and len(actuators):
            torque_controller = sized(torque_controller, len(actuators))  # one motor per joint fixes n
        n_states, output, kind, update = check_protocol(torque_controller, "torque_controller")
        if output != "torque":
            raise ValueError("torque_controller: expected a law that outputs joint torques, "
                             f"got one with output={output!r}")
        if isinstance(actuators, Actuator) or not isinstance(actuators, Sequence) or len(actuators) == 0:
            raise ValueError(f"actuators: expected a sequence of Actuator (one per joint), got {actuators!r}")
        for k, a in enumerate(actuators):
            if not isinstance(a, Actuator):
                raise ValueError(f"actuators[{k}]: expected an Actuator, got {type(a).__name__}")
        n = len(actuators)
        n_inner = getattr(torque_controller, "n", None)
        if n_inner is not None and n_inner != n:
            raise ValueError(f"actuators: expected {n_inner} (torque_controller.n), got {n}")
        super().__init__(torque_controller)
        self.output = "voltage"
        self.torque_controller = torque_controller
        self.actuators = tuple(actuators)
        self.n = n
        self.gain = np.array([a.voltage_gain for a in self.actuators])
        self.V_max = np.array([np.inf if a.V_max is None else a.V_max for a in self.actuators])
        self._inv_gain = 1.0 / self.gain
        for arr in (self.gain, self.V_max, self._inv_gain):
            arr.setflags(write=False)

    @property
    def torque_limits(self) -> np.ndarray:
        """|r K_m / R| V_max per joint [N m], shape (n,): the torque at the voltage limit.

        Hand it to a law with an output limit (``PID(..., u_max=drive.torque_limits)``)
        so its anti-windup knows where the drive saturates.
        """
        return np.abs(self.gain) * self.V_max

    def initial_state(self) -> np.ndarray:
        """The torque law's initial state, shape (n_states,)."""
        return np.asarray(self.torque_controller.initial_state(), dtype=float)

    @property
    def state_units(self):
        """The torque law's state units."""
        return getattr(self.torque_controller, "state_units", None)

    def lyapunov(self, result, plant):
        """The torque law's Lyapunov function (the drive maps its torques exactly)."""
        method = getattr(self.torque_controller, "lyapunov", None)
        return method(result, plant) if callable(method) else None

    def joint_loop(self, n: int) -> dict | None:
        """The torque law's joint loop (the drive maps its torques exactly)."""
        method = getattr(self.torque_controller, "joint_loop", None)
        return method(n) if callable(method) else None

    def own_parameters(self, n: int) -> tuple:
        """``(1 / gain,)``, shape (n,)."""
        return (self._inv_gain,)

    def python_controller(self, t, q, qd, ref, z):
        """The law around an inner law that runs as Python."""
        u, z_dot = self.torque_controller.controller(t, q, qd, ref, z)
        return self._inv_gain * u, z_dot

    def spec(self):
        """The drive's description (its torque law and actuators), as any law's."""
        return CompiledLawSpec.spec(self)

    def __repr__(self) -> str:
        return f"VoltageDrive({self.torque_controller!r}, V_max={self.V_max.tolist()})"
