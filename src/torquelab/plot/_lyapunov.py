"""The Lyapunov function along a run, with the decay bound where the theory gives one."""

from __future__ import annotations

import re
from collections.abc import Mapping

import numpy as np

from ._style import LIMIT_STYLE, color, figure, thin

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
        ax.plot(*thin(tr.t, tr.V), color=color(k), linewidth=1.4, label=label or tr.name)
        bound = tr.bound()
        if bound is not None:
            ax.plot(*thin(tr.t, bound), label=f"{label} bound V(0) exp(-{tr.decay_rate:.3g} t)".strip(), **LIMIT_STYLE)
    ax.set_ylabel(f"V [{units}]")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize="x-small")
    fig.suptitle(title or "Lyapunov function")
    return fig


# units of the inertial parameter names (Robot.parameter_names), for estimates named "<prefix>_<joint>"
_PARAMETER_UNITS = (("mc", "kg m"), ("m", "kg"), ("I", "kg m^2"), ("armature", "kg m^2"),
                    ("damping", "N m s/rad"), ("coulomb", "N m"))


def _unit(name: str) -> str:
    """The unit of a state named after an inertial parameter (``theta_hat[Izz_joint1]``), else ''."""
    inner = re.search(r"\[([A-Za-z]+)_", name) or re.match(r"([A-Za-z]+)_", name)
    if inner:
        for prefix, unit in _PARAMETER_UNITS:
            word = inner.group(1)
            if word == prefix or (prefix in ("mc", "I") and word.startswith(prefix) and len(word) <= len(prefix) + 2):
                return unit
    return ""


def controller_state(results, *, labels=None, units: str | None = None, title: str | None = None,
                     max_panels: int = 12):
    """The controller state z (integrals, parameter estimates) against time, one panel per entry.

    Parameters
    ----------
    results : Result or mapping of label to Result
        Runs whose laws have the same number of states.
    labels : sequence of str, optional
        A name per state entry (default the Result's ``state_names``: a
        law's integrals or parameter estimates, z0, z1, ... where it names none).
    units : str, optional
        Their unit for the axis labels (e.g. "rad s" for a PID integral);
        default: read from names of inertial parameters (``theta_hat[m_joint1]``
        is in kg), "-" where a name does not say.
    title : str, optional
        The figure's title.
    max_panels : int
        At most this many entries, >= 1: those whose range over the first
        run is largest (an adaptive law's 13 n estimates are many).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .._validation import check_int
    from ._style import as_runs, finish

    max_panels = check_int(max_panels, "max_panels", minimum=1)
    runs = as_runs(results)
    first = next(iter(runs.values()))
    m = first.z.shape[1]
    if m == 0:
        raise ValueError("results: the controller has no state to plot")
    default = getattr(first, "state_names", ()) or [f"z{i}" for i in range(m)]
    names = list(labels) if labels is not None else list(default)
    if len(names) != m:
        raise ValueError(f"labels: expected {m} names, got {len(names)}")
    shown = list(range(m))
    if m > max_panels:
        with np.errstate(invalid="ignore"):
            spread = np.nan_to_num(np.ptp(first.z, axis=0), nan=0.0) if len(first.t) else np.zeros(m)
        shown = sorted(np.argsort(-spread, kind="stable")[:max_panels].tolist())
    cols = 2 if len(shown) > 1 else 1
    rows = int(np.ceil(len(shown) / cols))
    fig, axes = figure(rows, cols)
    for p in range(rows * cols):
        ax = axes[p // cols][p % cols]
        if p >= len(shown):
            ax.set_visible(False)
            continue
        i = shown[p]
        for k, (label, res) in enumerate(runs.items()):
            ax.plot(*thin(res.t, res.z[:, i]), color=color(k), linewidth=1.3, label=label or None)
        unit = units if units is not None else (_unit(names[i]) or "-")
        ax.set_ylabel(f"{names[i]} [{unit}]", fontsize="x-small")
    default = "controller state" + (f": the {len(shown)} of {m} entries that move most" if len(shown) < m else "")
    finish(fig, axes, runs, title or default)
    return fig
