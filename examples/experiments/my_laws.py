"""A law of one's own, named in an experiment file: ``controller: {name: "my_laws:SaturatedPDGravity", ...}``.

``torquelab run puma560_saturated_pd.yaml`` finds this file beside the
experiment and imports it (which runs this code: only a file you trust belongs
here), then runs the law on the compiled loop like a built-in one; the run's
folder keeps a copy, so its ``experiment.yaml`` reruns the run. The law is a
:class:`torquelab.control.CompiledLaw`: one numba ``step`` that is also its
Python ``controller`` (see ``examples/compiled_law.py``).
"""

import numba
import numpy as np

import torquelab as tl
from torquelab.robot.compiled import gravity


@numba.njit(cache=True)
def saturated_pd_step(t, q, qd, ref, z, p, K, u, z_out):
    kp, kd, e_max = p
    gravity(K, q, u)  # g(q) of the law's own model
    for j in range(q.shape[0]):
        e = min(max(q[j] - ref[0, j], -e_max[j]), e_max[j])
        u[j] -= kp[j] * e + kd[j] * (qd[j] - ref[1, j])


class SaturatedPDGravity(tl.control.CompiledLaw):
    """u = g(q) - Kp sat(e) - Kd edot, e clipped to +-e_max: a large step asks at most Kp e_max of torque.

    With exact gravity compensation a setpoint is still reached from anywhere (the clipped
    spring is a bounded, monotone function of e: the Lyapunov function is the kinetic energy
    plus the integral of Kp sat(e)).
    """

    step = saturated_pd_step

    def __init__(self, model, kp, kd, e_max):
        self.model, self.n = model, model.n
        self.kp, self.kd, self.e_max = (np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=float), (model.n,)))
                                        for x in (kp, kd, e_max))

    def parameters(self, n):
        return (self.kp, self.kd, self.e_max)
