"""Descriptions of objects that rebuild them: controllers and references in a run's spec.

An object is described by its class name and its constructor arguments, read
back from the attributes of the same names (the built-in laws and references
keep each constructor argument under its own name)::

    {"class": "PDGravity", "parameters": {"model": {"$robot": {...}}, "kp": [...], "kd": [...]}}

Values are plain JSON; a Robot is tagged ``{"$robot": spec}``, a nested
description ``{"$object": ...}`` and a list of actuators ``{"$actuators": [...]}``.
Building from a description looks the class up in a fixed table of torquelab's
own classes: nothing named in a description is imported or executed.
"""

from __future__ import annotations

import dataclasses
import inspect
import os
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

__all__ = ["describe", "describe_or_none", "build", "jsonable"]


def jsonable(value: Any) -> Any:
    """``value`` as plain JSON types (arrays as lists, dataclasses as dicts)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"cannot describe a {type(value).__name__} in a spec")


class NotDescribable(Exception):
    """An object whose constructor arguments cannot be read back as plain data."""


def _encode(value: Any, describe_object: Callable[[Any], dict[str, Any]]) -> Any:
    from .robot import Actuator, Robot

    from .robot import FlexibleRobot

    if isinstance(value, (Robot, FlexibleRobot)):
        spec = value.spec()
        if spec is None:
            raise NotDescribable(f"robot {value.name!r} was built from a Pinocchio model, which no spec can describe")
        return {"$robot": spec}
    if isinstance(value, (list, tuple)) and value and all(isinstance(a, Actuator) for a in value):
        return {"$actuators": jsonable(list(value))}
    if hasattr(value, "controller") and hasattr(value, "n_states") or hasattr(value, "evaluate"):
        return {"$object": describe_object(value)}
    try:
        return jsonable(value)
    except TypeError as exc:
        raise NotDescribable(str(exc)) from None


def describe(obj: Any, allowed: Mapping[str, type]) -> dict[str, Any]:
    """``{"class": name, "parameters": {...}}`` for an object of one of the ``allowed`` classes.

    Raises NotDescribable when the class is not allowed (a user's own class)
    or an argument cannot be read back.
    """
    cls = type(obj)
    if allowed.get(cls.__name__) is not cls:
        raise NotDescribable(f"{cls.__name__} is not one of torquelab's own classes, so no file can rebuild it")
    params: dict[str, Any] = {}
    for p in list(inspect.signature(cls.__init__).parameters.values())[1:]:
        if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        if not hasattr(obj, p.name):
            raise NotDescribable(f"{cls.__name__} keeps no attribute {p.name!r} for its argument of that name")
        params[p.name] = _encode(getattr(obj, p.name), lambda o: describe(o, allowed))
    return {"class": cls.__name__, "parameters": params}


def describe_or_none(obj: Any, allowed: Mapping[str, type]) -> dict[str, Any] | None:
    """:func:`describe`, or None where the object cannot be described (what ``spec()`` methods return)."""
    try:
        return describe(obj, allowed)
    except NotDescribable:
        return None


_MAX_DEPTH = 8  # nested descriptions (a drive around a law around a model): far more than any real law needs


def _decode(value: Any, allowed: Mapping[str, type], where: str, depth: int = 0) -> Any:
    from .robot import Actuator, Robot

    if isinstance(value, Mapping) and len(value) == 1:
        (tag, inner), = value.items()
        if tag == "$robot":
            return Robot.from_spec(inner)
        if tag == "$actuators":
            if not isinstance(inner, list) or not all(isinstance(a, Mapping) for a in inner):
                raise ValueError(f"{where}: expected a list of actuator field mappings")
            return [Actuator(**a) for a in inner]
        if tag == "$object":
            return build(inner, allowed, where, depth + 1)
    if isinstance(value, list):
        try:
            return np.array(value, dtype=float)
        except (TypeError, ValueError):
            return value
    return value


def build(spec: Any, allowed: Mapping[str, type], where: str, depth: int = 0) -> Any:
    """The object a :func:`describe` output describes (checked by its own constructor)."""
    if depth > _MAX_DEPTH:
        raise ValueError(f"{where}: descriptions nested more than {_MAX_DEPTH} deep")
    if not isinstance(spec, Mapping) or not isinstance(spec.get("class"), str) \
            or not isinstance(spec.get("parameters", {}), Mapping):
        raise ValueError(f"{where}: expected {{'class': name, 'parameters': {{...}}}}, got {spec!r:.80}")
    name = spec["class"]
    if name not in allowed:
        raise ValueError(f"{where}: class {name!r} is not one of {sorted(allowed)}")
    params = {str(k): _decode(v, allowed, f"{where}.{k}", depth) for k, v in spec.get("parameters", {}).items()}
    cls = allowed[name]
    accepted = set(list(inspect.signature(cls.__init__).parameters)[1:])
    unknown = sorted(set(params) - accepted)
    if unknown:
        raise ValueError(f"{where}: {name} takes no parameter(s) {unknown}; it takes {sorted(accepted)}")
    try:
        return cls(**params)
    except TypeError as exc:  # e.g. a missing argument
        raise ValueError(f"{where}: {name}: {exc}") from None
