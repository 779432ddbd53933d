"""My model is 30 % wrong and the arm carries an unmodelled 2.5 kg: which controller copes?

    python examples/model_mismatch.py [OUTPUT_DIR]

The plant is Corke's Puma 560 carrying a 2.5 kg payload at the tool; every
law is built on a model with up to 30 % random error in the link masses,
centres of mass and inertias (``perturbed``) that knows nothing of the
payload. Side by side on a fast periodic reference: PD + gravity and computed
torque on that model, Spong's robust inverse dynamics, the passivity-based
robust law and Slotine-Li's adaptive law. Prints a table, writes two figures
(the tracking errors; Slotine-Li's estimates of the base parameters).
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import torquelab as tl
from torquelab import control as C

T_FINAL = 2.0  # s
PERIOD = 1e-3  # s: control period
OMEGA = 12.0  # rad/s: the outer loops' bandwidth


def laws(model: tl.Robot, rho_theta: float) -> dict:
    m_diag = np.diag(model.mass_matrix(model.poses["qn"]))
    return {
        "PD + gravity": C.PDGravity(model, m_diag * OMEGA**2, m_diag * 2 * OMEGA),
        "computed torque": C.ComputedTorque.from_bandwidth(model, OMEGA),
        "robust inverse dynamics": C.RobustInverseDynamics(model, kp=OMEGA**2, kd=2 * OMEGA, rho=50.0, epsilon=0.02),
        "passivity robust": C.PassivityBasedRobust(model, lam=OMEGA, kd=m_diag * 2 * OMEGA, rho=rho_theta,
                                                   epsilon=0.5),
        "Slotine-Li": C.SlotineLi(model, lam=OMEGA, kd=m_diag * 2 * OMEGA, gamma=0.2),
    }


def figures(runs: dict, estimate: np.ndarray, truth: np.ndarray, t: np.ndarray):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 7.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 2, sharex=True).ravel()
    for label, res in runs.items():
        for i, ax in enumerate(axes):
            ax.plot(res.t, np.degrees(res.error[:, i]), label=label)
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"e{i + 1} [deg]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize="small")
    fig.suptitle("puma560 + unmodelled 2.5 kg payload, model with up to 30 % error")
    est = Figure(figsize=(8.0, 4.0), layout="constrained")
    FigureCanvasAgg(est)
    ax = est.subplots()
    scale = np.maximum(np.abs(truth), 1e-3 * np.abs(truth).max())
    ax.plot(t, np.linalg.norm((estimate - truth) / scale, axis=1) / np.sqrt(truth.size))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("rms relative error of P theta_hat")
    ax.set_title("Slotine-Li: base-parameter estimate against the truth (payload included)")
    ax.grid(True, alpha=0.3)
    return fig, est


def main(out: Path) -> None:
    nominal = tl.robots.load("puma560")
    plant = nominal.with_payload(2.5, com=(0.0, 0.0, 0.05))
    model = nominal.perturbed(0.3, seed=0)
    q0 = np.asarray(nominal.poses["qn"], dtype=float)
    ref = tl.trajectory.sinusoid([0.5, 0.4, 0.5, 0.6, 0.5, 0.6], [0.3, 0.35, 0.4, 0.45, 0.5, 0.55], offset=q0)
    r0 = ref(0.0)
    rho_theta = float(np.linalg.norm(model.parameters - plant.parameters))  # known here: the truth is simulated
    runs = {label: tl.simulate(plant, law, ref, t_final=T_FINAL, q0=r0.q, qd0=r0.qd, control_period=PERIOD)
            for label, law in laws(model, rho_theta).items()}
    print(f"puma560 + 2.5 kg payload, model perturbed by up to 30 %, {T_FINAL:g} s at {1e3 * PERIOD:g} ms; "
          "errors over all joints:")
    print(f"{'law':26s} {'max |e| [deg]':>14s} {'rms e [deg]':>12s} {'last-second max |e| [deg]':>26s} "
          f"{'peak |u| [N m]':>15s} {'ok':>4s}")
    late = slice(-int(1.0 / PERIOD), None)
    for label, res in runs.items():
        print(f"{label:26s} {np.degrees(res.max_error.max()):>14.4f} {np.degrees(res.rms_error.max()):>12.4f} "
              f"{np.degrees(np.abs(res.error[late]).max()):>26.4f} {np.abs(res.u).max():>15.1f} "
              f"{str(res.success):>4s}")
    base = plant.base_parameters()
    sl = runs["Slotine-Li"]
    err0, err1 = (np.linalg.norm((sl.theta_hat[k] - plant.parameters) @ base.P.T) for k in (0, -1))
    print(f"Slotine-Li: |P (theta_hat - theta)| from {err0:.3g} to {err1:.3g} in {T_FINAL:g} s "
          "(only the base combinations can converge, and only under a persistently exciting reference)")
    fig, est = figures(runs, sl.theta_hat @ base.P.T, base.values(plant.parameters), sl.t)
    for figure, name in ((fig, "model_mismatch.png"), (est, "model_mismatch_estimates.png")):
        print(f"plot: {tl.plot.save_figure(figure, out / name)}")


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="torquelab-"))
    out.mkdir(parents=True, exist_ok=True)
    main(out)
