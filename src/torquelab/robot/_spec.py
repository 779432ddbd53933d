"""Robot descriptions that rebuild a robot: what ``Robot.spec()`` returns.

A spec is plain JSON (dicts, lists, numbers, strings)::

    {"source": {"library": "puma560", "options": {...}}     # or
               {"urdf": "/abs/path.urdf", "options": {...}}  # or
               {"dh": [{DHLink fields}, ...], "options": {...}},
     "modified": None or {"rigid": [10 n numbers], "actuators": [...] or None,
                          "joint_viscous": [...], "joint_coulomb": [...],
                          "joint_armature": [...]}}

``source`` says how the robot was first built; ``modified`` holds what
``with_parameters`` / ``with_actuators`` changed since, exactly (the rigid-body
parameters and every constructor argument they touch). Building from a spec
calls the same builders a user would; nothing in a spec is executed.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .._spec import jsonable

__all__ = ["jsonable", "set_source", "modified_origin", "robot_from_spec"]


def set_source(robot, source: dict[str, Any]) -> None:
    """Record how ``robot`` was built (used by the builders of this package)."""
    try:
        origin = {"source": jsonable(source), "modified": None}
    except TypeError:  # e.g. an option that is not plain data: the robot cannot be described
        origin = None
    object.__setattr__(robot, "_origin", origin)


def modified_origin(origin: dict[str, Any] | None, new) -> dict[str, Any] | None:
    """The spec of ``new``, a changed copy of a robot whose spec was ``origin``."""
    if origin is None:
        return None
    args = new._constructor_arguments()
    return {
        "source": origin["source"],
        "modified": {
            "rigid": new.parameters[: 10 * new.n].tolist(),
            "actuators": jsonable(args["actuators"]),
            "joint_viscous": args["joint_viscous"].tolist(),
            "joint_coulomb": args["joint_coulomb"].tolist(),
            "joint_armature": args["joint_armature"].tolist(),
        },
    }


def _options(source: Mapping[str, Any]) -> dict[str, Any]:
    options = source.get("options", {})
    if not isinstance(options, Mapping):
        raise ValueError(f"spec: source options must be a mapping, got {type(options).__name__}")
    return dict(options)


def _actuators(value: Any, where: str):
    from ._actuator import Actuator

    if value is None:
        return None
    if not isinstance(value, list) or not all(isinstance(a, Mapping) for a in value):
        raise ValueError(f"{where}: expected a list of actuator field mappings or null, got {value!r}")
    return [Actuator(**a) for a in value]


def robot_from_spec(spec: Any):
    """Build the robot ``spec`` describes (see the module docstring)."""
    from ._dh import from_dh
    from ._robot import Robot
    from ._urdf import from_urdf
    from .library import load

    if not isinstance(spec, Mapping) or not isinstance(spec.get("source"), Mapping):
        raise ValueError(f"spec: expected a mapping with a 'source' entry (Robot.spec()), got {spec!r:.80}")
    elastic = spec.get("elasticity")
    if elastic is not None:  # a FlexibleRobot's spec: its rigid robot's, with the springs
        if not isinstance(elastic, Mapping):
            raise ValueError(f"spec.elasticity: expected a mapping or null, got {type(elastic).__name__}")
        unknown = sorted(set(elastic) - {"stiffness", "damping", "motor_inertia", "motor_damping", "measured"})
        if unknown or "stiffness" not in elastic:
            raise ValueError(f"spec.elasticity: expected 'stiffness' and optionally 'damping', 'motor_inertia', "
                             f"'motor_damping', 'measured', got {sorted(elastic)}")
        rigid = robot_from_spec({k: v for k, v in spec.items() if k != "elasticity"})
        return rigid.with_elasticity(**dict(elastic))
    source = spec["source"]
    options = _options(source)
    if "actuators" in options:
        options["actuators"] = _actuators(options["actuators"], "spec.source.options.actuators") \
            if isinstance(options["actuators"], list) else options["actuators"]
    if "library" in source:
        robot = load(source["library"], **options)
    elif "urdf" in source:
        robot = from_urdf(source["urdf"], **options)
    elif "dh" in source:
        robot = from_dh(source["dh"], **options)
    else:
        raise ValueError(f"spec.source: expected one of 'library', 'urdf', 'dh', got {sorted(source)}")
    mod = spec.get("modified")
    if mod is None:
        return robot
    if not isinstance(mod, Mapping):
        raise ValueError(f"spec.modified: expected a mapping or null, got {type(mod).__name__}")
    from .._validation import check_vector
    from ._parameters import rigid_model

    rigid = check_vector(mod.get("rigid"), "spec.modified.rigid", 10 * robot.n)
    model = rigid_model(robot._model, rigid, robot.joint_names, "spec.modified.rigid")
    missing = [k for k in ("actuators", "joint_viscous", "joint_coulomb", "joint_armature") if k not in mod]
    if missing:  # absent is not zero: a silently frictionless robot would be another robot
        raise ValueError(f"spec.modified: missing entries {missing} (Robot.spec() writes them all)")
    new = robot._replace(
        model=model,
        actuators=_actuators(mod["actuators"], "spec.modified.actuators"),
        joint_viscous=mod["joint_viscous"],
        joint_coulomb=mod["joint_coulomb"],
        joint_armature=mod["joint_armature"],
    )
    object.__setattr__(new, "_origin", {"source": robot._origin["source"], "modified": modified_origin(
        robot._origin, new)["modified"]} if robot._origin else None)
    assert isinstance(new, Robot)
    return new
