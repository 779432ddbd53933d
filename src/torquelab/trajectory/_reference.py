"""The reference a controller tracks: desired q, qd, qdd at a time t."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import check_finite_scalar, check_vector

__all__ = ["Described", "Reference", "Trajectory", "Setpoint", "REFERENCE_FIELDS", "reference_fields"]

# What a reference of each kind gives at an instant, and each value's shape
# (n = number of joints). The simulator logs exactly these, per sample.
REFERENCE_FIELDS = {
    "joint": (("q", ("n",)), ("qd", ("n",)), ("qdd", ("n",))),
    "task": (("pose", (4, 4)), ("velocity", (6,)), ("acceleration", (6,))),
}


def reference_fields(kind: str, n: int) -> tuple[tuple[str, tuple[int, ...]], ...]:
    """The fields a reference of ``kind`` has, with their shapes for ``n`` joints.

    Parameters
    ----------
    kind : {"joint", "task"}
        A joint reference gives ``.q, .qd, .qdd``, each (n,); a task reference
        ``.pose`` (4, 4), ``.velocity`` (6,) and ``.acceleration`` (6,).
    n : int
        Number of joints.

    Returns
    -------
    tuple of (name, shape)
    """
    if kind not in REFERENCE_FIELDS:
        raise ValueError(f"kind: expected one of {sorted(REFERENCE_FIELDS)}, got {kind!r}")
    return tuple((name, tuple(n if d == "n" else d for d in shape)) for name, shape in REFERENCE_FIELDS[kind])


@dataclass(frozen=True, eq=False)
class Reference:
    """Desired joint motion at one instant.

    Attributes
    ----------
    q : ndarray, shape (n,)
        Desired joint positions [rad or m].
    qd : ndarray, shape (n,)
        Desired joint velocities [rad/s or m/s].
    qdd : ndarray, shape (n,)
        Desired joint accelerations [rad/s^2 or m/s^2].
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


class Described:
    """What every torquelab reference shares: a JSON description that rebuilds it.

    :class:`Trajectory` (joint references) and the task references derive from it.
    """

    def compiled(self, n: int, t_final: float):
        """``(evaluate, data)``: this reference's compiled evaluator and its arrays, or None (not compiled).

        The compiled loop evaluates a reference that gives one (the built-in
        kinds, see ``torquelab.trajectory._compiled``); any other runs the
        general loop.

        Parameters
        ----------
        n : int
            Number of joints of the run.
        t_final : float
            End time of the run [s].

        Returns
        -------
        tuple or None
        """
        return None

    def _evaluator(self):
        """``(evaluate, data)`` of the reference's compiled evaluator, whatever the run (a built-in kind's)."""
        raise NotImplementedError

    def _rows(self, t: float, width: int) -> np.ndarray:
        """The (3, width) rows of the compiled evaluator at ``t``: a built-in kind's Python ``evaluate`` is its
        compiled evaluator called from Python, so the formula exists once (``trajectory._compiled``)."""
        pair = self.__dict__.get("_evaluator_pair")
        if pair is None:
            pair = self._evaluator()
            object.__setattr__(self, "_evaluator_pair", pair)
        rows = np.zeros((3, width))
        pair[0](float(t), pair[1], rows)
        return rows

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("_evaluator_pair", None)  # the evaluator (a numba dispatcher) is found again after unpickling
        return state

    def spec(self) -> dict | None:
        """A JSON description that rebuilds this reference, or None when none can.

        ``{"class": name, "parameters": {...}}`` for torquelab's own
        references (``builtin_references()``); None for a user's own.

        Returns
        -------
        dict or None
        """
        from .. import _spec

        return _spec.describe_or_none(self, builtin_references())

    @staticmethod
    def from_spec(spec) -> "Described":
        """Build the reference a :meth:`spec` describes (nothing in it is executed).

        Parameters
        ----------
        spec : mapping
            As returned by :meth:`spec`.

        Returns
        -------
        Trajectory or TaskTrajectory
        """
        from .. import _spec

        return _spec.build(spec, builtin_references(), "reference")


class Trajectory(Described):
    """Base class of joint references: ``traj(t)`` returns a :class:`Reference`.

    Subclasses set ``n`` (number of joints) and ``duration`` [s] and implement
    :meth:`evaluate`, which returns ``(q, qd, qdd)`` as float64 arrays of shape
    ``(n,)`` at a time that the base class has already checked. After
    ``duration`` a trajectory holds its end point (zero velocity and
    acceleration unless it is periodic).
    """

    n: int
    duration: float
    kind: str = "joint"

    def __call__(self, t: float) -> Reference:
        """Return the :class:`Reference` at time ``t`` [s] (a finite real number)."""
        # The simulator calls this every control period: a float (np.float64
        # included) that is finite skips the general check, which costs more
        # than the evaluation of a polynomial.
        if not (isinstance(t, float) and math.isfinite(t)):
            t = check_finite_scalar(t, "t")
        q, qd, qdd = self.evaluate(t)
        return Reference(q, qd, qdd)

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(q, qd, qdd)``, each of shape ``(n,)``, at time ``t`` [s]."""
        raise NotImplementedError

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate at many times.

        Parameters
        ----------
        t : array_like, shape (T,)
            Times [s].

        Returns
        -------
        q, qd, qdd : ndarray, shape (T, n)
        """
        t = check_vector(t, "t")
        out = np.empty((3, t.shape[0], self.n))
        for k, tk in enumerate(t):
            out[0, k], out[1, k], out[2, k] = self.evaluate(float(tk))
        return out[0], out[1], out[2]


class Setpoint(Trajectory):
    """A constant desired configuration (regulation).

    Parameters
    ----------
    q_des : array_like, shape (n,)
        The setpoint [rad or m].
    """

    def __init__(self, q_des) -> None:
        q = check_vector(q_des, "q_des")
        if q.shape[0] == 0:
            raise ValueError("q_des: expected at least one joint, got an empty vector")
        q.setflags(write=False)
        zero = np.zeros_like(q)
        zero.setflags(write=False)
        self.n = q.shape[0]
        self.duration = 0.0
        self.q_des = q
        self._ref = Reference(q, zero, zero)

    def __call__(self, t: float) -> Reference:
        return self._ref

    def compiled(self, n: int, t_final: float):
        """``(evaluate, data)`` for the compiled loop (see ``trajectory._compiled``), or None: not compiled."""
        from . import _compiled

        if not _compiled.exact(self, Setpoint):
            return None
        return self._evaluator()

    def _evaluator(self):
        from . import _compiled

        return _compiled.setpoint, _compiled.data(self.q_des)

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self._ref.q, self._ref.qd, self._ref.qdd

    def __repr__(self) -> str:
        return f"Setpoint(q_des={self.q_des.tolist()})"


def builtin_references() -> dict[str, type]:
    """torquelab's own reference classes, by name: the ones a spec may name."""
    from ._fourier import Fourier
    from ._periodic import Sinusoid
    from ._piecewise import PiecewisePolynomial
    from ._task import Circle, Line, PoseWaypoints

    return {"Setpoint": Setpoint, "PiecewisePolynomial": PiecewisePolynomial, "Sinusoid": Sinusoid,
            "Fourier": Fourier, "Circle": Circle, "Line": Line, "PoseWaypoints": PoseWaypoints}
