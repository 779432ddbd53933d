"""Robot models: rigid bodies (Pinocchio) plus actuators and friction.

``M(q) qdd + C(q, qd) qd + B qd + f_c(qd) + g(q) = u``; see :class:`Robot`.
"""

from ._actuator import Actuator
from ._dh import DHLink, as_dh_links, from_dh
from ._kernel import Kernel
from ._robot import Robot, check_robot
from ._urdf import from_urdf

__all__ = ["Actuator", "DHLink", "Kernel", "Robot", "as_dh_links", "check_robot", "from_dh", "from_urdf"]
