"""The arm picked up something: identify a physically consistent Puma 560 from one exciting run.

    python examples/identify_puma_payload.py [OUTPUT_DIR]

The plant is Corke's Puma 560 carrying 2.5 kg at the tool. Computed torque on
the nominal model (no payload) follows a Fourier reference for a few seconds;
``analysis.identify`` then fits the base parameters by least squares and, as
an SDP, the physical robot that fits the run best (every link's pseudo-inertia
positive semi-definite, armature, damping and Coulomb >= 0). It prints what
the least squares alone would have given (Corke's links 1 and 3 are not
physical as published, and least squares knows nothing of physics), how far
that estimate is from the physical set, and how well the nominal model and the
identified robot predict the plant's torques on fresh random states. Writes
the log as CSV (``torquelab identify`` reads it) and a figure of the
prediction errors.
"""

import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

import torquelab as tl
from torquelab import analysis as A
from torquelab import control as C

T_FINAL = 4.0  # s of excitation
PERIOD = 1e-3  # s: control period
STATES = 100  # fresh random states for the prediction check


def prediction_errors(plant, model, states):
    """Per state, |tau_model - tau_plant| / |tau_plant|."""
    return np.array([np.linalg.norm(model.inverse_dynamics(*s) - plant.inverse_dynamics(*s))
                     / np.linalg.norm(plant.inverse_dynamics(*s)) for s in states])


def main(out: Path) -> None:
    nominal = tl.robots.load("puma560")
    plant = nominal.with_payload(2.5)
    ref = tl.trajectory.fourier(np.zeros(6), 0.6, qd_max=1.5, qdd_max=4.0, seed=1, base_frequency=0.3, harmonics=4)
    r0 = ref(0.0)
    res = tl.simulate(plant, C.ComputedTorque(nominal, 100, 20), ref, t_final=T_FINAL, q0=r0.q, qd0=r0.qd,
                      control_period=PERIOD)
    fit = A.identify(nominal, res)
    print(f"puma560 + 2.5 kg, {T_FINAL:g} s of a Fourier reference under computed torque on the nominal model")
    print(f"{fit.base_parameters.size} base parameters from {fit.n_samples} samples, cond(W) = "
          f"{fit.condition_number:.3g}")
    print(f"links of the nominal model that are not physical as published: {', '.join(fit.unphysical_prior_links)}")
    print(f"least squares: relative residual {fit.unconstrained_relative_residual:.3g}; physical: "
          f"{'yes' if fit.unconstrained_physical else 'no'}")
    print(f"physical fit (SDP, {fit.solver_status}): relative residual {fit.relative_residual:.3g}, "
          f"{fit.physical_distance:.3g} standard errors from least squares")
    rng = np.random.default_rng(0)
    states = [(rng.uniform(-np.pi, np.pi, 6), rng.normal(size=6), rng.normal(size=6)) for _ in range(STATES)]
    before, after = prediction_errors(plant, nominal, states), prediction_errors(plant, fit.robot, states)
    print(f"torque prediction on {STATES} fresh states, median relative error: nominal model {np.median(before):.3g}, "
          f"identified robot {np.median(after):.3g}")
    log = {"t": res.t}
    for kind, values in (("q", res.q), ("qd", res.qd), ("u", res.u)):
        for k, name in enumerate(plant.joint_names):
            log[f"{kind}_{name}"] = values[:, k]
    csv = out / "puma_payload_log.csv"
    pd.DataFrame(log).to_csv(csv, index=False)
    print(f"log: {csv} (torquelab identify {csv} --robot puma560 --held: each torque was held over its period)")

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    bins = np.logspace(np.log10(min(before.min(), after.min())), np.log10(max(before.max(), after.max())), 40)
    ax.hist(before, bins=bins, alpha=0.6, label="nominal model (no payload)")
    ax.hist(after, bins=bins, alpha=0.6, label="identified physical robot")
    ax.set_xscale("log")
    ax.set_xlabel("|tau_model - tau_plant| / |tau_plant| on a fresh random state")
    ax.set_ylabel("states")
    ax.legend()
    print(f"plot: {tl.plot.save_figure(fig, out / 'identify_puma_payload.png')}")


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="torquelab-"))
    out.mkdir(parents=True, exist_ok=True)
    main(out)
