"""Robots from URDF files (through Pinocchio's parser, no meshes loaded).

The file is read once: its XML is parsed here with expat, refusing entity
declarations (no "billion laughs", no external entities), and its numbers are
checked (finite, physical, naming the link or joint) before the same text goes
to Pinocchio, which silently reads ``mass="abc"`` or ``"nan"`` as a massless
link and accepts a negative mass or a zero joint axis.
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from typing import Any
from xml.parsers import expat

import numpy as np
import pinocchio as pin

from .._validation import check_finite_scalar, check_vector, strict_kwargs
from ._actuator import Actuator
from ._dh import MAX_JOINTS
from ._robot import check_mass_matrix
from ._robot import Robot
from ._spec import set_source

__all__ = ["from_urdf", "MAX_URDF_BYTES"]

# Relative tolerance on the inertia checks (positive semi-definite, triangle
# inequality of the principal moments): URDF files print numbers with about 6
# significant digits, so a thin disk's Ixx + Iyy = Izz or a rod's zero moment
# can miss by ~1e-6 of the largest moment; 1e-5 leaves a margin over that and
# still refuses any tensor that is wrong by more than rounding.
_INERTIA_RTOL = 1e-5
_MOVING = ("revolute", "prismatic", "continuous", "floating", "planar")
_NUMBER = re.compile(r"\s*[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\s*$")
# urdfdom reads a link's mass and inertia with a strict float parser: " 1 " is refused there (the
# inertial silently dropped), so torquelab refuses it too instead of reporting a singular M later
_STRICT_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
#: The largest URDF file read [bytes]. A link with full inertial, visual and collision elements and
#: its joint take about 1-2 kB of XML, so a robot at the MAX_JOINTS = 200 joint cap is well under
#: 1 MB; 10 MB leaves a tenfold margin for comments and extra frames, and refuses a multi-GB file
#: before a byte of it is read (it would be read whole, then parsed twice).
MAX_URDF_BYTES = 10_000_000


def _read(path: str) -> bytes:
    """The file's bytes: a regular file of at most ``MAX_URDF_BYTES``, else a ValueError naming ``path``."""
    from .._io import read_regular

    try:
        return read_regular(path, MAX_URDF_BYTES, "URDF file")
    except FileNotFoundError:
        raise FileNotFoundError(f"path: no URDF file at {path!r}") from None
    except OSError as exc:
        raise ValueError(f"path: cannot read the URDF {path!r}: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise ValueError(f"path: {exc}") from None


class _EntityDeclared(Exception):
    pass


def _parse_xml(data: bytes, path: str) -> ET.Element:
    """The XML tree of ``data``; entity declarations and external entities are refused."""
    parser = expat.ParserCreate()
    builder = ET.TreeBuilder()

    def refuse(*_args):
        raise _EntityDeclared

    parser.EntityDeclHandler = refuse
    parser.UnparsedEntityDeclHandler = refuse
    parser.ExternalEntityRefHandler = refuse
    parser.StartElementHandler = builder.start
    parser.EndElementHandler = builder.end
    try:
        parser.Parse(data, True)
    except _EntityDeclared:
        raise ValueError(f"path: {path!r} declares XML entities (<!ENTITY ...>); torquelab reads URDF files "
                         "without entity declarations (they could expand without bound)") from None
    except expat.ExpatError as exc:
        raise ValueError(f"path: could not parse URDF {path!r}: not well-formed XML ({exc})") from None
    return builder.close()


def _number(text: str, where: str, strict: bool = False) -> float:
    """A finite decimal number as URDF writes it (no 'nan', 'inf', '1_0'; no spaces where ``strict``)."""
    if not (_STRICT_NUMBER if strict else _NUMBER).match(text):
        raise ValueError(f"{where}: expected a finite number, got {text!r}")
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"{where}: expected a finite number, got {text!r} (overflows float64)")
    return value


def _triple(text: str, where: str) -> np.ndarray:
    parts = text.split()
    if len(parts) != 3:
        raise ValueError(f"{where}: expected three numbers, got {text!r}")
    return np.array([_number(p, where) for p in parts])


def _check_origin(element: ET.Element, where: str) -> None:
    origin = element.find("origin")
    if origin is not None:
        for key in ("xyz", "rpy"):
            if key in origin.attrib:
                _triple(origin.attrib[key], f"{where} origin {key}")


def _check_inertial(link: ET.Element, where: str) -> None:
    inertial = link.find("inertial")
    if inertial is None:
        return
    _check_origin(inertial, f"{where} inertial")
    mass_el = inertial.find("mass")
    mass = 0.0
    if mass_el is not None and "value" in mass_el.attrib:
        mass = _number(mass_el.attrib["value"], f"{where} mass", strict=True)
        if mass < 0:
            raise ValueError(f"{where} mass: expected a number >= 0 [kg], got {mass:g}")
    inertia_el = inertial.find("inertia")
    if inertia_el is None:
        return
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    v = {k: _number(inertia_el.attrib[k], f"{where} inertia {k}", strict=True) if k in inertia_el.attrib else 0.0
         for k in keys}
    inertia = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])
    if mass == 0.0:
        if np.any(inertia != 0.0):
            raise ValueError(f"{where} inertia: a massless link (a frame) must have zero inertia, got "
                             f"{[v[k] for k in keys]} (ixx, ixy, ixz, iyy, iyz, izz) with mass 0")
        return
    moments = np.linalg.eigvalsh(inertia)
    tol = _INERTIA_RTOL * max(np.abs(moments).max(), 1e-300)
    if moments[0] < -tol:
        raise ValueError(f"{where} inertia: expected a positive semi-definite tensor, got principal moments "
                         f"{moments.tolist()} kg m^2")
    a, b, c = moments
    if a + b < c - tol:
        raise ValueError(f"{where} inertia: the principal moments {moments.tolist()} kg m^2 violate the triangle "
                         f"inequality I1 + I2 >= I3 ({a + b:.6g} < {c:.6g}): no rigid body has them")


def _check_joint(joint: ET.Element, where: str) -> None:
    _check_origin(joint, where)
    moving = joint.get("type") in _MOVING
    axis = joint.find("axis")
    if moving and axis is not None and "xyz" in axis.attrib:
        xyz = _triple(axis.attrib["xyz"], f"{where} axis")
        if not np.linalg.norm(xyz) > 0:
            raise ValueError(f"{where} axis: expected a nonzero axis (it is normalised), got {axis.attrib['xyz']!r}")
    limit = joint.find("limit")
    if limit is not None:
        values = {k: _number(limit.attrib[k], f"{where} limit {k}") for k in ("effort", "velocity", "lower", "upper")
                  if k in limit.attrib}
        for k in ("effort", "velocity"):
            if values.get(k, 0.0) < 0:
                raise ValueError(f"{where} limit {k}: expected a number >= 0 (0 for no limit), got {values[k]:g}")
        lower, upper = values.get("lower", 0.0), values.get("upper", 0.0)  # the URDF defaults
        if lower > upper:
            raise ValueError(f"{where} limit: expected lower <= upper, got lower = {lower:g}, upper = {upper:g}")
    dynamics = joint.find("dynamics")
    if dynamics is not None:
        for k in ("damping", "friction"):
            if k in dynamics.attrib:
                value = _number(dynamics.attrib[k], f"{where} dynamics {k}")
                if value < 0:
                    raise ValueError(f"{where} dynamics {k}: expected a number >= 0, got {value:g}")


def _check_urdf(root: ET.Element, path: str) -> None:
    """Check the numbers of every link and joint of a URDF tree, naming the one at fault."""
    if root.tag != "robot":
        raise ValueError(f"path: {path!r} is not a URDF file (its root element is <{root.tag}>, expected <robot>)")
    for link in root.findall("link"):
        _check_inertial(link, f"path: link {link.get('name')!r}")
    joints = root.findall("joint")
    for joint in joints:
        _check_joint(joint, f"path: joint {joint.get('name')!r}")
    moving = sum(j.get("type") in _MOVING for j in joints)
    if moving > MAX_JOINTS:
        raise ValueError(f"path: {path!r} has {moving} moving joints; torquelab builds robots of at most "
                         f"{MAX_JOINTS} joints (Pinocchio's scratch memory grows about as n^3)")


def _per_joint(value: Any, names: Sequence[str], what: str, default: np.ndarray) -> np.ndarray:
    """A per-joint value given as an array (n,) or a {joint name: value} mapping.

    A mapping replaces the named joints' entries of ``default``; an array replaces all.
    """
    if value is None:
        return default
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - set(names))
        if unknown:
            raise ValueError(f"{what}: unknown joint name(s) {unknown}; the joints are {list(names)}")
        return np.array([check_finite_scalar(value[j], f"{what}[{j!r}]") if j in value else d
                         for j, d in zip(names, default)])
    return check_vector(value, what, len(names))


def _flag(value: Any, name: str) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}: expected True or False, got {value!r}")
    return bool(value)


def _joint_values(model: pin.Model, field: str) -> np.ndarray:
    """One of Pinocchio's per-velocity URDF arrays (damping, friction, effortLimit, velocityLimit)."""
    return np.array(getattr(model, field), dtype=float).copy()


def _as_limit(values: np.ndarray) -> np.ndarray:
    """URDF limits as torquelab's: 0 (the placeholder exporters write) and inf mean no limit."""
    return np.where((values > 0) & np.isfinite(values), values, np.inf)


@strict_kwargs
def from_urdf(
    path: str | os.PathLike,
    *,
    locked_joints: Mapping[str, float] | Sequence[str] | None = None,
    actuators: Mapping[str, Actuator] | Sequence[Actuator] | None = None,
    joint_viscous: Any = None,
    joint_coulomb: Any = None,
    limits: bool = True,
    friction: bool = True,
    gravity: Any = (0.0, 0.0, -9.81),
    tool_frame: str | None = None,
    name: str | None = None,
    poses: Mapping[str, Any] | None = None,
) -> Robot:
    """Build a :class:`Robot` from a URDF file, with the file's limits and joint friction.

    What the URDF's joints say is kept: ``<dynamics damping>`` [N m s/rad]
    is the joint's viscous friction (in B), ``<dynamics friction>`` [N m]
    its Coulomb friction, ``<limit effort>`` [N m] its torque limit (the
    plant clips to it; with actuators the tighter of the two applies, see
    :attr:`Robot.torque_limits`) and ``<limit velocity>`` [rad/s] its speed
    limit (recorded; a run that exceeds it says so). An effort or velocity
    of 0, the placeholder many exporters write, means no limit.

    Parameters
    ----------
    path : str or path-like
        The URDF file. Meshes are not loaded (dynamics need none). Its
        numbers are checked first: finite; masses >= 0; a massless link (a
        frame) has zero inertia; other inertia tensors positive
        semi-definite with principal moments satisfying the triangle
        inequality; nonzero joint axes (normalised, as the URDF format
        says); efforts, velocities, damping and friction >= 0; lower
        position limit <= upper. At most 200 moving joints (``MAX_JOINTS``),
        at most ``MAX_URDF_BYTES`` (10 MB) and a regular file (a pipe or a
        device is refused before it is read).
    locked_joints : mapping of joint name to position, or sequence of names, optional
        Joints to lock (e.g. a gripper's fingers) at the given position
        (0 when only names are given); they leave the model.
    actuators : mapping of joint name to Actuator, or sequence of n Actuators, optional
        Motors and gears. A mapping must name every remaining joint.
    joint_viscous, joint_coulomb : array_like (n,) or mapping of joint name to float, optional
        Joint friction [N m s/rad], [N m]. These *replace* the URDF's
        damping and friction: an array for every joint, a mapping for the
        joints it names (the others keep the file's values, or 0 with
        ``friction=False``).
    limits : bool
        Use the URDF's effort and velocity limits (default). False gives
        a robot with no torque limits but its actuators' and no velocity
        limits. The position limits are kept either way (they do not change
        the dynamics: :attr:`Robot.position_limits`).
    friction : bool
        Use the URDF's damping and friction (default). False with no
        ``joint_viscous`` / ``joint_coulomb`` gives the bare rigid-body model.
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
        If the file is larger than ``MAX_URDF_BYTES``, not a regular file or
        unreadable, does not parse, declares XML entities, has a number
        that is not finite or not physical (the message names the link or
        joint), more than 200 moving joints, a singular mass matrix (e.g.
        every moving link massless), or a joint name is unknown.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"path: expected a file path, got {type(path).__name__}")
    path = os.fspath(path)
    if not os.path.lexists(path):
        raise FileNotFoundError(f"path: no URDF file at {path!r}")
    use_limits = _flag(limits, "limits")
    use_friction = _flag(friction, "friction")
    data = _read(path)
    _check_urdf(_parse_xml(data, path), path)
    try:
        # the text checked above, not the file again (it could have changed in between)
        model = pin.buildModelFromXML(data.decode("utf-8"))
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
    n = model.nv
    file_viscous = _joint_values(model, "damping") if use_friction else np.zeros(n)
    file_coulomb = _joint_values(model, "friction") if use_friction else np.zeros(n)
    robot = Robot(
        model,
        name=name if name is not None else model.name,
        actuators=actuators,
        joint_viscous=_per_joint(joint_viscous, joint_names, "joint_viscous", file_viscous),
        joint_coulomb=_per_joint(joint_coulomb, joint_names, "joint_coulomb", file_coulomb),
        effort_limits=_as_limit(_joint_values(model, "effortLimit")) if use_limits else None,
        velocity_limits=_as_limit(_joint_values(model, "velocityLimit")) if use_limits else None,
        tool_frame=tool_frame,
        poses=poses,
    )
    check_mass_matrix(robot, "path")
    set_source(robot, {"urdf": os.path.abspath(path), "options": {
        "locked_joints": locked_joints, "actuators": actuators, "joint_viscous": joint_viscous,
        "joint_coulomb": joint_coulomb, "limits": use_limits, "friction": use_friction, "gravity": g,
        "tool_frame": tool_frame, "name": name, "poses": poses}})
    return robot
