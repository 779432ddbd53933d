"""Robot models: rigid bodies (Pinocchio) plus actuators and friction.

``M(q) qdd + C(q, qd) qd + B qd + f_c(qd) + g(q) = u``; see :class:`Robot`.
"""

from ._actuator import Actuator
from ._dh import DHLink, from_dh
from ._robot import Robot
from ._urdf import from_urdf

__all__ = ["Actuator", "DHLink", "Robot", "from_dh", "from_urdf"]
