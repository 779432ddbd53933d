"""Figures from Results. Plotting never runs a simulation and never calls ``show()``.

Every figure takes Results (one, or a mapping of label to Result to overlay)
and returns a matplotlib Figure, with one look (:data:`PALETTE`, Okabe-Ito,
colour-blind safe) and units on every axis. A line of more than
``MAX_DRAWN`` (20,000) samples is drawn as the lowest and highest sample of
each of 10,000 bins (``_style.thin``): the same picture at a figure's
resolution, in a fraction of the time.

:func:`view3d` is the one view that is not a Figure: the arm with its meshes,
animated, as a self-contained HTML page (meshcat's viewer) that Jupyter shows.
"""

from ._animation import animate, arm_points
from ._effort import torques, voltages
from ._joints import joint_angles, save_figure
from ._lyapunov import controller_state, lyapunov
from ._style import PALETTE
from ._task import singular_values, task_errors, task_path
from ._tracking import tracking
from ._view3d import ArmParts, View3D, arm_parts, view3d, view3d_samples

__all__ = ["PALETTE", "ArmParts", "View3D", "animate", "arm_parts", "arm_points", "controller_state", "joint_angles", "lyapunov", "save_figure",
           "singular_values", "task_errors", "task_path", "torques", "tracking", "view3d", "view3d_samples", "voltages"]
