"""Tracking: q against q_des and the error e = q - q_des, per joint."""

from __future__ import annotations

from ._style import REFERENCE_STYLE, as_runs, color, figure, finish, thin

__all__ = ["tracking"]


def tracking(results, *, title: str | None = None):
    """Joint positions with the reference (left) and the error e = q - q_des (right), one row per joint.

    Parameters
    ----------
    results : Result or mapping of label to Result
        Runs on the same robot with joint references, overlaid.
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    runs = as_runs(results)
    first = next(iter(runs.values()))
    for label, res in runs.items():
        if res.reference_kind != "joint":
            raise ValueError(f"results[{label!r}]: tracked a {res.reference_kind!r} reference; "
                             "tracking plots joint references")
    n = first.n
    fig, axes = figure(n, 2)
    for i in range(n):
        left, right = axes[i]
        left.plot(*thin(first.t, first.q_des[:, i]), label="reference q_des", **REFERENCE_STYLE)
        for k, (label, res) in enumerate(runs.items()):
            dot = "o" if len(res.t) < 3 else None  # a run that failed at once: its samples still show
            left.plot(*thin(res.t, res.q[:, i]), color=color(k), linewidth=1.4, marker=dot, label=label or "q")
            right.plot(*thin(res.t, res.error[:, i]), color=color(k), linewidth=1.2, marker=dot, label=label or "e")
        right.axhline(0.0, **REFERENCE_STYLE)
        name = first.joint_names[i]
        left.set_ylabel(f"{name}\nq [rad]", fontsize="small")
        right.set_ylabel("e = q - q_des [rad]", fontsize="small")
    axes[0][0].set_title("position and reference", fontsize="medium")
    axes[0][1].set_title("tracking error", fontsize="medium")
    finish(fig, axes, runs, title)
    return fig
