"""Task-space references: the desired pose of the end effector, its twist and its acceleration.

A task reference is called like a joint one, ``ref(t)``, and returns a
:class:`TaskReference` with ``.pose`` (4 x 4 homogeneous transform in the
world), ``.velocity`` (6: linear velocity of the frame's origin, then angular
velocity, both in world axes) and ``.acceleration`` (6: their time
derivatives; the linear part is the classical acceleration of the origin).
These are the coordinates of the book's geometric Jacobian:
``velocity = J(q) qd`` and ``acceleration = J qdd + Jdot qd``.

- :func:`circle`: the position goes round a circle at constant speed, the
  orientation is held.
- :func:`line`: a straight line for the position and the SO(3) geodesic
  (slerp) for the orientation, with one timing law ``s(t)``, at rest at both
  ends.
- :func:`pose_waypoints`: such segments through a sequence of poses, at rest
  at each (C2: acceleration zero at every waypoint with the quintic profile).

The geodesic from R0 to R1 is ``R(s) = R0 exp(s [phi]x)``, ``phi = log(R0' R1)``
(the shorter way round; a half turn has two and the log picks one). In world
axes ``R(s) = exp(s [w]x) R0`` with ``w = R0 phi``, so ``omega = s' w`` and
``omega' = s'' w``: the axis is fixed, only the rate varies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .._validation import check_finite_scalar, check_vector, strict_kwargs
from ..robot import check_pose, check_rotation
from ._reference import Described

__all__ = ["TaskReference", "TaskTrajectory", "Circle", "Line", "PoseWaypoints", "circle", "line", "pose_waypoints"]

_PROFILES = ("quintic", "cubic")
_VALUE_LIMIT = 1e150  # m, m/s, m/s^2: larger values leave no room for float64 arithmetic in a law


@dataclass(frozen=True, eq=False)
class TaskReference:
    """Desired end-effector motion at one instant.

    Parameters
    ----------
    pose : ndarray, shape (4, 4)
        Desired pose in the world (rotation R and position p [m]).
    velocity : ndarray, shape (6,)
        ``[v; omega]``: linear velocity of the origin [m/s], angular velocity
        [rad/s], world axes.
    acceleration : ndarray, shape (6,)
        ``[v'; omega']`` [m/s^2, rad/s^2], world axes.
    """

    pose: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class TaskTrajectory(Described):
    """Base class of task references: ``ref(t)`` returns a :class:`TaskReference`.

    Subclasses set ``duration`` [s] and implement :meth:`evaluate`.
    """

    kind: str = "task"
    duration: float = math.inf

    def __init__(self) -> None:
        # a user's own task reference sets duration and implements evaluate()
        self.duration = math.inf

    def __call__(self, t: float) -> TaskReference:
        """Return the :class:`TaskReference` at time ``t`` [s] (a finite real number)."""
        if not (isinstance(t, float) and math.isfinite(t)):
            t = check_finite_scalar(t, "t")
        return TaskReference(*self.evaluate(t))

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(pose (4, 4), velocity (6,), acceleration (6,))`` at time ``t`` [s]."""
        raise NotImplementedError

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate at many times.

        Parameters
        ----------
        t : array_like, shape (T,)
            Times [s].

        Returns
        -------
        pose : ndarray, shape (T, 4, 4)
        velocity, acceleration : ndarray, shape (T, 6)
        """
        t = check_vector(t, "t")
        poses, vel, acc = np.empty((t.shape[0], 4, 4)), np.empty((t.shape[0], 6)), np.empty((t.shape[0], 6))
        for k, tk in enumerate(t):
            poses[k], vel[k], acc[k] = self.evaluate(float(tk))
        return poses, vel, acc


def _bounded(value: float, name: str, what: str) -> None:
    if not (math.isfinite(value) and abs(value) <= _VALUE_LIMIT):
        raise ValueError(f"{name}: the reference's {what} would be {value:.4g}, beyond +-{_VALUE_LIMIT:g}; "
                         f"expected a {name} of physical size")


class Circle(TaskTrajectory):
    """The position goes round a circle at constant speed; the orientation is held.

    ``p(t) = center + radius (cos a(t) u + sin a(t) v)``, ``a(t) = start_angle + 2 pi t / period``,
    counter-clockwise about ``normal`` (``v = normal x u``). ``u`` is the
    world axis least parallel to ``normal`` (x, then y, then z on a tie),
    projected onto the circle's plane and normalised: for ``normal = z`` it is
    x, so ``start_angle = 0`` starts at ``center + radius x``. Periodic, so
    ``duration`` is inf; the velocity is ``radius 2 pi / period`` from t = 0
    (start the arm moving, or accept an initial velocity error).
    Build one with :func:`circle`.

    Parameters
    ----------
    center : array_like, shape (3,)
        [m].
    radius : float
        [m], > 0.
    normal : array_like, shape (3,)
        Normal of the circle's plane (any length > 0).
    period : float
        Time of one turn [s], > 0.
    rotation : array_like, shape (3, 3), optional
        The held orientation; default the identity.
    start_angle : float
        a(0) [rad].
    """

    def __init__(self, center, radius, normal, period, rotation=None, start_angle=0.0) -> None:
        c = check_vector(center, "center", 3)
        r = check_finite_scalar(radius, "radius", positive=True)
        nrm = check_vector(normal, "normal", 3)
        big = float(np.abs(nrm).max())
        scaled = nrm / big if big > 0 else nrm  # no overflow or underflow in the norm
        length = float(np.linalg.norm(scaled))
        if not big > 0 or not length > 0:
            raise ValueError(f"normal: expected a vector of length > 0, got {nrm.tolist()}")
        P = check_finite_scalar(period, "period", positive=True)
        R = np.eye(3) if rotation is None else check_rotation(rotation, "rotation")
        a0 = check_finite_scalar(start_angle, "start_angle")
        n_hat = scaled / length
        axis = np.eye(3)[int(np.argmin(np.abs(n_hat)))]
        u = axis - (axis @ n_hat) * n_hat
        u /= np.linalg.norm(u)
        v = np.cross(n_hat, u)
        rate = 2.0 * math.pi / P
        _bounded(float(np.abs(c).max()) + r, "center", "position")
        with np.errstate(over="ignore"):
            _bounded(float(np.float64(r) * rate), "period", "speed")
            _bounded(float(np.float64(r) * rate * rate), "period", "acceleration")
        self.center, self.radius, self.normal, self.period = c, r, nrm, P
        self.rotation = None if rotation is None else R
        self.start_angle = a0
        self.duration = math.inf
        self._R, self._u, self._v, self._rate, self._nhat = R, u, v, rate, n_hat

    @property
    def basis(self) -> tuple[np.ndarray, np.ndarray]:
        """``(u, v)``: the circle's in-plane unit vectors, ``p = center + radius (cos a u + sin a v)`` (copies)."""
        return self._u.copy(), self._v.copy()

    @property
    def angular_rate(self) -> float:
        """``2 pi / period`` [rad/s], as evaluated."""
        return self._rate

    def compiled(self, n: int, t_final: float):
        """``(evaluate, data)`` for the compiled loop (see ``trajectory._compiled``), or None: not compiled."""
        from . import _compiled

        if not _compiled.exact(self, Circle):
            return None
        return self._evaluator()

    def _evaluator(self):
        from . import _compiled

        u, v = self.basis
        R = np.eye(3) if self.rotation is None else self.rotation
        return _compiled.circle, _compiled.data(_compiled.flat(self.center, [self.radius], u, v,
                                                              [self.angular_rate, self.start_angle], R))

    def evaluate(self, t: float):
        return _task_rows(self._rows(t, 16))

    def __repr__(self) -> str:
        return (f"Circle(center={self.center.tolist()}, radius={self.radius:g}, normal={self.normal.tolist()}, "
                f"period={self.period:g})")


def _profile(value) -> str:
    if not isinstance(value, str) or value not in _PROFILES:
        raise ValueError(f"profile: expected one of {list(_PROFILES)}, got {value!r}")
    return value


class Segment:
    """Straight line and geodesic from pose A to pose B over [t0, t0 + T] (a piece of :class:`Line`, :class:`PoseWaypoints`).

    Built by those classes from checked poses (not a public constructor: use
    :func:`line`); read through their ``segments``.

    Attributes (read them, do not change them): ``p0`` (3,), ``dp = p1 - p0`` (3,), ``R0`` (3, 3),
    ``phi = log(R0' R1)`` (3,, body axes), ``w = R0 phi`` (3,, world axes), ``t0``, ``T`` [s], ``profile``.

    Parameters
    ----------
    A, B : ndarray, shape (4, 4)
        The start and end poses (rigid transforms, already checked).
    t0 : float
        Start time [s].
    T : float
        Duration [s], > 0.
    profile : {"quintic", "cubic"}
        The timing law.
    """

    def __init__(self, A: np.ndarray, B: np.ndarray, t0: float, T: float, profile: str) -> None:
        self.p0, self.dp = A[:3, 3], B[:3, 3] - A[:3, 3]
        self.R0 = A[:3, :3]
        self.phi = np.array(pin.log3(self.R0.T @ B[:3, :3]))  # body axis times angle
        self.w = self.R0 @ self.phi  # the same axis in world coordinates
        self.t0, self.T, self.profile = t0, T, profile

    def evaluate(self, t: float):
        """``(pose (4, 4), velocity (6,), acceleration (6,))`` at time ``t`` [s] (held outside [t0, t0 + T]).

        The segment alone, through the compiled evaluator of its line.
        """
        from . import _compiled

        rows = np.zeros((3, 16))
        _compiled.segments(float(t), _compiled.segments_data((self,)), rows)
        return _task_rows(rows)


def _task_rows(rows: np.ndarray):
    """``(pose (4, 4), velocity (6,), acceleration (6,))`` from a compiled task evaluator's (3, 16) rows."""
    return rows[0].reshape(4, 4), rows[1, :6], rows[2, :6]


def _check_motion(A: np.ndarray, B: np.ndarray, T: float, name: str) -> None:
    dist = float(np.linalg.norm(B[:3, 3] - A[:3, 3]))
    _bounded(float(np.abs(np.concatenate([A[:3, 3], B[:3, 3]])).max()), name, "position")
    with np.errstate(over="ignore", divide="ignore"):  # inf is refused by _bounded, naming the argument
        _bounded(float(np.float64(max(dist, math.pi)) * 6.0 / np.float64(T) ** 2), name, "acceleration")


class Line(TaskTrajectory):
    """Straight line for the position, SO(3) geodesic for the orientation, at rest at both ends.

    ``p = p0 + s(t) (p1 - p0)``, ``R = R0 exp(s(t) [log(R0' R1)]x)`` with the
    timing law ``s`` of ``profile`` (quintic ``10 tau^3 - 15 tau^4 + 6 tau^5``
    or cubic ``3 tau^2 - 2 tau^3``, ``tau = t / duration``). Holds the start
    before t = 0 and the end after ``duration``. Build one with :func:`line`.

    Parameters
    ----------
    start_pose, end_pose : array_like, shape (4, 4)
        Rigid transforms.
    duration : float
        [s], > 0.
    profile : {"quintic", "cubic"}
        The timing law.
    """

    def __init__(self, start_pose, end_pose, duration, profile="quintic") -> None:
        A = check_pose(start_pose, "start_pose")
        B = check_pose(end_pose, "end_pose")
        T = check_finite_scalar(duration, "duration", positive=True)
        profile = _profile(profile)
        _check_motion(A, B, T, "duration")
        self.start_pose, self.end_pose, self.duration, self.profile = A, B, T, profile
        self._segment = Segment(A, B, 0.0, T, profile)

    @property
    def segments(self) -> tuple[Segment, ...]:
        """The one :class:`Segment` of the line."""
        return (self._segment,)

    def compiled(self, n: int, t_final: float):
        """``(evaluate, data)`` for the compiled loop (see ``trajectory._compiled``), or None: not compiled."""
        from . import _compiled

        if not _compiled.exact(self, Line):
            return None
        return self._evaluator()

    def _evaluator(self):
        from . import _compiled

        return _compiled.segments, _compiled.segments_data(self.segments)

    def evaluate(self, t: float):
        return _task_rows(self._rows(t, 16))

    def __repr__(self) -> str:
        return (f"Line(from {self.start_pose[:3, 3].tolist()} to {self.end_pose[:3, 3].tolist()} in "
                f"{self.duration:g} s, {self.profile})")


class PoseWaypoints(TaskTrajectory):
    """Lines and geodesics through a sequence of poses, at rest at each one.

    Segment k goes from ``poses[k]`` to ``poses[k + 1]`` over
    ``[times[k], times[k + 1]]`` as :class:`Line` does. Holds the first pose
    before ``times[0]`` and the last after ``times[-1]``. Build one with
    :func:`pose_waypoints`.

    Parameters
    ----------
    poses : array_like, shape (m, 4, 4)
        m >= 2 rigid transforms.
    times : array_like, shape (m,)
        Strictly increasing [s].
    profile : {"quintic", "cubic"}
        The timing law of every segment.
    """

    def __init__(self, poses, times, profile="quintic") -> None:
        try:
            raw = np.asarray(poses, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"poses: expected an (m, 4, 4) array of rigid transforms, got {poses!r:.60}") from None
        if raw.ndim != 3 or raw.shape[0] < 2 or raw.shape[1:] != (4, 4):
            raise ValueError(f"poses: expected shape (m, 4, 4) with m >= 2, got shape {raw.shape}")
        P = np.stack([check_pose(raw[k], f"poses[{k}]") for k in range(raw.shape[0])])
        t = check_vector(times, "times", P.shape[0])
        if np.any(np.diff(t) <= 0):
            raise ValueError(f"times: expected strictly increasing times, got {t.tolist()}")
        profile = _profile(profile)
        for k in range(P.shape[0] - 1):
            _check_motion(P[k], P[k + 1], float(t[k + 1] - t[k]), "times")
        self.poses, self.times, self.profile = P, t, profile
        self.duration = float(t[-1])
        self._segments = [Segment(P[k], P[k + 1], float(t[k]), float(t[k + 1] - t[k]), profile)
                          for k in range(P.shape[0] - 1)]

    @property
    def segments(self) -> tuple[Segment, ...]:
        """The :class:`Segment` between each pair of consecutive poses."""
        return tuple(self._segments)

    def compiled(self, n: int, t_final: float):
        """``(evaluate, data)`` for the compiled loop (see ``trajectory._compiled``), or None: not compiled."""
        from . import _compiled

        if not _compiled.exact(self, PoseWaypoints):
            return None
        return self._evaluator()

    def _evaluator(self):
        from . import _compiled

        return _compiled.segments, _compiled.segments_data(self.segments, self.times)  # the times it searches

    def evaluate(self, t: float):
        return _task_rows(self._rows(t, 16))

    def __repr__(self) -> str:
        return f"PoseWaypoints({len(self.poses)} poses, times={self.times.tolist()}, {self.profile})"


@strict_kwargs
def circle(center, radius, normal, period, *, rotation=None, start_angle=0.0) -> Circle:
    """A circle for the position at constant speed, the orientation held at ``rotation``.

    See :class:`Circle` for the parametrisation.

    Parameters
    ----------
    center : array_like, shape (3,)
        [m].
    radius : float
        [m], > 0.
    normal : array_like, shape (3,)
        Normal of the plane; the motion is counter-clockwise about it.
    period : float
        Time of one turn [s], > 0.
    rotation : array_like, shape (3, 3), optional
        Held orientation (default the identity).
    start_angle : float
        Angle at t = 0 [rad] from the plane's first axis.

    Returns
    -------
    Circle
    """
    return Circle(center, radius, normal, period, rotation, start_angle)


@strict_kwargs
def line(start_pose, end_pose, duration, *, profile="quintic") -> Line:
    """Straight line and slerp from ``start_pose`` to ``end_pose``, rest to rest.

    Parameters
    ----------
    start_pose, end_pose : array_like, shape (4, 4)
        Rigid transforms in the world.
    duration : float
        [s], > 0.
    profile : {"quintic", "cubic"}
        Timing law (quintic: zero acceleration at both ends).

    Returns
    -------
    Line
    """
    return Line(start_pose, end_pose, duration, profile)


@strict_kwargs
def pose_waypoints(poses, times, *, profile="quintic") -> PoseWaypoints:
    """A smooth sequence of poses: lines and geodesics between them, at rest at each.

    Parameters
    ----------
    poses : array_like, shape (m, 4, 4)
        m >= 2 rigid transforms.
    times : array_like, shape (m,)
        When each is reached [s], strictly increasing.
    profile : {"quintic", "cubic"}
        Timing law of every segment.

    Returns
    -------
    PoseWaypoints
    """
    return PoseWaypoints(poses, times, profile)
