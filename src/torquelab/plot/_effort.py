"""Effort: joint torques and motor voltages, limits drawn, saturated stretches marked."""

from __future__ import annotations

import numpy as np

from ._style import LIMIT_STYLE, SATURATED_COLOR, as_runs, color, figure, finish, spans, thin

__all__ = ["torques", "voltages"]

# A failed run whose peak effort is more than this many times the largest peak of the runs that reached their
# end is drawn off scale: the axes are sized to the bounded runs (at a tenth of the panel height they would be
# flat lines beside it), and the run is marked in the legend and where it leaves the panel.
OFF_SCALE_FACTOR = 10.0
_PAD = 0.05  # of the y range, above and below the bounded runs' data


def _peak(*arrays) -> float:
    finite = [np.abs(a[np.isfinite(a)]) for a in arrays]
    return max((float(f.max()) for f in finite if f.size), default=0.0)


def _off_scale(runs, values, commanded) -> dict[str, float]:
    """``{label: peak}`` of the runs drawn off scale (see :data:`OFF_SCALE_FACTOR`); empty when none is."""
    kept = [_peak(values[k], commanded[k]) for k, r in runs.items() if r.success]
    if not kept:
        return {}
    bound = OFF_SCALE_FACTOR * max(max(kept), np.finfo(float).tiny)
    peaks = {k: _peak(values[k], commanded[k]) for k, r in runs.items() if not r.success}
    return {k: p for k, p in peaks.items() if p > bound}


def _effort(runs, values, commanded, limits, ylabel: str, title: str | None, what: str, unit: str):
    first = next(iter(runs.values()))
    n = first.n
    cols = 2 if n > 1 else 1
    rows = int(np.ceil(n / cols))
    fig, axes = figure(rows, cols)
    marked = False
    off = _off_scale(runs, values, commanded)
    for i in range(rows * cols):
        ax = axes[i // cols][i % cols]
        if i >= n:
            ax.set_visible(False)
            continue
        for k, (label, res) in enumerate(runs.items()):
            name = label or f"{what} applied"
            if label in off:
                name = f"{label} (failed: off scale, peak |{what}| {off[label]:.2g} {unit})"
            ax.plot(*thin(res.t, values[label][:, i]), color=color(k), linewidth=1.3, label=name,
                    marker="o" if len(res.t) < 3 else None)
            c, v = commanded[label][:, i], values[label][:, i]
            if np.any((c != v) & ~(np.isnan(c) & np.isnan(v))):  # NaN after a blow-up is not a clipped command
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
        if off:
            _bounded_scale(ax, runs, values, commanded, off, i)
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


def _bounded_scale(ax, runs, values, commanded, off, i: int) -> None:
    """Panel i's y range from the runs on scale; a triangle in its colour where an off-scale run leaves it."""
    kept = [a[:, i] for k in runs if k not in off for a in (values[k], commanded[k])]
    data = np.concatenate(kept)
    data = data[np.isfinite(data)]
    lo, hi = (float(data.min()), float(data.max())) if data.size else (-1.0, 1.0)
    pad = _PAD * (hi - lo) if hi > lo else max(abs(hi), 1.0) * _PAD
    lo, hi = lo - pad, hi + pad
    ax.set_ylim(lo, hi)
    for k, (label, res) in enumerate(runs.items()):
        if label not in off:
            continue
        v = values[label][:, i]
        outside = np.nonzero(~((v >= lo) & (v <= hi)))[0]  # non-finite counts as outside
        if outside.size:
            j = outside[0]
            edge = lo if np.isfinite(v[j]) and v[j] < lo else hi
            ax.plot([res.t[j]], [edge], marker="v" if edge == lo else "^", color=color(k), markersize=8,
                    linestyle="none", clip_on=False)


def torques(results, *, title: str | None = None):
    """Joint torques applied (solid) and commanded (dash-dot, where they differ), the plant's limits dotted.

    Stretches where the plant's limits clipped the command (``Result.saturated``)
    are shaded. A failed run whose torques grew past :data:`OFF_SCALE_FACTOR`
    times the largest of the runs that reached their end (a blow-up) is drawn
    off scale: the axes fit the bounded runs, its legend entry says "off
    scale" with its peak, and a triangle marks where it leaves each panel.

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
    return _effort(runs, vals, cmd, first.torque_limits, "u [N m]", title, "u", "N m")


def voltages(results, *, title: str | None = None):
    """Motor voltages applied and commanded, the voltage limits dotted, saturation shaded.

    A blown-up run is drawn off scale, as in :func:`torques`.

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
    return _effort(runs, vals, cmd, v_lim, "V [V]", title, "V", "V")
