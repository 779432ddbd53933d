"""Control laws, one module per family, and the Controller protocol.

A new law is a :class:`Controller` subclass in a module of this package; it is
listed by :func:`available` (and so by ``torquelab controllers`` and the docs)
without any other registration.
"""

from ._base import Controller, ControllerCheckError, check_controller, check_protocol, output_problems, sized
from .adaptive import AdaptiveInverseDynamics, SlotineLi
from .computed_torque import ComputedTorque
from .open_loop import ConstantTorque
from .pd import PD, PDGravity
from .pid import PID
from .robust import PassivityBasedRobust, RobustInverseDynamics
from .task_space import OperationalSpace, TaskSpaceInverseDynamics
from .voltage import VoltageDrive

__all__ = [
    "AdaptiveInverseDynamics",
    "ComputedTorque",
    "ConstantTorque",
    "Controller",
    "ControllerCheckError",
    "PD",
    "PDGravity",
    "OperationalSpace",
    "PID",
    "PassivityBasedRobust",
    "RobustInverseDynamics",
    "SlotineLi",
    "TaskSpaceInverseDynamics",
    "VoltageDrive",
    "available",
    "check_controller",
    "check_protocol",
    "output_problems",
    "sized",
]


def available() -> dict[str, type[Controller]]:
    """Every public control law in ``torquelab.control``, by class name."""
    import importlib
    import pkgutil

    for info in pkgutil.iter_modules(__path__):
        if not info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{info.name}")
    found: dict[str, type[Controller]] = {}
    stack = list(Controller.__subclasses__())
    while stack:
        cls = stack.pop()
        stack.extend(cls.__subclasses__())
        if cls.__module__.startswith(__name__ + ".") and not cls.__name__.startswith("_"):
            found[cls.__name__] = cls
    return dict(sorted(found.items()))
