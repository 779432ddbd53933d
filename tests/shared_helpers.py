"""Small references and robots shared by the tests (independent of torquelab.trajectory)."""

import numpy as np
import pinocchio as pin

import torquelab as tl
from torquelab.trajectory import Reference


class Wave:
    """q_des = offset + a sin(w t), with its exact derivatives."""

    def __init__(self, amplitude, frequency, offset):
        self.a, self.w, self.off = (np.asarray(x, dtype=float) for x in (amplitude, frequency, offset))
        self.n = self.a.shape[0]
        self.duration = 0.0

    def __call__(self, t):
        s, c = np.sin(self.w * t), np.cos(self.w * t)
        return Reference(self.off + self.a * s, self.a * self.w * c, -self.a * self.w**2 * s)


def without_gravity(robot):
    """The same robot (bodies and actuators) with gravity switched off."""
    model = robot.pinocchio_model()
    model.gravity = pin.Motion.Zero()
    return tl.Robot(model, name=f"{robot.name}-no-gravity", actuators=robot.actuators)


# Test modules import these from here, not from conftest: a second conftest.py (tests/experiment)
# would shadow the module name 'conftest'.
ROBOT_NAMES = tuple(tl.robots.names())


def random_state(robot, rng, scale=1.0):
    """A random (q, qd, qdd) inside the joint limits where the robot has them."""
    lo, hi = robot.position_limits
    lo = np.where(np.isfinite(lo), lo, -np.pi)
    hi = np.where(np.isfinite(hi), hi, np.pi)
    q = rng.uniform(lo, hi)
    return q, scale * rng.uniform(-1, 1, robot.n), scale * rng.uniform(-1, 1, robot.n)


def as_user_law(law, n=None):
    """The same law (sized for n joints) as a user's subclass overriding ``controller`` with the parent's: simulate
    runs it on the general loop, computing the same closed loop with the same compiled step (the law's one
    definition) through Python."""
    if n is not None:
        law = law.sized(n)
    cls = type(law)

    def controller(self, t, q, qd, ref, z):
        return cls.controller(self, t, q, qd, ref, z)

    sub = type(f"User{cls.__name__}", (cls,), {"controller": controller})
    copy = sub.__new__(sub)
    copy.__dict__.update({k: v for k, v in law.__dict__.items() if k != "_bound_cache"})
    return copy
