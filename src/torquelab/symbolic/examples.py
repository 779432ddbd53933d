"""The lecture's systems as built-in examples.

* :func:`working_example`: ``x1' = x1 x2``, ``x2' = -x1 + u``, ``y = x1``;
* :func:`nonworking_example`: ``x1' = x1 x2``, ``x2' = x2 + u``, ``y = x1``;
* :func:`planar_arm`: the rigid 2-link planar arm ``M qdd + C qd + g = u``
  (from :func:`torquelab.symbolic.lagrange`), whose input-output
  linearization with output q is computed torque;
* :func:`flexible_joint`: Spong's single-link flexible joint (relative
  degree 4 with the link angle as output: input-state linearizable).

Each returns a :class:`ControlAffineSystem`; nothing about their
linearization is stored here, it is all derived.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .._validation import check_finite_scalar, strict_kwargs
from ..robot import DHLink
from ._lagrange import lagrange
from ._system import ControlAffineSystem

__all__ = ["working_example", "nonworking_example", "planar_arm", "flexible_joint", "manipulator", "names", "load"]


def working_example() -> ControlAffineSystem:
    """The lecture's "working" example: ``x1' = x1 x2, x2' = -x1 + u, y = x1``."""
    return ControlAffineSystem.from_strings(
        states=["x1", "x2"], inputs=["u"], f=["x1*x2", "-x1"], g=["0", "1"], h=["x1"], name="working_example"
    )


def nonworking_example() -> ControlAffineSystem:
    """The lecture's "non-working" example: ``x1' = x1 x2, x2' = x2 + u, y = x1``."""
    return ControlAffineSystem.from_strings(
        states=["x1", "x2"], inputs=["u"], f=["x1*x2", "x2"], g=["0", "1"], h=["x1"], name="nonworking_example"
    )


@strict_kwargs
def flexible_joint(*, I: float = 1.0, J: float = 0.5, k: float = 2.0, MgL: float = 1.0) -> ControlAffineSystem:
    """Spong's single-link flexible-joint arm (SHV, feedback linearization chapter).

    ``I q1'' + MgL sin q1 + k (q1 - q2) = 0``, ``J q2'' - k (q1 - q2) = u``;
    states ``x = (q1, q1', q2, q2')``, output the link angle ``q1``.

    Parameters
    ----------
    I, J : float
        Link and motor inertia [kg m^2], > 0.
    k : float
        Joint stiffness [N m/rad], > 0.
    MgL : float
        Gravity moment [N m], > 0.
    """
    values = {name: check_finite_scalar(v, name, positive=True) for name, v in (("I", I), ("J", J), ("k", k), ("MgL", MgL))}
    return ControlAffineSystem.from_strings(
        states=["x1", "x2", "x3", "x4"],
        inputs=["u"],
        f=["x2", "-MgL/I*sin(x1) - k/I*(x1 - x3)", "x4", "k/J*(x1 - x3)"],
        g=["0", "0", "0", "1/J"],
        h=["x1"],
        params=values,
        name="flexible_joint",
    )


@strict_kwargs
def manipulator(
    dh_table: Sequence[Any], *, convention: str = "standard", gravity: Any = (0.0, 0.0, -9.81), name: str = "manipulator"
) -> ControlAffineSystem:
    """A rigid arm ``D qdd + C qd + g = u`` (1-3 joints: the exact path) as a control-affine system with output q."""
    return lagrange(dh_table, convention=convention, gravity=gravity).as_system(name=name)


@strict_kwargs
def planar_arm(
    *, l1: float = 1.0, l2: float = 1.0, m1: float = 1.0, m2: float = 1.0, g: float = 9.81
) -> ControlAffineSystem:
    """The 2-link planar arm in a vertical plane (uniform rods, gravity along -y).

    Standard DH ``a_i = l_i``, ``alpha_i = 0``; each link's centre of mass
    is at its middle, ``(-l_i/2, 0, 0)`` in its (far-end) frame, with the
    rod's inertia ``m l^2 / 12`` about the z axis.
    """
    links = []
    for label, l_, m_ in (("1", l1, m1), ("2", l2, m2)):
        l_ = check_finite_scalar(l_, f"l{label}", positive=True)
        m_ = check_finite_scalar(m_, f"m{label}", positive=True)
        izz = m_ * l_**2 / 12
        links.append(DHLink(a=l_, mass=m_, com=(-l_ / 2, 0.0, 0.0), inertia=((0, 0, 0), (0, izz, 0), (0, 0, izz))))
    g = check_finite_scalar(g, "g", nonnegative=True)
    return manipulator(links, gravity=(0.0, -g, 0.0), name="planar_arm")


_BUILDERS = {
    "working": working_example,
    "nonworking": nonworking_example,
    "flexible_joint": flexible_joint,
    "planar_arm": planar_arm,
}


def names() -> list[str]:
    """Names of the built-in examples."""
    return list(_BUILDERS)


def load(name: str) -> ControlAffineSystem:
    """A built-in example by name (see :func:`names`)."""
    if name not in _BUILDERS:
        raise ValueError(f"name: expected one of {names()}, got {name!r}")
    return _BUILDERS[name]()
