"""Robots from URDF files (through Pinocchio's parser, no meshes loaded)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import check_finite_scalar, check_vector, strict_kwargs
from ._actuator import Actuator
from ._robot import Robot
from ._spec import set_source

__all__ = ["from_urdf"]


def _per_joint(value: Any, names: Sequence[str], what: str) -> np.ndarray | None:
    """A per-joint value given as an array (n,) or a {joint name: value} mapping."""
    if value is None:
        return None
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - set(names))
        if unknown:
            raise ValueError(f"{what}: unknown joint name(s) {unknown}; the joints are {list(names)}")
        return np.array([check_finite_scalar(value.get(j, 0.0), f"{what}[{j!r}]") for j in names])
    return check_vector(value, what, len(names))


@strict_kwargs
def from_urdf(
    path: str | os.PathLike,
    *,
    locked_joints: Mapping[str, float] | Sequence[str] | None = None,
    actuators: Mapping[str, Actuator] | Sequence[Actuator] | None = None,
    joint_viscous: Any = None,
    joint_coulomb: Any = None,
    gravity: Any = (0.0, 0.0, -9.81),
    tool_frame: str | None = None,
    name: str | None = None,
    poses: Mapping[str, Any] | None = None,
) -> Robot:
    """Build a :class:`Robot` from a URDF file.

    Parameters
    ----------
    path : str or path-like
        The URDF file. Meshes are not loaded (dynamics need none).
    locked_joints : mapping of joint name to position, or sequence of names, optional
        Joints to lock (e.g. a gripper's fingers) at the given position
        (0 when only names are given); they leave the model.
    actuators : mapping of joint name to Actuator, or sequence of n Actuators, optional
        Motors and gears. A mapping must name every remaining joint.
    joint_viscous, joint_coulomb : array_like (n,) or mapping of joint name to float, optional
        Joint friction [N m s/rad], [N m]. The URDF's ``<dynamics>`` values are
        not used: friction is only what you pass here.
    gravity : array_like, shape (3,)
        [m/s^2] in the world frame.
    tool_frame : str, optional
        The default frame of :meth:`Robot.frame_pose`; default the model's last frame.
    name : str, optional
        Default: the URDF's robot name.
    poses : mapping of str to array_like (n,), optional

    Returns
    -------
    Robot

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If the file does not parse, or a joint name is unknown.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"path: expected a file path, got {type(path).__name__}")
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"path: no URDF file at {path!r}")
    try:
        model = pin.buildModelFromUrdf(path)
    except Exception as exc:  # Pinocchio raises ValueError or RuntimeError with its parser's text
        raise ValueError(f"path: could not parse URDF {path!r}: {exc}") from None
    g = check_vector(gravity, "gravity", 3)
    model.gravity = pin.Motion(g, np.zeros(3))

    if isinstance(locked_joints, (str, bytes)):
        raise ValueError(f"locked_joints: expected a list of joint names or a mapping name -> position, got the string {locked_joints!r}")
    if locked_joints:
        locks = dict(locked_joints) if isinstance(locked_joints, Mapping) else {j: 0.0 for j in locked_joints}
        names = list(model.names)
        unknown = sorted(set(locks) - set(names[1:]))
        if unknown:
            raise ValueError(f"locked_joints: unknown joint name(s) {unknown}; the joints are {names[1:]}")
        q_ref = pin.neutral(model)
        for joint, value in locks.items():
            jid = model.getJointId(joint)
            idx = model.joints[jid].idx_q
            if model.joints[jid].nq != 1:
                raise ValueError(f"locked_joints: joint {joint!r} has {model.joints[jid].nq} coordinates; only 1-dof joints can be locked at a value")
            q_ref[idx] = check_finite_scalar(value, f"locked_joints[{joint!r}]")
        model = pin.buildReducedModel(model, [model.getJointId(j) for j in locks], q_ref)

    joint_names = list(model.names[1:])
    if isinstance(actuators, Mapping):
        missing = [j for j in joint_names if j not in actuators]
        unknown = sorted(set(actuators) - set(joint_names))
        if unknown or missing:
            raise ValueError(
                f"actuators: expected one Actuator for each joint {joint_names}; "
                f"missing {missing}, unknown {unknown}"
            )
        actuators = [actuators[j] for j in joint_names]
    robot = Robot(
        model,
        name=name if name is not None else model.name,
        actuators=actuators,
        joint_viscous=_per_joint(joint_viscous, joint_names, "joint_viscous"),
        joint_coulomb=_per_joint(joint_coulomb, joint_names, "joint_coulomb"),
        tool_frame=tool_frame,
        poses=poses,
    )
    set_source(robot, {"urdf": os.path.abspath(path), "options": {
        "locked_joints": locked_joints, "actuators": actuators, "joint_viscous": joint_viscous,
        "joint_coulomb": joint_coulomb, "gravity": g, "tool_frame": tool_frame, "name": name, "poses": poses}})
    return robot
