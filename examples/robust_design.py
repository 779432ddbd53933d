"""Robust gains from what you know about the model's error, not by trial: rho and epsilon from an uncertainty set.

    python examples/robust_design.py

The two-link arm's links are known up to +-5 % of their mass distribution
(each link denser or lighter, its shape kept). From that set and the
reference, ``design_robust_inverse_dynamics`` finds the rho that bounds the
model's acceleration error for every plant in the set and the epsilon that
makes the ultimate bound on |[e; edot]| the 0.02 wanted;
``design_passivity_robust`` does the same for the passivity-based law. Both
are run on plants drawn from the set (vertices and random draws) next to
computed torque on the same model.
"""

import numpy as np

import torquelab as tl
from torquelab import control as C
from torquelab.robot import UncertaintySet

T_FINAL = 3.0  # s
PERIOD = 1e-4  # s: the switching ripple rho T must stay below the bound
BOUND = 0.02  # rad (and rad/s): the bound wanted on |[e; edot]|


def main() -> None:
    model = tl.robots.load("planar2")
    uncertainty = UncertaintySet.relative(model, 0.05, per="link")
    ref = tl.trajectory.sinusoid([0.5, 0.4], [1.0, 1.3], offset=[0.3, 0.5])
    robust = C.design_robust_inverse_dynamics(model, uncertainty, ref, kp=100.0, kd=20.0, error_bound=BOUND,
                                              t_final=T_FINAL, samples=150)
    passive = C.design_passivity_robust(model, uncertainty, ref, lam=10.0, kd=20.0, error_bound=BOUND,
                                        t_final=T_FINAL, samples=150)
    print(robust.text())
    print(passive.text())
    laws = {"computed torque": C.ComputedTorque(model, kp=100.0, kd=20.0),
            "robust inverse dynamics": robust.law, "passivity robust": passive.law}
    plants = [model.with_parameters(v) for v in uncertainty.vertices()] + [uncertainty.plant(seed=s) for s in range(2)]
    r0 = ref(0.0)
    print(f"\nmax |e| [rad] over {len(plants)} plants from the set (bound {BOUND:g}):")
    for label, law in laws.items():
        worst = 0.0
        for plant in plants:
            res = tl.simulate(plant, law, ref, t_final=T_FINAL, q0=r0.q, qd0=r0.qd, control_period=PERIOD)
            assert res.success, res.message
            worst = max(worst, float(np.linalg.norm(res.error, axis=1).max()))
        print(f"  {label:25s} {worst:.5f}")


if __name__ == "__main__":
    main()
