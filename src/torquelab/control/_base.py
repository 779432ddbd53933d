"""The Controller protocol and the conformance check users run on their own laws.

A controller is a constant object. Everything that changes during a run (an
integral, an adaptive estimate) lives in its state ``z``, which the simulator
integrates from ``z_dot``::

    u, z_dot = controller.controller(t, q, qd, ref, z)

A controller is built with its *own* model of the robot, so model mismatch is a
constructor argument.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..trajectory import Reference

__all__ = ["Controller", "ControllerCheckError", "check_controller"]


class Controller:
    """Base class of control laws (subclassing it is optional: the protocol is what counts).

    Attributes
    ----------
    n_states : int
        Length of the controller state z (0 for a static law).
    n : int or None
        Number of joints the law is built for, or None when it adapts to any
        robot (e.g. PD with scalar gains). The simulator refuses a mismatch
        before the run starts.
    """

    n_states: int = 0
    n: int | None = None

    def initial_state(self) -> np.ndarray:
        """z at t = 0, shape (n_states,)."""
        return np.zeros(self.n_states)

    def controller(
        self, t: float, q: np.ndarray, qd: np.ndarray, ref: Reference, z: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Evaluate the law.

        Parameters
        ----------
        t : float
            Time [s].
        q, qd : ndarray, shape (n,)
            Measured joint positions and velocities.
        ref : Reference
            Desired ``q, qd, qdd`` at t.
        z : ndarray, shape (n_states,)
            Controller state.

        Returns
        -------
        u : ndarray, shape (n,)
            Joint torques [N m] (or whatever input the plant takes).
        z_dot : ndarray, shape (n_states,)
            Time derivative of the controller state.
        """
        raise NotImplementedError


class ControllerCheckError(ValueError):
    """A controller broke the protocol; the message lists every problem found."""


def check_controller(controller: Any, robot: Any, *, n_trials: int = 5, seed: int = 0) -> None:
    """Check that ``controller`` follows the Controller protocol on ``robot``.

    Checks, at ``n_trials`` random states and references: the attributes
    ``n_states`` and ``initial_state()`` and their shapes; that
    ``controller(t, q, qd, ref, z)`` returns ``(u, z_dot)`` with shapes
    ``(n,)`` and ``(n_states,)`` and finite float values; that a second call
    with the same arguments gives the same result (no hidden state); and that
    the arguments are not mutated.

    Parameters
    ----------
    controller : object
        Your controller.
    robot : Robot
        The plant it is meant for (sets n and the range of random states).
    n_trials : int
    seed : int
        For ``numpy.random.default_rng``.

    Raises
    ------
    ControllerCheckError
        Listing every problem found. Returns None when the controller conforms.
    """
    problems: list[str] = []
    n = getattr(robot, "n", None)
    if not isinstance(n, int) or not hasattr(robot, "name"):
        raise ValueError(f"robot: expected a torquelab Robot, got {type(robot).__name__}")
    for label, value in (("n_trials", n_trials), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < (1 if label == "n_trials" else 0):
            raise ValueError(f"{label}: expected an int >= {1 if label == 'n_trials' else 0}, got {value!r}")
    n_states = getattr(controller, "n_states", None)
    if not isinstance(n_states, (int, np.integer)) or isinstance(n_states, bool) or n_states < 0:
        raise ControllerCheckError(f"n_states: expected a non-negative int attribute, got {n_states!r}")
    n_ctrl = getattr(controller, "n", None)
    if n_ctrl is not None and n_ctrl != n:
        problems.append(f"n: controller is built for {n_ctrl} joints, robot {robot.name!r} has {n}")
    init = getattr(controller, "initial_state", None)
    if not callable(init):
        raise ControllerCheckError("initial_state: expected a method initial_state() -> array of shape (n_states,)")
    z0 = np.asarray(init())
    if z0.shape != (n_states,):
        problems.append(f"initial_state(): expected shape ({n_states},), got {z0.shape}")
    law = getattr(controller, "controller", None)
    if not callable(law):
        raise ControllerCheckError("controller: expected a method controller(t, q, qd, ref, z) -> (u, z_dot)")
    if problems:
        raise ControllerCheckError("; ".join(problems))

    rng = np.random.default_rng(seed)
    for trial in range(n_trials):
        t = float(rng.uniform(0.0, 10.0))
        args = [rng.uniform(-1.0, 1.0, n) for _ in range(5)]
        q, qd = args[0], args[1]
        ref = Reference(args[2], args[3], args[4])
        z = rng.uniform(-1.0, 1.0, n_states)
        copies = [a.copy() for a in (q, qd, ref.q, ref.qd, ref.qdd, z)]
        try:
            out = law(t, q, qd, ref, z)
        except Exception as exc:  # report, don't hide: the user's law raised
            raise ControllerCheckError(f"trial {trial}: controller(...) raised {type(exc).__name__}: {exc}") from exc
        if not (isinstance(out, tuple) and len(out) == 2):
            raise ControllerCheckError(f"trial {trial}: expected a tuple (u, z_dot), got {type(out).__name__}")
        u, z_dot = (np.asarray(x) for x in out)
        if u.shape != (n,):
            problems.append(f"trial {trial}: u has shape {u.shape}, expected ({n},)")
        if z_dot.shape != (n_states,):
            problems.append(f"trial {trial}: z_dot has shape {z_dot.shape}, expected ({n_states},)")
        for label, arr in (("u", u), ("z_dot", z_dot)):
            if not np.issubdtype(arr.dtype, np.floating) and arr.size:
                problems.append(f"trial {trial}: {label} has dtype {arr.dtype}, expected float")
            elif arr.size and not np.all(np.isfinite(arr)):
                problems.append(f"trial {trial}: {label} is not finite: {arr.tolist()}")
        for label, before, after in zip(("q", "qd", "ref.q", "ref.qd", "ref.qdd", "z"), copies, (q, qd, ref.q, ref.qd, ref.qdd, z)):
            if not np.array_equal(before, after):
                problems.append(f"trial {trial}: controller mutated its argument {label}")
        again = law(t, *(c.copy() for c in copies[:2]), Reference(*(c.copy() for c in copies[2:5])), copies[5].copy())
        if not (np.array_equal(np.asarray(again[0]), u) and np.array_equal(np.asarray(again[1]), z_dot)):
            problems.append(f"trial {trial}: same arguments gave a different result (hidden state?)")
        if problems:
            break
    if problems:
        raise ControllerCheckError("; ".join(problems))
