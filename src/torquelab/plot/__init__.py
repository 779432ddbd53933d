"""Figures from Results. Plotting never runs a simulation and never calls ``show()``."""

from ._joints import joint_angles, save_figure
from ._task import singular_values, task_errors, task_path

__all__ = ["joint_angles", "save_figure", "singular_values", "task_errors", "task_path"]
