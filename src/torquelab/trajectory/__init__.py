"""Joint references: setpoints, point-to-point motions, via points, periodic references.

A reference is called as ``reference(t)`` and returns a :class:`Reference`
with ``.q, .qd, .qdd`` (each of shape ``(n,)``, SI units, radians). Every
point-to-point trajectory holds its start before ``t = 0`` and its end after
its ``duration``, at rest.

- :func:`cubic`, :func:`quintic`, :func:`minimum_jerk`: one polynomial.
- :func:`trapezoidal`: linear segments with parabolic blends (LSPB) within
  velocity and acceleration limits, synchronised across joints.
- :func:`via_points`: a clamped cubic spline through via points (C2).
- :func:`sinusoid`: a periodic reference per joint.
- :func:`fourier`: a seeded finite Fourier series per joint within position,
  velocity and acceleration bounds (an exciting trajectory for identification).
- :class:`PiecewisePolynomial`: what all but the sinusoid return.

Task-space references (``kind = "task"``: ``ref(t)`` gives ``.pose`` (4, 4),
``.velocity`` (6) and ``.acceleration`` (6), world axes): :func:`circle`,
:func:`line` (straight line and slerp), :func:`pose_waypoints`.

No builder returns a reference whose values can be inf or NaN: inputs for
which q, qd or qdd would overflow float64 (a duration of 1e-300 s or 1e300 s,
limits 1e-300, a frequency of 1e300 Hz) are refused with a ``ValueError``
that names the argument, what was expected and what came.
"""

from ._fourier import Fourier, fourier
from ._periodic import Sinusoid, sinusoid
from ._piecewise import PiecewisePolynomial
from ._polynomial import cubic, minimum_jerk, quintic
from ._reference import Reference, Setpoint, Trajectory, reference_fields
from ._task import Circle, Line, PoseWaypoints, TaskReference, TaskTrajectory, circle, line, pose_waypoints
from ._trapezoidal import trapezoidal, trapezoidal_min_duration
from ._via import via_points

__all__ = [
    "reference_fields",
    "Reference",
    "Setpoint",
    "Trajectory",
    "PiecewisePolynomial",
    "Sinusoid",
    "cubic",
    "quintic",
    "minimum_jerk",
    "trapezoidal",
    "trapezoidal_min_duration",
    "via_points",
    "sinusoid",
    "Fourier",
    "fourier",
    "TaskReference",
    "TaskTrajectory",
    "Circle",
    "Line",
    "PoseWaypoints",
    "circle",
    "line",
    "pose_waypoints",
]
