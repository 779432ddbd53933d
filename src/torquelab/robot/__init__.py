"""Robot models: rigid bodies (Pinocchio) plus actuators and friction.

``M(q) qdd + C(q, qd) qd + B qd + f_c(qd) + g(q) = u``; see :class:`Robot`.
"""

from ._actuator import Actuator
from ._base_parameters import BaseParameters
from ._dh import DHLink, as_dh_links, from_dh
from ._ik import IKSolution, inverse_kinematics
from ._flexible import FlexibleRobot
from ._kernel import Kernel
from ._rotations import (
    EULER_CONVENTIONS,
    check_pose,
    check_rotation,
    euler_motion,
    euler_rate_matrix,
    euler_to_rotation,
    rotation_angle,
    rotation_exp,
    rotation_log,
    rotation_to_euler,
)
from ._robot import Robot, check_robot
from ._uncertainty_set import UncertaintySet
from ._urdf import from_urdf

__all__ = [
    "Actuator", "DHLink", "EULER_CONVENTIONS", "FlexibleRobot", "IKSolution", "Kernel", "Robot", "UncertaintySet",
    "as_dh_links", "check_pose", "check_robot", "check_rotation", "euler_motion", "euler_rate_matrix",
    "euler_to_rotation", "from_dh", "from_urdf",
    "inverse_kinematics", "rotation_angle", "rotation_exp", "rotation_log", "rotation_to_euler",
]
