"""Figures from Results. Plotting never runs a simulation and never calls ``show()``."""

from ._joints import joint_angles, save_figure

__all__ = ["joint_angles", "save_figure"]
