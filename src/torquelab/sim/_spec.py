"""A run's specification: what rebuilds a simulation, in plain JSON.

::

    {"format": "torquelab.run/1",
     "robot": Robot.spec(), "controller": Controller.spec(),
     "reference": Trajectory.spec(), "options": {simulate's keyword options}}

``from_spec(spec)`` gives the keyword arguments of :func:`torquelab.simulate`
(``plant``, ``controller``, ``reference`` and the options), built only from
torquelab's own robots, laws and references; nothing in a spec is imported or
executed.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["run_spec", "from_spec"]

FORMAT = "torquelab.run/1"


def run_spec(plant, controller, reference, options: dict[str, Any]) -> dict[str, Any] | None:
    """The spec of a run, or None when a part of it cannot be described."""
    from .._spec import jsonable

    robot = plant.spec()
    describe = getattr(controller, "spec", None)
    law = describe() if callable(describe) else None
    describe = getattr(reference, "spec", None)
    ref = describe() if callable(describe) else None
    if robot is None or law is None or ref is None:
        return None
    return {"format": FORMAT, "robot": robot, "controller": law, "reference": ref, "options": jsonable(options)}


def from_spec(spec: Any) -> dict[str, Any]:
    """The keyword arguments of :func:`torquelab.simulate` that a run's spec describes.

    Parameters
    ----------
    spec : mapping
        ``Result.spec`` (or a run spec written by hand, see the module docstring).

    Returns
    -------
    dict
        ``plant``, ``controller``, ``reference`` and the options; run it with
        ``torquelab.simulate(**from_spec(spec))``.
    """
    from ..control import Controller
    from ..robot import Robot
    from ..trajectory import Trajectory

    if not isinstance(spec, Mapping) or spec.get("format") != FORMAT:
        raise ValueError(f"spec: expected a run spec with format {FORMAT!r}, got {spec!r:.80}")
    options = spec.get("options", {})
    if not isinstance(options, Mapping):
        raise ValueError(f"spec.options: expected a mapping, got {type(options).__name__}")
    return {
        "plant": Robot.from_spec(spec.get("robot")),
        "controller": Controller.from_spec(spec.get("controller")),
        "reference": Trajectory.from_spec(spec.get("reference")),
        **options,
    }
