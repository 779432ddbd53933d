"""Sampled runs of a flexible-joint plant (:class:`torquelab.robot.FlexibleRobot`) on the general loop.

The control period is the one of every sampled run
(``_compiled_loop._sampled_loop``, run by Python as for the general loop):
the loop carries and logs the link side (q1, q1d) as its ``q, v``, and the
motor side (q2, q2d) rides in the plant step's own arrays
(:class:`MotorSide`), stepped by the same RK4 over the full state
``[q1; q2; q1d; q2d]`` and logged at each sample. A run in pieces is the run
in one: the pieces follow one another, so the motor side is where the last
one left it.

What the law is given as ``q, qd``: the plant's ``measured`` side (link or
motor), or the full state ``[q1; q2]``, ``[q1d; q2d]`` (2n each) for a law
that declares ``measures = "state"`` (a flexible-joint law such as
:class:`torquelab.control.FlexibleFeedbackLinearization`).

No compiled loop covers these plants yet: ``Result.path`` is ``"general"``. The
continuous-time mode (``simulate(..., control_period=None)``) carries the
motor side after the controller state in the solver's vector, and hands the
law what :func:`law_view` says.
"""

from __future__ import annotations

import functools
import types as pytypes

import numpy as np

from ._fast import GeneralRun
from ._loop import Setup

__all__ = ["MotorSide", "FlexibleRun", "flexible_loop", "law_measures", "law_view"]


def law_measures(controller) -> str:
    """What ``controller`` asks to be given: ``"output"`` (the plant's measured q, qd) or ``"state"``."""
    measures = getattr(controller, "measures", "output")
    if measures not in ("output", "state"):
        raise ValueError(f"controller.measures: expected 'output' or 'state', got {measures!r:.40}")
    return measures


def law_view(setup: Setup):
    """``seen(q1, q1d, motor) -> (q, qd)``: what the law of a flexible run is given, from the links' state and
    the motor side ``motor = [q2; q2d]`` (the measured side's, or the full state for ``measures = "state"``)."""
    n = setup.n
    side = "state" if law_measures(getattr(setup.controller, "watched_law", setup.controller)) == "state" \
        else setup.plant.measured

    def seen(q, v, motor):
        if side == "link":
            return q, v
        if side == "motor":
            return motor[:n], motor[n:]
        return np.concatenate([q, motor[:n]]), np.concatenate([v, motor[n:]])

    return seen


class MotorSide:
    """The motor coordinates of a flexible run: the state the loop does not carry, and their log.

    Parameters
    ----------
    plant : FlexibleRobot
        The plant.
    K : int
        Samples of the run.
    q2, qd2 : ndarray, shape (n,)
        Motor positions and velocities at t = 0.
    """

    def __init__(self, plant, K: int, q2: np.ndarray, qd2: np.ndarray) -> None:
        self.plant = plant
        self.forward = plant.links.kernel().forward
        self.q2, self.v2 = np.array(q2, dtype=float), np.array(qd2, dtype=float)
        self.q_log, self.qd_log = np.full((K, plant.n), np.nan), np.full((K, plant.n), np.nan)

    def record(self, k: int) -> None:
        """Log the motor side at sample k."""
        self.q_log[k] = self.q2
        self.qd_log[k] = self.v2

    def step(self, q: np.ndarray, v: np.ndarray, u: np.ndarray, h: float, substeps: int) -> None:
        """``substeps`` RK4 steps of size h of the full state with u held: q, v (the links) in place."""
        n = q.shape[0]
        x = np.concatenate([q, self.q2, v, self.v2])
        f, deriv = self.forward, self.plant.derivative
        h2, h6 = 0.5 * h, h / 6.0
        for _ in range(substeps):
            k1 = deriv(x, u, f)
            k2 = deriv(x + h2 * k1, u, f)
            k3 = deriv(x + h2 * k2, u, f)
            k4 = deriv(x + h * k3, u, f)
            x = x + h6 * (k1 + 2.0 * (k2 + k3) + k4)
        q[:], self.q2[:], v[:], self.v2[:] = x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:]


def _motor_step(motor, pws, q, v, u, h, substeps, rk):
    """The flexible loop's plant step (``rk4_hold``'s signature): the full state, the links in place."""
    motor.step(q, v, u, h, substeps)


def _no_kernel(_):
    return None


@functools.cache
def flexible_loop():
    """``_compiled_loop._sampled_loop`` run by Python with the flexible plant's step (its ``plant`` a MotorSide)."""
    from . import _compiled_loop

    space = dict(vars(_compiled_loop), rk4_hold=_motor_step, workspace=_no_kernel, make_kernel=_no_kernel)
    return pytypes.FunctionType(_compiled_loop._sampled_loop.__code__, space, "_sampled_loop")


class FlexibleRun(GeneralRun):
    """A sampled run of a flexible plant: the general loop with the full-state plant step."""

    def __init__(self, setup: Setup, motor: MotorSide, T: float, watcher=None) -> None:
        super().__init__(setup, watcher)
        self.motor = motor
        self.T = T

    def _loop(self, period, common: tuple, rest: tuple):
        controller = self.setup.controller
        if self.watcher is not None:
            controller = self.watcher.watched_law
        inner, ref_fn = period.python_step(controller)
        motor, T = self.motor, self.T
        measures = law_measures(controller)
        side = "state" if measures == "state" else self.setup.plant.measured

        def law(t, q, v, rows, z, p, K, u_out, z_buf) -> None:
            motor.record(int(round(t / T)))
            if side == "link":
                inner(t, q, v, rows, z, p, K, u_out, z_buf)
            elif side == "motor":
                inner(t, motor.q2, motor.v2, rows, z, p, K, u_out, z_buf)
            else:
                inner(t, np.concatenate([q, motor.q2]), np.concatenate([v, motor.v2]), rows, z, p, K, u_out, z_buf)

        discrete, *limits = common
        fixed = (None, None, discrete, ref_fn, None, motor, *limits)
        return flexible_loop(), law, fixed
