"""torquelab: model-based control of robot manipulators.

Build a robot (rigid bodies plus motors and gears), pick a control law, give
it a reference, simulate the closed loop and see how well it tracks.

>>> import torquelab as tl
>>> robot = tl.robots.load("planar2")
>>> ctrl = tl.control.PDGravity(robot, kp=50.0, kd=10.0)
>>> res = tl.simulate(robot, ctrl, tl.trajectory.Setpoint([0.5, 0.5]), t_final=3.0, q0=[0.0, 0.0])
>>> bool(abs(res.final_error).max() < 1e-3)
True
"""

from . import analysis, control, plot, robots, trajectory
from .robot import Actuator, DHLink, Robot
from .sim import Result, simulate

__version__ = "0.1.0"

__all__ = ["Actuator", "DHLink", "Result", "Robot", "analysis", "control", "plot", "robots", "simulate", "sweep",
           "symbolic", "trajectory", "__version__"]


def __getattr__(name: str):
    # torquelab.symbolic imports SymPy (slow): only when first used
    if name == "symbolic":
        import importlib

        return importlib.import_module(".symbolic", __name__)
    if name == "sweep":  # pandas, pyarrow and the pool machinery: only when first used
        from .experiment._sweep_api import sweep

        return sweep
    raise AttributeError(f"module 'torquelab' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
