"""Effort: joint torques and motor voltages, limits drawn, saturated stretches marked."""

from __future__ import annotations

import numpy as np

from ._style import LIMIT_STYLE, SATURATED_COLOR, as_runs, color, figure, finish, spans, thin

__all__ = ["torques", "voltages"]


def _effort(runs, values, commanded, limits, ylabel: str, title: str | None, what: str):
    first = next(iter(runs.values()))
    n = first.n
    cols = 2 if n > 1 else 1
    rows = int(np.ceil(n / cols))
    fig, axes = figure(rows, cols)
    marked = False
    for i in range(rows * cols):
        ax = axes[i // cols][i % cols]
        if i >= n:
            ax.set_visible(False)
            continue
        for k, (label, res) in enumerate(runs.items()):
            ax.plot(*thin(res.t, values[label][:, i]), color=color(k), linewidth=1.3, label=label or f"{what} applied",
                    marker="o" if len(res.t) < 3 else None)
            if np.any(commanded[label][:, i] != values[label][:, i]):
                ax.plot(*thin(res.t, commanded[label][:, i]), color=color(k), linewidth=0.8, alpha=0.5,
                        linestyle="-.", label=f"{label} commanded".strip())
            for a, b in spans(res.saturated[:, i], res.t):
                ax.axvspan(a, b, color=SATURATED_COLOR, alpha=0.12, linewidth=0,
                           label=None if marked else "saturated")
                marked = True
        lim = limits[i]
        if np.isfinite(lim):
            ax.axhline(lim, label="limit" if i == 0 else None, **LIMIT_STYLE)
            ax.axhline(-lim, **LIMIT_STYLE)
        ax.set_ylabel(f"{first.joint_names[i]}\n{ylabel}", fontsize="small")
    finish(fig, axes, runs, title)
    if marked:  # the saturated patch may be on another panel than the first: one legend for all
        handles, labels = [], []
        for ax in axes.flat:
            for h, lab in zip(*ax.get_legend_handles_labels()):
                if lab not in labels:
                    handles.append(h)
                    labels.append(lab)
        axes[0][0].legend(handles, labels, fontsize="x-small", loc="best")
    return fig


def torques(results, *, title: str | None = None):
    """Joint torques applied (solid) and commanded (dash-dot, where they differ), the plant's limits dotted.

    Stretches where the plant's limits clipped the command (``Result.saturated``)
    are shaded.

    Parameters
    ----------
    results : Result or mapping of label to Result
        Runs on the same robot, overlaid.
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    runs = as_runs(results)
    first = next(iter(runs.values()))
    vals = {k: r.u for k, r in runs.items()}
    cmd = {k: r.u_commanded for k, r in runs.items()}
    return _effort(runs, vals, cmd, first.torque_limits, "u [N m]", title, "u")


def voltages(results, *, title: str | None = None):
    """Motor voltages applied and commanded, the voltage limits dotted, saturation shaded.

    Parameters
    ----------
    results : Result or mapping of label to Result
        Runs on a plant with actuators (``Result.voltage_gain`` set).
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    runs = as_runs(results)
    first = next(iter(runs.values()))
    if first.voltage_gain is None:
        raise ValueError("results: the plant has no actuators, so there are no motor voltages")
    vals = {k: r.V for k, r in runs.items()}
    cmd = {k: r.V_commanded for k, r in runs.items()}
    # the voltage limit is the torque limit over |r K_m / R| where the voltage is what binds
    with np.errstate(divide="ignore", invalid="ignore"):
        v_lim = np.where(np.array(first.limit_kinds) == "voltage",
                         first.torque_limits / np.abs(first.voltage_gain), np.inf)
    return _effort(runs, vals, cmd, v_lim, "V [V]", title, "V")
