"""Why inverse dynamics: a fast Puma 560 move tracked by PD, PD + gravity, PID and computed torque.

    python examples/why_inverse_dynamics.py [OUTPUT_DIR]

Every law gets the same bandwidth per joint (omega = 10 rad/s, critically
damped), the independent-joint laws through the mass-matrix diagonal at the
start, computed torque through ``from_bandwidth``. The decoupled laws see
everything they do not model as a disturbance: gravity, the coupling and
Coriolis torques of a fast move and, on this voltage-driven Puma, the motors'
back-emf damping B = r^2 K_b K_m / R (about 300 N m s/rad on joint 2, three
times the PD's own Kd), which slows their loops far below the nominal
bandwidth. Computed torque cancels all of it with its model, so its error
is that of the linear system e'' + K1 e' + K0 e = 0 (plus the effect of the
1 ms hold), and with a 20 % wrong model (links 20 % heavier, same motors) it
degrades gracefully, keeping a small offset where gravity is mis-modelled.
Writes a plot of the tracking errors and prints a table.
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import torquelab as tl
from torquelab.analysis import tracking_metrics

OMEGA = 10.0  # rad/s: closed-loop bandwidth of every joint
DURATION = 1.0  # s: the quintic move
T_FINAL = 1.5  # s: the move plus half a second of holding the end point


def heavier(robot: tl.Robot, factor: float) -> tl.Robot:
    """The same robot with every link's mass, first and second moments of mass scaled by factor."""
    theta = robot.parameters.copy()
    theta[: 10 * robot.n] *= factor  # per link: m, m c, inertia (motors, friction unchanged)
    return robot.with_parameters(theta)


def controllers(robot: tl.Robot) -> dict:
    m_diag = np.diag(robot.mass_matrix(robot.poses["qn"]))
    kp, kd = m_diag * OMEGA**2, m_diag * 2.0 * OMEGA
    ki = kp * OMEGA / 5.0
    return {
        "PD": tl.control.PD(kp, kd),
        "PD + gravity": tl.control.PDGravity(robot, kp, kd),
        "PID": tl.control.PID(kp, ki, kd, u_max=robot.torque_limits),
        "computed torque": tl.control.ComputedTorque.from_bandwidth(robot, OMEGA),
        "computed torque, model +20 %": tl.control.ComputedTorque.from_bandwidth(heavier(robot, 1.2), OMEGA),
    }


def error_figure(runs: dict):
    """Tracking error of every joint, one panel per joint (Agg canvas, no pyplot, no window)."""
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
        ax.axvline(DURATION, color="k", linewidth=0.6, linestyle=":")
        ax.grid(True, alpha=0.3)
    for ax in axes[-2:]:
        ax.set_xlabel("t [s]")
    axes[0].legend(fontsize="small")
    fig.suptitle(f"puma560: quintic move in {DURATION:g} s, every law at {OMEGA:g} rad/s bandwidth")
    return fig


def main(out: Path) -> None:
    robot = tl.robots.load("puma560")
    q_start = np.asarray(robot.poses["qn"], dtype=float)
    q_end = q_start + np.array([0.8, -0.6, 0.7, 1.0, -0.8, 1.2])
    ref = tl.trajectory.quintic(q_start, q_end, DURATION)
    runs = {label: tl.simulate(robot, law, ref, t_final=T_FINAL, q0=q_start) for label, law in controllers(robot).items()}

    print(f"puma560, quintic move of up to {np.abs(q_end - q_start).max():.2g} rad in {DURATION:g} s, "
          f"1 ms control period; errors over all joints:")
    print(f"{'law':30s} {'max |e| [deg]':>14s} {'rms e [deg]':>12s} {'final |e| [deg]':>16s} "
          f"{'peak |V| [V]':>13s} {'saturated':>10s}")
    for label, res in runs.items():
        m = tracking_metrics(res)
        print(f"{label:30s} {np.degrees(m.max_error.max()):>14.4f} {np.degrees(m.rms_error.max()):>12.4f} "
              f"{np.degrees(np.abs(m.final_error).max()):>16.5f} {np.abs(res.V).max():>13.2f} "
              f"{str(bool(res.saturated.any())):>10s}")
    path = tl.plot.save_figure(error_figure(runs), out / "why_inverse_dynamics.png")
    print(f"plot: {path}")


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="torquelab-"))
    out.mkdir(parents=True, exist_ok=True)
    main(out)
