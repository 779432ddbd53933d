"""Simulation of the closed loop: ``simulate(plant, controller, reference, ...) -> Result``."""

from ._result import Result
from ._simulate import simulate

__all__ = ["Result", "simulate"]
