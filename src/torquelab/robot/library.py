"""The built-in robots: ``names()`` and ``load(name, **options)``.

=========  ===================================================================
planar2    Spong's planar elbow arm in a vertical plane (closed-form M, C, g)
pendulum   a 1-DOF rod pendulum in a vertical plane, optionally with a motor
puma560    Unimation Puma 560, Armstrong-Khatib-Burdick parameters as in
           Corke's Robotics Toolbox (standard DH), motors and gears included
panda      Franka Emika Panda, 7 arm joints, fingers locked (example-robot-data),
           with its URDF's torque and speed limits and joint damping
ur5        Universal Robots UR5 (example-robot-data), with its URDF's limits
=========  ===================================================================
"""

from __future__ import annotations

import importlib.metadata
import inspect
import os
from collections.abc import Callable
from math import pi

import numpy as np

from .._validation import close_match, strict_kwargs
from ._actuator import Actuator
from ._dh import DHLink, from_dh
from ._robot import Robot
from ._urdf import from_urdf
from ._spec import set_source

__all__ = ["names", "load", "example_robot_data_dir", "urdf_file"]

G = 9.81  # m/s^2, the gravity every built-in robot uses


def _flag(value, name: str) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}: expected True or False, got {value!r}")
    return bool(value)


def _rod_inertia(mass: float, length: float) -> np.ndarray:
    """Inertia about the centre of a thin rod along its frame's x axis.

    The axial moment is zero, so the tensor is positive semi-definite; only
    Izz = m l^2 / 12 acts for motion in the x-y plane.
    """
    i = mass * length**2 / 12.0
    return np.diag([0.0, i, i])


@strict_kwargs
def planar2(*, actuators: bool = False) -> Robot:
    """Spong's two-link planar elbow arm.

    Vertical x-y plane, gravity 9.81 m/s^2 along -y, joint angles measured
    from the x axis (q2 relative to link 1); m1 = m2 = 1 kg, l1 = l2 = 1 m,
    lc1 = lc2 = 0.5 m, I1 = I2 = 1/12 kg m^2 about the centres of mass.

    Parameters
    ----------
    actuators : bool
        Add a small geared DC motor to each joint (default: no motors, as in
        the book's closed form).
    """
    links = [
        DHLink(a=1.0, mass=1.0, com=(-0.5, 0.0, 0.0), inertia=_rod_inertia(1.0, 1.0)),
        DHLink(a=1.0, mass=1.0, com=(-0.5, 0.0, 0.0), inertia=_rod_inertia(1.0, 1.0)),
    ]
    motors = [_small_motor(), _small_motor()] if _flag(actuators, "actuators") else None
    return from_dh(
        links,
        gravity=(0.0, -G, 0.0),
        actuators=motors,
        name="planar2",
        poses={"zero": [0.0, 0.0], "down": [-pi / 2, 0.0], "up": [pi / 2, 0.0]},
    )


def _small_motor() -> Actuator:
    """A generic small geared DC motor (illustrative values, not a product)."""
    return Actuator(J_m=1e-5, B_m=1e-5, K_m=0.05, K_b=0.05, R=1.0, r=50.0, V_max=24.0)


@strict_kwargs
def pendulum(*, actuators: bool = False) -> Robot:
    """A rod pendulum: m = 1 kg, l = 1 m, lc = 0.5 m, I = 1/12 kg m^2 about its centre.

    Vertical x-y plane, gravity along -y, q measured from the x axis, so it
    hangs at rest at q = -pi/2.

    Parameters
    ----------
    actuators : bool
        Drive it with a small geared DC motor.
    """
    return from_dh(
        [DHLink(a=1.0, mass=1.0, com=(-0.5, 0.0, 0.0), inertia=_rod_inertia(1.0, 1.0))],
        gravity=(0.0, -G, 0.0),
        actuators=[_small_motor()] if _flag(actuators, "actuators") else None,
        name="pendulum",
        poses={"down": [-pi / 2], "up": [pi / 2], "zero": [0.0]},
    )


# Puma 560: link parameters from Armstrong, Khatib & Burdick (1986) as
# corrected in Corke & Armstrong-Helouvry (1994), in the form of Corke's
# Robotics Toolbox for Python, models/DH/Puma560.py (standard DH, pedestal
# height d1 = 26.45 in). Motor inertia J_m, motor-side viscous friction B_m
# and gear ratio G (= our r, signed) from the same file.
_INCH = 0.0254
_PUMA_LINKS = (
    # d, a, alpha, mass, com, (Ixx, Iyy, Izz, Ixy, Iyz, Ixz), (qmin, qmax) deg
    (26.45 * _INCH, 0.0, pi / 2, 0.0, (0.0, 0.0, 0.0), (0.0, 0.35, 0.0, 0, 0, 0), (-160, 160)),
    (0.0, 0.4318, 0.0, 17.4, (-0.3638, 0.006, 0.2275), (0.13, 0.524, 0.539, 0, 0, 0), (-45, 225)),
    (0.15005, 0.0203, -pi / 2, 4.8, (-0.0203, -0.0141, 0.070), (0.066, 0.086, 0.0125, 0, 0, 0), (-225, 45)),
    (0.4318, 0.0, pi / 2, 0.82, (0.0, 0.019, 0.0), (1.8e-3, 1.3e-3, 1.8e-3, 0, 0, 0), (-110, 170)),
    (0.0, 0.0, -pi / 2, 0.34, (0.0, 0.0, 0.0), (0.3e-3, 0.4e-3, 0.3e-3, 0, 0, 0), (-100, 100)),
    (0.0, 0.0, 0.0, 0.09, (0.0, 0.0, 0.032), (0.15e-3, 0.15e-3, 0.04e-3, 0, 0, 0), (-266, 266)),
)
_PUMA_MOTORS = (
    # J_m [kg m^2], B_m [N m s/rad], r
    (200e-6, 1.48e-3, -62.6111),
    (200e-6, 0.817e-3, 107.815),
    (200e-6, 1.38e-3, -53.7063),
    (33e-6, 71.2e-6, 76.0364),
    (33e-6, 82.6e-6, 71.923),
    (33e-6, 36.7e-6, 76.686),
)
# Electrical constants. K_m = 0.228 N m/A is the Puma joint-2 motor in Corke,
# "Robotics, Vision and Control" (the joint-control chapter), used here for
# joints 1-3; K_b = K_m holds in SI units for a permanent-magnet DC motor.
# The armature resistances, the wrist motors' K_m and the voltage limit are
# representative values chosen for this library (no published Puma source
# was at hand); they only scale the voltage map and the back-emf damping.
_PUMA_KM = (0.228, 0.228, 0.228, 0.0759, 0.0759, 0.0759)
_PUMA_R = (2.1, 2.1, 2.1, 6.7, 6.7, 6.7)
_PUMA_VMAX = 40.0


@strict_kwargs
def puma560(*, actuators: bool = True) -> Robot:
    """The Unimation Puma 560 (standard DH, as in Corke's toolbox).

    Poses ``qz``, ``qr`` (ready, arm up), ``qs`` (stretched along x) and
    ``qn`` (nominal, non-singular) are in ``robot.poses``. With
    ``actuators=True`` (default) M includes the reflected rotor inertias
    r^2 J_m and B the motors' reflected viscous and back-emf damping, so
    ``mass_matrix`` equals Corke's ``inertia``; ``actuators=False`` gives the
    bare arm. Coulomb friction is not modelled.

    Parameters
    ----------
    actuators : bool
    """
    deg = pi / 180
    links = [
        DHLink(d=d, a=a, alpha=alpha, mass=m, com=com, inertia=dict(zip(("Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Ixz"), inertia)),
               q_limits=(lo * deg, hi * deg))
        for d, a, alpha, m, com, inertia, (lo, hi) in _PUMA_LINKS
    ]
    motors = None
    if _flag(actuators, "actuators"):
        motors = [
            Actuator(J_m=jm, B_m=bm, K_m=km, K_b=km, R=res, r=r, V_max=_PUMA_VMAX)
            for (jm, bm, r), km, res in zip(_PUMA_MOTORS, _PUMA_KM, _PUMA_R)
        ]
    poses = {
        "qz": np.zeros(6),
        "qr": [0.0, pi / 2, -pi / 2, 0.0, 0.0, 0.0],
        "qs": [0.0, 0.0, -pi / 2, 0.0, 0.0, 0.0],
        "qn": [0.0, pi / 4, -pi, 0.0, pi / 4, 0.0],
    }
    return from_dh(links, actuators=motors, name="puma560", poses=poses)


def example_robot_data_dir() -> str:
    """The folder of robot descriptions that the PyPI package example-robot-data installs."""
    dist = importlib.metadata.distribution("example-robot-data")
    path = os.fspath(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))
    if not os.path.isdir(path):
        raise FileNotFoundError(f"example-robot-data is installed but its robots folder is missing: {path}")
    return path


@strict_kwargs
def panda(*, limits: bool = True, friction: bool = True) -> Robot:
    """Franka Emika Panda: 7 arm joints, the two finger joints locked closed (0 m).

    As its URDF says (example-robot-data's ``panda.urdf``): torque limits
    87, 87, 87, 87, 12, 12, 12 N m, speed limits 2.175 (joints 1-4) and
    2.61 rad/s (5-7), joint damping 0.003 N m s/rad, no Coulomb friction.

    Parameters
    ----------
    limits : bool
        Keep the URDF's effort and velocity limits (default); False: none.
    friction : bool
        Keep the URDF's joint damping (default); False: the bare rigid bodies.
    """
    path, locked = urdf_file("panda")
    return from_urdf(
        path,
        locked_joints=locked,
        limits=limits,
        friction=friction,
        tool_frame="panda_hand",
        name="panda",
        poses={
            "zero": np.zeros(7),
            "ready": [0.0, -pi / 4, 0.0, -3 * pi / 4, 0.0, pi / 2, pi / 4],
        },
    )


@strict_kwargs
def ur5(*, limits: bool = True, friction: bool = True) -> Robot:
    """Universal Robots UR5 (6 joints), tool frame ``tool0``.

    As its URDF says (example-robot-data's ``ur5_robot.urdf``): torque limits
    150, 150, 150, 28, 28, 28 N m, speed limits 3.15 (joints 1-3) and 3.2
    rad/s (4-6); its damping and friction are 0.

    Parameters
    ----------
    limits : bool
        Keep the URDF's effort and velocity limits (default); False: none.
    friction : bool
        Keep the URDF's joint damping and friction (default, zero for this file).
    """
    path, _ = urdf_file("ur5")
    return from_urdf(
        path,
        limits=limits,
        friction=friction,
        tool_frame="tool0",
        name="ur5",
        poses={"zero": np.zeros(6), "home": [0.0, -pi / 2, pi / 2, -pi / 2, -pi / 2, 0.0]},
    )


# the built-in robots that come from a URDF file: (its path in example-robot-data, the joints locked)
_URDF_FILES = {
    "panda": (("panda_description", "urdf", "panda.urdf"), {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}),
    "ur5": (("ur_description", "urdf", "ur5_robot.urdf"), {}),
}


def urdf_file(name: str) -> tuple[str, dict[str, float]] | None:
    """The URDF file a built-in robot is built from, and the joints it locks; None for a DH robot.

    The file's ``package://`` mesh paths resolve against the folder two
    above :func:`example_robot_data_dir` (the ``share`` folder).

    Parameters
    ----------
    name : str
        One of :func:`names`.

    Returns
    -------
    (str, dict of str to float) or None
        The file's absolute path and ``{joint name: locked position}``.
    """
    _builder(name)
    if name not in _URDF_FILES:
        return None
    parts, locked = _URDF_FILES[name]
    return os.path.join(example_robot_data_dir(), *parts), dict(locked)


_BUILDERS: dict[str, Callable[..., Robot]] = {
    "planar2": planar2,
    "pendulum": pendulum,
    "puma560": puma560,
    "panda": panda,
    "ur5": ur5,
}


def names() -> list[str]:
    """The names :func:`load` accepts."""
    return sorted(_BUILDERS)


def options(name: str) -> dict[str, object]:
    """The keyword options of one built-in robot and their defaults.

    Parameters
    ----------
    name : str
        One of :func:`names`.
    """
    builder = _builder(name)
    return {p.name: p.default for p in inspect.signature(builder).parameters.values()}


def _builder(name: str) -> Callable[..., Robot]:
    if not isinstance(name, str) or name not in _BUILDERS:
        raise ValueError(f"name: expected one of {names()}, got {name!r}{close_match(name, names())}")
    return _BUILDERS[name]


def load(name: str, **options) -> Robot:
    """Build a built-in robot.

    Parameters
    ----------
    name : str
        One of :func:`names`.
    **options : keyword arguments
        The robot's own options, e.g. ``load("puma560", actuators=False)``
        (see :func:`options`).

    Returns
    -------
    Robot
    """
    robot = _builder(name)(**options)
    set_source(robot, {"library": name, "options": options})
    return robot
