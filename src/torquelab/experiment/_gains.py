"""Default gains: what a controller named without gains gets, for a given robot.

Each law declares its own (``default_gains(model, q0, bandwidth=, damping_ratio=)``,
a classmethod; the formulas and their derivation are in
``torquelab.control._defaults``); a law without one has no default gains.
"""

from __future__ import annotations

from typing import Any

from .._validation import strict_kwargs
from ..control._defaults import KD_FLOOR

__all__ = ["default_gains", "KD_FLOOR"]


@strict_kwargs
def default_gains(name: str, model, q0, *, bandwidth: float = 10.0, damping_ratio: float = 1.0) -> dict[str, Any]:
    """The gains a law named ``name`` gets for ``model`` at ``q0`` (the law's ``default_gains``).

    Parameters
    ----------
    name : str
        A law of ``torquelab.control.available()`` that declares default gains
        (PD, PDGravity, PID, ComputedTorque, ConstantTorque and the task-space laws).
    model : Robot
        The controller's model of the robot.
    q0 : array_like, shape (n,)
        The pose whose inertia sizes the gains [rad or m].
    bandwidth : float
        Natural frequency omega [rad/s], > 0.
    damping_ratio : float
        zeta, > 0.

    Returns
    -------
    dict
        Constructor arguments (lists of floats).
    """
    from ..control import available

    cls = available().get(name) if isinstance(name, str) else None
    gains = None if cls is None else cls.default_gains(model, q0, bandwidth=bandwidth, damping_ratio=damping_ratio)
    if gains is None:
        raise ValueError(f"name: {name!r} has no default gains; give its parameters")
    return gains
