"""Robots from Denavit-Hartenberg tables (standard and modified).

Standard DH (Spong, Corke's ``DHRobot``): the transform from link frame i-1 to
link frame i is ``Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``; joint i moves
about (or along) z_{i-1}, and link i's frame sits at its far end.

Modified DH (Craig): ``Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)``; a row
holds ``alpha_{i-1}, a_{i-1}, theta_i, d_i`` and link i's frame sits on joint i.

In both, each link's centre of mass and inertia tensor (about the centre of
mass) are given in that link's own frame, as in Corke's toolbox.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import check_finite_scalar, check_matrix, check_vector, strict_kwargs
from ._actuator import Actuator
from ._robot import MAX_JOINTS, Robot, check_mass_matrix
from ._spec import set_source

__all__ = ["DHLink", "as_dh_links", "from_dh"]

_INERTIA_FIELDS = ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")
_INERTIA_TOL = 1e-12  # relative: eigenvalues above -tol*max|I| count as >= 0 (round-off)
# The largest condition number of M(0) a builder accepts: beyond it, solving
# M qdd = u keeps fewer than 4 of float64's 16 significant digits (cond * eps
# > 1e-4), so forward dynamics would be noise (e.g. a 1e300 kg link next to a
# 1 kg one). The built-in robots are below 1e5.
# The largest entry of M(0) a builder accepts [kg m^2, or kg for a prismatic
# joint]: eight orders above the largest industrial arms (~1e4), and far enough
# below float64's 1.8e308 that M qdd, g(q) and the gains sized for them cannot
# overflow (a 1e300 kg link asks for 1e300 N m per rad/s^2).


@dataclass(frozen=True)
class DHLink:
    """One row of a DH table, with the link's inertial parameters.

    Parameters
    ----------
    a : float
        Link length [m] (a_i standard; a_{i-1} modified).
    alpha : float
        Link twist [rad] (alpha_i standard; alpha_{i-1} modified).
    d : float
        Link offset [m]; for a prismatic joint the offset added to q.
    offset : float
        Joint angle offset [rad]: theta = q + offset (revolute), or the
        constant theta (prismatic).
    joint : {"revolute", "prismatic"}
    mass : float
        [kg], >= 0.
    com : array_like, shape (3,)
        Centre of mass in the link frame [m].
    inertia : array_like, shape (3, 3), or mapping
        Inertia tensor about the centre of mass, in the link frame [kg m^2]:
        a symmetric positive semi-definite 3x3 matrix, or its entries by name,
        ``{"Ixx": ..., "Iyy": ..., "Izz": ..., "Ixy": ..., "Ixz": ..., "Iyz": ...}``
        (missing entries are 0). Six bare numbers are refused: tables disagree
        on their order.
    q_limits : (float, float), optional
        Joint limits; default unlimited.
    """

    a: float = 0.0
    alpha: float = 0.0
    d: float = 0.0
    offset: float = 0.0
    joint: str = "revolute"
    mass: float = 0.0
    com: Any = field(default=(0.0, 0.0, 0.0))
    inertia: Any = field(default=((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    q_limits: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for name in ("a", "alpha", "d", "offset"):
            object.__setattr__(self, name, check_finite_scalar(getattr(self, name), name))
        if self.joint not in ("revolute", "prismatic"):
            raise ValueError(f"joint: expected 'revolute' or 'prismatic', got {self.joint!r}")
        object.__setattr__(self, "mass", check_finite_scalar(self.mass, "mass", nonnegative=True))
        com = check_vector(self.com, "com", 3)
        com.setflags(write=False)
        object.__setattr__(self, "com", com)
        inertia = self.inertia
        if isinstance(inertia, Mapping):
            unknown = sorted(set(inertia) - set(_INERTIA_FIELDS))
            if unknown:
                raise ValueError(f"inertia: unknown entries {unknown}; expected some of {list(_INERTIA_FIELDS)}")
            i = {k: check_finite_scalar(inertia.get(k, 0.0), f"inertia[{k!r}]") for k in _INERTIA_FIELDS}
            inertia = [[i["Ixx"], i["Ixy"], i["Ixz"]], [i["Ixy"], i["Iyy"], i["Iyz"]], [i["Ixz"], i["Iyz"], i["Izz"]]]
        elif np.shape(inertia) == (6,):
            raise ValueError(
                "inertia: six numbers are ambiguous (Corke's tables list Ixx, Iyy, Izz, Ixy, Iyz, Ixz; the "
                "parameter vector Ixx, Ixy, Iyy, Ixz, Iyz, Izz): give a 3x3 tensor or a mapping such as "
                "{'Ixx': ..., 'Iyy': ..., 'Izz': ..., 'Ixy': 0, 'Ixz': 0, 'Iyz': 0}"
            )
        inertia = check_matrix(inertia, "inertia", (3, 3))
        if not np.allclose(inertia, inertia.T, rtol=0, atol=1e-12 * max(1.0, np.abs(inertia).max())):
            raise ValueError(f"inertia: expected a symmetric 3x3 tensor, got {inertia.tolist()}")
        eig = np.linalg.eigvalsh(inertia)
        if eig.min() < -_INERTIA_TOL * max(1.0, np.abs(eig).max()):
            raise ValueError(
                f"inertia: expected a positive semi-definite tensor, got eigenvalues {eig.tolist()}"
            )
        inertia.setflags(write=False)
        object.__setattr__(self, "inertia", inertia)
        if self.q_limits is not None:
            if np.shape(self.q_limits) != (2,):
                raise ValueError(f"q_limits: expected (lower, upper), got {self.q_limits!r}")
            lo, hi = (check_finite_scalar(x, "q_limits") for x in self.q_limits)
            if not lo < hi:
                raise ValueError(f"q_limits: expected (lower, upper) with lower < upper, got {self.q_limits}")
            object.__setattr__(self, "q_limits", (lo, hi))


# an unknown field name is a ValueError naming it, as everywhere in torquelab
DHLink.__init__ = strict_kwargs(DHLink.__init__)  # type: ignore[method-assign]


def _rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _se3(R: np.ndarray | None = None, p: Any = (0.0, 0.0, 0.0)) -> pin.SE3:
    return pin.SE3(np.eye(3) if R is None else R, np.asarray(p, dtype=float))


def _as_link(row: Any, k: int, table: str = "links") -> DHLink:
    """Row ``k`` of a DH table as a DHLink (from a DHLink or a mapping of its fields)."""
    if isinstance(row, DHLink):
        return row
    if isinstance(row, Mapping):
        try:
            return DHLink(**row)
        except TypeError as exc:
            raise ValueError(f"{table}[{k}]: {exc}") from None
        except ValueError as exc:
            raise ValueError(f"{table}[{k}].{exc}") from None
    raise ValueError(f"{table}[{k}]: expected a DHLink or a mapping of its fields, got {type(row).__name__}")


def as_dh_links(links: Any, name: str = "links") -> list[DHLink]:
    """A DH table as a list of :class:`DHLink` (rows given as DHLink or mappings of its fields).

    The one parser of DH tables, shared by :func:`from_dh` and
    ``torquelab.symbolic.lagrange``.

    Parameters
    ----------
    links : sequence of DHLink or mapping, length n >= 1
    name : str
        The argument's name in error messages.

    Returns
    -------
    list of DHLink
    """
    if isinstance(links, (str, bytes)) or not isinstance(links, Sequence) or len(links) == 0:
        raise ValueError(f"{name}: expected a non-empty sequence of DHLink rows, got {links!r}")
    return [_as_link(row, k, name) for k, row in enumerate(links)]


def _check_transform(value: Any, name: str) -> pin.SE3:
    T = check_matrix(value, name, (4, 4))
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0 or not np.allclose(T[3], [0, 0, 0, 1]):
        raise ValueError(f"{name}: expected a homogeneous transform (rotation, translation, last row 0 0 0 1)")
    return pin.SE3(R.copy(), T[:3, 3].copy())


@strict_kwargs
def from_dh(
    links: Sequence[Any],
    *,
    convention: str = "standard",
    gravity: Any = (0.0, 0.0, -9.81),
    actuators: Sequence[Actuator] | None = None,
    joint_viscous: Any = None,
    joint_coulomb: Any = None,
    base: Any = None,
    tool: Any = None,
    name: str = "dh_robot",
    poses: Mapping[str, Any] | None = None,
) -> Robot:
    """Build a :class:`Robot` from a DH table.

    Parameters
    ----------
    links : sequence of DHLink (or mappings of DHLink fields), length n
    convention : {"standard", "modified"}
    gravity : array_like, shape (3,)
        Gravity acceleration in the world (base) frame [m/s^2].
    actuators : sequence of Actuator, length n, optional
    joint_viscous, joint_coulomb : array_like, shape (n,), optional
        Joint-side viscous [N m s/rad] and Coulomb [N m] friction.
    base : array_like, shape (4, 4), optional
        Pose of the DH base frame {0} in the world frame.
    tool : array_like, shape (4, 4), optional
        Pose of the tool frame in the last link frame. The robot's frames are
        ``base``, ``link1`` ... ``linkn`` and ``tool``.
    name : str
    poses : mapping of str to array_like (n,), optional

    Returns
    -------
    Robot

    Raises
    ------
    ValueError
        For a bad row or option, more than 200 rows, or a mass matrix at the
        zero configuration that is not finite or has entries above 1e12
        (e.g. a 1e300 kg link), is not positive definite (e.g. every link
        massless) or is so ill-conditioned (condition number above 1e12)
        that forward dynamics would be meaningless.
    """
    if convention not in ("standard", "modified"):
        raise ValueError(f"convention: expected 'standard' or 'modified', got {convention!r}")
    rows = as_dh_links(links)
    if len(rows) > MAX_JOINTS:
        raise ValueError(f"links: expected at most {MAX_JOINTS} rows (joints), got {len(rows)}; "
                         "torquelab models serial manipulators, and Pinocchio's scratch memory grows about as n^3")
    if not isinstance(name, str):
        raise ValueError(f"name: expected a str, got {type(name).__name__}")
    g = check_vector(gravity, "gravity", 3)
    base_T = _se3() if base is None else _check_transform(base, "base")
    tool_T = _se3() if tool is None else _check_transform(tool, "tool")

    model = pin.Model()
    model.name = name
    model.gravity = pin.Motion(g, np.zeros(3))
    model.addFrame(pin.Frame("base", 0, 0, base_T, pin.FrameType.OP_FRAME))

    parent = 0
    after_previous = base_T  # fixed transform from the parent joint frame to this joint's frame
    for k, row in enumerate(rows, start=1):
        revolute = row.joint == "revolute"
        if convention == "standard":
            # joint frame = link frame {k-1} rotated by theta (revolute) or
            # translated by d (prismatic) about/along z_{k-1}
            if revolute:
                placement = after_previous * _se3(_rot_z(row.offset))
                link_in_joint = _se3(p=(0.0, 0.0, row.d)) * _se3(p=(row.a, 0.0, 0.0)) * _se3(_rot_x(row.alpha))
            else:
                placement = after_previous * _se3(_rot_z(row.offset)) * _se3(p=(0.0, 0.0, row.d))
                link_in_joint = _se3(p=(row.a, 0.0, 0.0)) * _se3(_rot_x(row.alpha))
        else:
            pre = after_previous * _se3(_rot_x(row.alpha)) * _se3(p=(row.a, 0.0, 0.0))
            if revolute:
                placement = pre * _se3(p=(0.0, 0.0, row.d)) * _se3(_rot_z(row.offset))
            else:
                placement = pre * _se3(_rot_z(row.offset)) * _se3(p=(0.0, 0.0, row.d))
            link_in_joint = _se3()
        joint_model = pin.JointModelRZ() if revolute else pin.JointModelPZ()
        lo, hi = row.q_limits if row.q_limits is not None else (-np.inf, np.inf)
        jid = model.addJoint(
            parent,
            joint_model,
            placement,
            f"joint{k}",
            np.array([np.inf]),
            np.array([np.inf]),
            np.array([lo]),
            np.array([hi]),
        )
        inertia = pin.Inertia(row.mass, row.com.copy(), row.inertia.copy())
        model.appendBodyToJoint(jid, link_in_joint.act(inertia), pin.SE3.Identity())
        model.addFrame(pin.Frame(f"link{k}", jid, 0, link_in_joint, pin.FrameType.OP_FRAME))
        parent = jid
        after_previous = link_in_joint
    model.addFrame(pin.Frame("tool", parent, 0, after_previous * tool_T, pin.FrameType.OP_FRAME))
    robot = Robot(
        model,
        name=name,
        actuators=actuators,
        joint_viscous=joint_viscous,
        joint_coulomb=joint_coulomb,
        tool_frame="tool",
        poses=poses,
    )
    check_mass_matrix(robot, "links")
    set_source(robot, {"dh": rows, "options": {
        "convention": convention, "gravity": g, "actuators": actuators, "joint_viscous": joint_viscous,
        "joint_coulomb": joint_coulomb, "base": base, "tool": tool, "name": name, "poses": poses}})
    return robot
