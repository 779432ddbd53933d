"""Task-space plots of one or several Results: the tool's path in 3-D, its errors, the singular values."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ._style import thin

__all__ = ["task_path", "task_errors", "singular_values"]


def _runs(results) -> dict:
    # not _style.as_runs: task plots overlay tools of different robots (ur5 beside panda), so runs
    # need not share a number of joints, only a task frame
    runs = dict(results) if isinstance(results, Mapping) else {"": results}
    if not runs:
        raise ValueError("results: expected at least one Result, got none")
    for label, res in runs.items():
        if getattr(res, "task_frame", None) is None:
            raise ValueError(f"results: expected task-space runs (a Result with task_frame), got "
                             f"{type(res).__name__} {label!r} of reference kind {getattr(res, 'reference_kind', None)!r}")
    return runs


def _figure(size: tuple[float, float]):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def task_path(results, *, title: str | None = None):
    """The tool's path in 3-D beside the reference path (dashed), start marked.

    Parameters
    ----------
    results : Result or mapping of label to Result
        Task-space runs to overlay (the reference drawn is the first run's).
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    runs = _runs(results)
    fig = _figure((6.0, 5.2))
    ax = fig.add_subplot(projection="3d")
    first = next(iter(runs.values()))
    ref = first.pose_des[:, :3, 3]
    ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], "k--", linewidth=1.0, label="reference")
    for label, res in runs.items():
        p = res.pose[:, :3, 3]
        ax.plot(p[:, 0], p[:, 1], p[:, 2], label=label or f"{res.task_frame}")
    ax.scatter(*ref[0], color="k", marker="o", s=18, label="start")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    lo, hi = ref.min(axis=0), ref.max(axis=0)
    half = 0.55 * max(float((hi - lo).max()), 1e-3)
    mid = 0.5 * (lo + hi)
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.legend(fontsize="small")
    ax.set_title(title or f"path of {first.task_frame}")
    return fig


def task_errors(results, *, title: str | None = None):
    """Position error [mm] and orientation error [deg] of the tool against time, one panel each.

    Parameters
    ----------
    results : Result or mapping of label to Result
        Task-space runs to overlay.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    runs = _runs(results)
    fig = _figure((7.0, 4.6))
    top, bottom = fig.subplots(2, 1, sharex=True)
    for label, res in runs.items():
        top.plot(*thin(res.t, 1e3 * res.position_error), label=label or None)
        bottom.plot(*thin(res.t, np.degrees(res.orientation_error)), label=label or None)
    top.set_ylabel("|p - p_d| [mm]")
    bottom.set_ylabel("angle of R_d' R [deg]")
    bottom.set_xlabel("t [s]")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    if any(runs):
        top.legend(fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def singular_values(results, *, title: str | None = None):
    """The smallest singular value of the tool's Jacobian along each run (log scale), minimum marked.

    Parameters
    ----------
    results : Result or mapping of label to Result
        Task-space runs to overlay.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    runs = _runs(results)
    fig = _figure((7.0, 3.2))
    ax = fig.subplots()
    for label, res in runs.items():
        (line,) = ax.semilogy(res.t, np.maximum(res.sigma_min, 1e-16), label=label or None)
        if np.isfinite(res.smallest_singular_value):
            ax.plot(res.smallest_singular_value_at, max(res.smallest_singular_value, 1e-16), "v",
                    color=line.get_color())
    ax.set_xlabel("t [s]")
    ax.set_ylabel("smallest singular value")
    ax.grid(True, which="both", alpha=0.3)
    if any(runs):
        ax.legend(fontsize="small")
    ax.set_title(title or "distance to a singularity")
    return fig
