"""Control laws, one module per family, and the Controller protocol.

A new law is a :class:`Controller` subclass in a module of this package; it is
listed by :func:`available` (and so by ``torquelab controllers`` and the docs)
without any other registration. A law of one's own, in one's own module, is
found by :func:`find_law` from the name an experiment gives it: an installed
package's entry point (group ``torquelab.controllers``) or ``module:Class``.
"""

from ._base import Controller, ControllerCheckError, check_controller, check_protocol, output_problems, sized
from ._compiled import CompiledLaw, check_compiled, compiled_pair, law_signature, ref_width, reference_rows
from .combinators import Disturbance, Disturbed, Measured
from ._find import ENTRY_POINT_GROUP, find_law, installed_laws
from .adaptive import AdaptiveInverseDynamics, SlotineLi, physical_metric
from .computed_torque import ComputedTorque
from .flexible import FlexibleFeedbackLinearization
from .open_loop import ConstantTorque
from .pd import PD, PDGravity
from .pid import PID
from .robust import PassivityBasedRobust, RobustInverseDynamics
from ._robust_design import RobustDesign, design_passivity_robust, design_robust_inverse_dynamics
from .task_space import OperationalSpace, TaskSpaceInverseDynamics
from .voltage import VoltageDrive

__all__ = [
    "AdaptiveInverseDynamics",
    "CompiledLaw",
    "ComputedTorque",
    "ConstantTorque",
    "Controller",
    "ControllerCheckError",
    "Disturbance",
    "ENTRY_POINT_GROUP",
    "FlexibleFeedbackLinearization",
    "Disturbed",
    "Measured",
    "PD",
    "PDGravity",
    "OperationalSpace",
    "PID",
    "PassivityBasedRobust",
    "RobustDesign",
    "RobustInverseDynamics",
    "SlotineLi",
    "TaskSpaceInverseDynamics",
    "VoltageDrive",
    "physical_metric",
    "available",
    "check_compiled",
    "check_controller",
    "compiled_pair",
    "law_signature",
    "check_protocol",
    "design_passivity_robust",
    "design_robust_inverse_dynamics",
    "find_law",
    "installed_laws",
    "output_problems",
    "ref_width",
    "reference_rows",
    "sized",
]


def available() -> dict[str, type[Controller]]:
    """Every public control law in ``torquelab.control``, by class name.

    The protocol's base classes and the combinators of the experiment workflow
    (disturbances, measurements) say ``listed = False`` in their class body.
    """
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
        if cls.__module__.startswith(__name__ + ".") and not cls.__name__.startswith("_") \
                and cls.__dict__.get("listed", True):
            found[cls.__name__] = cls
    return dict(sorted(found.items()))
