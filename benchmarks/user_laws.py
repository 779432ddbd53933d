"""The benchmark's two laws written as a user would, in a file outside the package (torquelab.control.CompiledLaw).

Computed torque and PD + gravity, the same formulas as the built-in laws, so
their runs are checked against the bare loop's trajectory like every figure.
"""

import numba
import numpy as np

import torquelab as tl
from torquelab.robot.compiled import gravity, inverse, scratch


@numba.njit(cache=True)
def user_computed_torque_step(t, q, qd, ref, z, p, K, u, z_out):
    kp, kd = p
    a = scratch(K)[0]
    for j in range(q.shape[0]):
        a[j] = ref[2, j] - kp[j] * (q[j] - ref[0, j]) - kd[j] * (qd[j] - ref[1, j])
    inverse(K, q, qd, a, u)


@numba.njit(cache=True)
def user_pd_gravity_step(t, q, qd, ref, z, p, K, u, z_out):
    kp, kd = p
    g = scratch(K)[0]
    gravity(K, q, g)
    for j in range(q.shape[0]):
        u[j] = -kp[j] * (q[j] - ref[0, j]) - kd[j] * (qd[j] - ref[1, j]) + g[j]


class _Gains(tl.control.CompiledLaw):
    def __init__(self, model, kp, kd):
        self.model, self.n = model, model.n
        self.kp = np.ascontiguousarray(np.broadcast_to(kp, (model.n,)), dtype=float)
        self.kd = np.ascontiguousarray(np.broadcast_to(kd, (model.n,)), dtype=float)

    def parameters(self, n):
        return (self.kp, self.kd)


class UserComputedTorque(_Gains):
    step = user_computed_torque_step


class UserPDGravity(_Gains):
    step = user_pd_gravity_step


class PythonComputedTorque(tl.control.Controller):
    """Computed torque as a law of Python's own (numpy and robot.kernel()): what the general loop runs."""

    def __init__(self, model, kp, kd):
        self.n, self.n_states = model.n, 0
        self.kp, self.kd, self._k = np.asarray(kp, dtype=float), np.asarray(kd, dtype=float), model.kernel()

    def controller(self, t, q, qd, ref, z):
        return self._k.inverse(q, qd, ref.qdd - self.kp * (q - ref.q) - self.kd * (qd - ref.qd)), np.zeros(0)


class PythonPDGravity(PythonComputedTorque):
    """PD + gravity as a law of Python's own."""

    def controller(self, t, q, qd, ref, z):
        return -self.kp * (q - ref.q) - self.kd * (qd - ref.qd) + self._k.gravity(q), np.zeros(0)
