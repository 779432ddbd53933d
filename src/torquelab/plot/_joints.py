"""Joint-space plots of one or several Results."""

from __future__ import annotations

import io
import os
from collections.abc import Mapping

import numpy as np

from .._io import atomic_write
from ._style import thin

__all__ = ["joint_angles", "save_figure"]


def _figure(n_rows: int, n_cols: int, size: tuple[float, float]):
    # The object-oriented API with the Agg canvas: no pyplot state, no window.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(n_rows, n_cols, squeeze=False, sharex=True)
    return fig, axes


def joint_angles(results, *, title: str | None = None, columns: int = 2):
    """Joint positions against time, one panel per joint, reference dashed.

    Parameters
    ----------
    results : Result or mapping of label to Result
        Runs on the same robot (same n) to overlay, e.g. ``{"PD": r1, "PD+g": r2}``.
    title : str, optional
    columns : int
        Panels per row.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not isinstance(results, Mapping):
        results = {"": results}
    if not results:
        raise ValueError("results: expected at least one Result, got none")
    sizes = {r.n for r in results.values()}
    if len(sizes) != 1:
        raise ValueError(f"results: expected runs with the same number of joints, got {sorted(sizes)}")
    n = sizes.pop()
    cols = max(1, min(int(columns), n))
    rows = int(np.ceil(n / cols))
    fig, axes = _figure(rows, cols, (4.0 * cols, 2.4 * rows + 0.6))
    first = next(iter(results.values()))
    for i in range(rows * cols):
        ax = axes[i // cols][i % cols]
        if i >= n:
            ax.set_visible(False)
            continue
        for label, res in results.items():
            ax.plot(*thin(res.t, res.q[:, i]), label=label or None)
        ax.plot(*thin(first.t, first.q_des[:, i]), "k--", linewidth=1.0, label="reference")
        ax.set_ylabel("q [rad]")
        ax.set_title(first.joint_names[i], fontsize="medium")
        ax.grid(True, alpha=0.3)
        if i // cols == rows - 1 or i + cols >= n:
            ax.set_xlabel("t [s]")
    axes[0][0].legend(fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def save_figure(fig, path: str | os.PathLike, *, dpi: int = 120) -> str:
    """Save a Figure atomically.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or path-like
        Target file; the format follows its extension (default png).
    dpi : int
        Resolution [dots per inch].

    Returns
    -------
    str
        The path written.
    """
    path = os.fspath(path)
    fmt = os.path.splitext(path)[1].lstrip(".") or "png"
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi)
    return atomic_write(path, lambda fh: fh.write(buf.getvalue()))
