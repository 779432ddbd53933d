"""The Lyapunov function along a run, with the decay bound where the theory gives one."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ._style import LIMIT_STYLE, color, figure

__all__ = ["lyapunov", "controller_state"]


def lyapunov(traces, *, title: str | None = None, units: str = "J"):
    """V(t) of one or several ``torquelab.analysis`` Lyapunov traces.

    Parameters
    ----------
    traces : LyapunovTrace or mapping of label to LyapunovTrace
        From ``torquelab.analysis.pd_lyapunov`` or ``computed_torque_lyapunov``.
    title : str, optional
        The figure's title.
    units : str
        Units of V for the axis label ("J" for the PD energy function).

    Returns
    -------
    matplotlib.figure.Figure
        V against t; the bound ``V(0) exp(-gamma t)`` dotted where the trace has a rate.
    """
    runs = dict(traces) if isinstance(traces, Mapping) else {"": traces}
    if not runs:
        raise ValueError("traces: expected at least one LyapunovTrace, got none")
    fig, axes = figure(1, 1, width=6.0, height=3.0)
    ax = axes[0][0]
    for k, (label, tr) in enumerate(runs.items()):
        if not all(hasattr(tr, a) for a in ("t", "V", "name")):
            raise ValueError(f"traces[{label!r}]: expected a LyapunovTrace, got {type(tr).__name__}")
        ax.plot(tr.t, tr.V, color=color(k), linewidth=1.4, label=label or tr.name)
        bound = tr.bound()
        if bound is not None:
            ax.plot(tr.t, bound, label=f"{label} bound V(0) exp(-{tr.decay_rate:.3g} t)".strip(), **LIMIT_STYLE)
    ax.set_ylabel(f"V [{units}]")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize="x-small")
    fig.suptitle(title or "Lyapunov function")
    return fig


def controller_state(results, *, labels=None, units: str = "", title: str | None = None):
    """The controller state z (integrals, parameter estimates) against time, one panel per entry.

    Parameters
    ----------
    results : Result or mapping of label to Result
        Runs whose laws have the same number of states.
    labels : sequence of str, optional
        A name per state entry (default z0, z1, ...).
    units : str
        Their unit for the axis labels (e.g. "rad s" for a PID integral).
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ._style import as_runs, finish

    runs = as_runs(results)
    first = next(iter(runs.values()))
    m = first.z.shape[1]
    if m == 0:
        raise ValueError("results: the controller has no state to plot")
    names = list(labels) if labels is not None else [f"z{i}" for i in range(m)]
    if len(names) != m:
        raise ValueError(f"labels: expected {m} names, got {len(names)}")
    cols = 2 if m > 1 else 1
    rows = int(np.ceil(m / cols))
    fig, axes = figure(rows, cols)
    for i in range(rows * cols):
        ax = axes[i // cols][i % cols]
        if i >= m:
            ax.set_visible(False)
            continue
        for k, (label, res) in enumerate(runs.items()):
            ax.plot(res.t, res.z[:, i], color=color(k), linewidth=1.3, label=label or None)
        ax.set_ylabel(f"{names[i]}" + (f" [{units}]" if units else ""), fontsize="small")
    finish(fig, axes, runs, title or "controller state")
    return fig
