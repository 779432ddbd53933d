"""The built-in robot library: ``torquelab.robots.names()`` and ``load(name)``."""

from .robot.library import example_robot_data_dir, load, names, options

__all__ = ["example_robot_data_dir", "load", "names", "options"]
