"""Joint references: setpoints and (in later modules) time-parametrised paths.

A reference is called as ``reference(t)`` and returns a :class:`Reference`
with ``.q, .qd, .qdd``.
"""

from ._reference import Reference, Setpoint, Trajectory

__all__ = ["Reference", "Setpoint", "Trajectory"]
