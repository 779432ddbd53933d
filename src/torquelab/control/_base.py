"""The Controller protocol and the conformance check users run on their own laws.

A controller is a constant object. Everything that changes during a run (an
integral, an adaptive estimate) lives in its state ``z``, which the simulator
integrates from ``z_dot``::

    u, z_dot = controller.controller(t, q, qd, ref, z)

A controller is built with its *own* model of the robot, so model mismatch is a
constructor argument.

A law declares what it needs from the run with class attributes:

``output``
    ``"torque"`` (default: u is joint torque [N m]) or ``"voltage"`` (u is
    motor voltage [V], turned into torque by the plant's actuators).
``reference_kind``
    ``"joint"`` (default: ``ref`` has ``.q, .qd, .qdd``) or ``"task"``
    (``ref`` has ``.pose, .velocity, .acceleration``). The simulator refuses a
    reference of another kind before the run starts.
``state_update``
    ``"continuous"`` (default: the second output is ``z_dot``, integrated by
    the simulator) or ``"discrete"`` (the second output is the next state
    ``z_next``, taken at the next sample: projections, discrete-time laws;
    sampled-data runs only).

The checks the simulator makes on every sample are the same functions that
:func:`check_controller` runs (like Gymnasium's passive checker): a law that
passes the checker does not fail them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _spec
from .._validation import check_int
from ..robot import check_robot
from ..trajectory import Reference

__all__ = ["Controller", "ControllerCheckError", "check_controller", "check_protocol", "output_problems", "sized"]

OUTPUTS = ("torque", "voltage")
REFERENCE_KINDS = ("joint", "task")
STATE_UPDATES = ("continuous", "discrete")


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
    output: str = "torque"
    reference_kind: str = "joint"
    state_update: str = "continuous"

    #: the unit of the state entries in plots (PID: "rad s"), or None
    state_units: str | None = None

    def initial_state(self) -> np.ndarray:
        """z at t = 0, shape (n_states,)."""
        return np.zeros(self.n_states)

    @classmethod
    def default_gains(cls, model, q0, *, bandwidth: float, damping_ratio: float) -> dict[str, Any] | None:
        """The constructor's gains for ``model`` at ``q0`` from a bandwidth, or None (this law has none).

        What an experiment gives a law named without gains
        (``torquelab.control._defaults`` derives the formulas).

        Parameters
        ----------
        model : Robot
            The law's model of the robot.
        q0 : array_like, shape (n,)
            The pose whose inertia sizes the gains.
        bandwidth : float
            Natural frequency omega [rad/s], > 0.
        damping_ratio : float
            zeta, > 0.

        Returns
        -------
        dict or None
        """
        return None

    def joint_loop(self, n: int) -> dict[str, Any] | None:
        """The per-joint PD-type loop this law closes (``kp, kd, ki, acceleration, model``), or None.

        ``torquelab.analysis.sampling_stability`` judges a sampled loop from it.

        Parameters
        ----------
        n : int
            Joints of the plant.

        Returns
        -------
        dict or None
        """
        return None

    def lyapunov(self, result: Any, plant: Any) -> tuple[Any, str] | None:
        """The theory's Lyapunov function along a run of this law, ``(LyapunovTrace, units)``, or None.

        Parameters
        ----------
        result : Result
            A run of this law.
        plant : Robot
            The plant it ran on.

        Returns
        -------
        tuple or None
            None where the law has none, or the run is not one it applies to.
        """
        return None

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
            Time derivative of the controller state (the next state when
            ``state_update == "discrete"``).
        """
        raise NotImplementedError

    def sized(self, n: int) -> "Controller":
        """This law for a robot of ``n`` joints.

        The simulator and :func:`check_controller` call it before the run, so
        a law built without a size (scalar gains) can fix its state's length.
        The default returns the law itself.

        Parameters
        ----------
        n : int
            Number of joints of the plant.

        Returns
        -------
        Controller
        """
        return self

    def spec(self) -> dict[str, Any] | None:
        """A JSON description that rebuilds this law, or None when none can.

        ``{"class": name, "parameters": {...}}`` from the constructor's
        arguments, read back from the attributes of the same names. Only
        torquelab's own laws (:func:`torquelab.control.available`) are
        rebuilt from a description; a user's law gives None.

        Returns
        -------
        dict or None
        """
        from . import available

        return _spec.describe_or_none(self, available())

    @staticmethod
    def from_spec(spec: Any) -> "Controller":
        """Build the law a :meth:`spec` describes (torquelab's own laws only; nothing is executed).

        Parameters
        ----------
        spec : mapping
            As returned by :meth:`spec`.

        Returns
        -------
        Controller
        """
        from . import available

        return _spec.build(spec, available(), "controller")


def sized(controller: Any, n: int) -> Any:
    """``controller.sized(n)`` where the law has that method, else the law itself.

    Parameters
    ----------
    controller : object
        A law (a user's law need not have ``sized``).
    n : int
        Number of joints of the plant.

    Returns
    -------
    object
        The law to run.
    """
    method = getattr(controller, "sized", None)
    return method(n) if callable(method) else controller


def check_protocol(controller: Any, where: str = "controller") -> tuple[int, str, str, str]:
    """Check the attributes of the Controller protocol; return ``(n_states, output, reference_kind, state_update)``.

    The one protocol check of torquelab (the simulator, :class:`VoltageDrive`
    and :func:`check_controller` use it).

    Parameters
    ----------
    controller : object
        The law.
    where : str
        Its name in messages.

    Returns
    -------
    tuple of (int, str, str, str)

    Raises
    ------
    ValueError
        Naming the attribute that is missing or wrong.
    """
    for attr in ("n_states", "initial_state", "controller"):
        if not hasattr(controller, attr):
            raise ValueError(
                f"{where}: expected an object with n_states, initial_state() and "
                f"controller(t, q, qd, ref, z); {type(controller).__name__} has no {attr!r}"
            )
    if not callable(controller.controller) or not callable(controller.initial_state):
        raise ValueError(f"{where}: controller and initial_state must be methods")
    n_states = check_int(controller.n_states, f"{where}.n_states", minimum=0)
    chosen = []
    for attr, options in (("output", OUTPUTS), ("reference_kind", REFERENCE_KINDS), ("state_update", STATE_UPDATES)):
        value = getattr(controller, attr, options[0])
        if not isinstance(value, str) or value not in options:
            raise ValueError(f"{where}.{attr}: expected one of {list(options)}, got {value!r}")
        chosen.append(value)
    return (n_states, *chosen)


def output_problems(out: Any, n: int, n_states: int) -> list[str]:
    """What is wrong with one output of ``controller(...)`` (empty when nothing is).

    Shared by the simulator's per-sample check and :func:`check_controller`.

    Parameters
    ----------
    out : object
        What the law returned.
    n, n_states : int
        Expected lengths of u and of the state output.

    Returns
    -------
    list of str
    """
    if not isinstance(out, (tuple, list)):
        return [f"expected a tuple (u, z_dot), got {type(out).__name__}"]
    if len(out) != 2:
        return [f"expected a tuple (u, z_dot), got a {type(out).__name__} of length {len(out)}"]
    problems = []
    for label, value, size in (("u", out[0], n), ("z_dot", out[1], n_states)):
        try:
            arr = np.asarray(value)
        except Exception:  # noqa: BLE001 - e.g. ragged nested lists
            problems.append(f"{label} is not an array of numbers ({type(value).__name__})")
            continue
        if arr.dtype.kind not in "fiu" and arr.size:
            problems.append(f"{label} has dtype {arr.dtype}, expected real numbers (float or int)")
            continue
        if arr.shape != (size,):
            problems.append(f"{label} has shape {arr.shape}, expected ({size},)")
            continue
        if not np.all(np.isfinite(arr)):
            problems.append(f"{label} is not finite: {arr.tolist()}")
    return problems


class ControllerCheckError(ValueError):
    """A controller broke the protocol; the message lists every problem found."""


#: The most trials :func:`check_controller` runs: each calls the law twice, a Python law takes ~10-100 us
#: a call, so 10,000 trials are at most a few seconds; a conformance check gains nothing from more.
MAX_TRIALS = 10_000


def check_controller(controller: Any, robot: Any, *, n_trials: int = 5, seed: int = 0) -> None:
    """Check that ``controller`` follows the Controller protocol on ``robot``.

    Checks the protocol's attributes (:func:`check_protocol`), then at
    ``n_trials`` random states and references that ``controller(t, q, qd, ref, z)``
    returns ``(u, z_dot)`` with shapes ``(n,)`` and ``(n_states,)`` and finite
    float values (:func:`output_problems`, the same check the simulator makes
    on every sample); that a second call with the same arguments gives the
    same result (no hidden state); and that the arguments are not mutated.

    Parameters
    ----------
    controller : object
        Your controller.
    robot : Robot or FlexibleRobot
        The plant it is meant for (sets n and the range of random states). A
        law that declares ``measures = "state"`` is checked on a FlexibleRobot,
        with q and qd of 2n entries (links, then motors).
    n_trials : int
        Number of random trials, 1 <= n_trials <= ``MAX_TRIALS`` (10,000).
    seed : int
        For ``numpy.random.default_rng``, >= 0.

    Raises
    ------
    ControllerCheckError
        Listing every problem found. Returns None when the controller conforms.
    """
    from ..robot import FlexibleRobot

    if not isinstance(robot, FlexibleRobot):
        robot = check_robot(robot)
    n = robot.n
    n_trials = check_int(n_trials, "n_trials", minimum=1, maximum=MAX_TRIALS)
    seed = check_int(seed, "seed", minimum=0)
    controller = sized(controller, n)
    try:
        n_states, _, kind, _ = check_protocol(controller)
    except ValueError as exc:
        raise ControllerCheckError(str(exc)) from None
    problems: list[str] = []
    n_ctrl = getattr(controller, "n", None)
    if n_ctrl is not None and n_ctrl != n:
        problems.append(f"n: controller is built for {n_ctrl} joints, robot {robot.name!r} has {n}")
    if kind != "joint":
        problems.append(f"reference_kind: check_controller tries joint references; this law takes {kind!r} ones")
    measures = getattr(controller, "measures", "output")
    if measures not in ("output", "state"):
        problems.append(f"measures: expected 'output' or 'state', got {measures!r:.40}")
    elif measures == "state" and not isinstance(robot, FlexibleRobot):
        problems.append("measures: the law measures a flexible-joint arm's full state; check it on a "
                        "FlexibleRobot (robot.with_elasticity(...))")
    m = 2 * n if measures == "state" else n  # a full-state law is given q = [q1; q2], qd = [q1d; q2d]
    z0 = np.asarray(controller.initial_state())
    if z0.shape != (n_states,):
        problems.append(f"initial_state(): expected shape ({n_states},), got {z0.shape}")
    if problems:
        raise ControllerCheckError("; ".join(problems))

    law = controller.controller
    rng = np.random.default_rng(seed)
    for trial in range(n_trials):
        t = float(rng.uniform(0.0, 10.0))
        args = [rng.uniform(-1.0, 1.0, m) for _ in range(2)] + [rng.uniform(-1.0, 1.0, n) for _ in range(3)]
        q, qd = args[0], args[1]
        ref = Reference(args[2], args[3], args[4])
        z = rng.uniform(-1.0, 1.0, n_states)
        copies = [a.copy() for a in (q, qd, ref.q, ref.qd, ref.qdd, z)]
        try:
            out = law(t, q, qd, ref, z)
        except Exception as exc:  # report, don't hide: the user's law raised
            raise ControllerCheckError(f"trial {trial}: controller(...) raised {type(exc).__name__}: {exc}") from exc
        found = output_problems(out, n, n_states)
        problems += [f"trial {trial}: {p}" for p in found]
        for label, before, after in zip(("q", "qd", "ref.q", "ref.qd", "ref.qdd", "z"), copies, (q, qd, ref.q, ref.qd, ref.qdd, z)):
            if not np.array_equal(before, after):
                problems.append(f"trial {trial}: controller mutated its argument {label}")
        if not found:  # a NaN output is its own problem, not a "hidden state" difference
            again = law(t, *(c.copy() for c in copies[:2]), Reference(*(c.copy() for c in copies[2:5])), copies[5].copy())
            if output_problems(again, n, n_states) or not (
                np.array_equal(np.asarray(again[0]), np.asarray(out[0]))
                and np.array_equal(np.asarray(again[1]), np.asarray(out[1]))
            ):
                problems.append(f"trial {trial}: same arguments gave a different result (hidden state?)")
        if problems:
            break
    if problems:
        raise ControllerCheckError("; ".join(problems))
