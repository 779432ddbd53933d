"""One look for every figure: the Okabe-Ito palette (colour-blind safe), sizes, grids, units."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = ["PALETTE", "figure", "as_runs", "spans", "finish", "LIMIT_STYLE", "REFERENCE_STYLE"]

#: Okabe & Ito (2008), distinguishable under the common colour-vision deficiencies; black last.
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#000000")
REFERENCE_STYLE = {"color": "0.25", "linestyle": "--", "linewidth": 1.0}
LIMIT_STYLE = {"color": "0.35", "linestyle": ":", "linewidth": 1.2}
SATURATED_COLOR = "#D55E00"


def figure(n_rows: int, n_cols: int, *, width: float = 4.2, height: float = 2.1, sharex: bool = True):
    """A Figure on the Agg canvas (no pyplot state, no window) and its axes grid, shape (n_rows, n_cols)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width * n_cols, height * n_rows + 0.7), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(n_rows, n_cols, squeeze=False, sharex=sharex)
    for ax in axes.flat:
        ax.set_prop_cycle(color=list(PALETTE))
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize="small")
    return fig, axes


def as_runs(results) -> dict[str, object]:
    """``{label: Result}`` from one Result or a mapping of them (same number of joints)."""
    runs = dict(results) if isinstance(results, Mapping) else {"": results}
    if not runs:
        raise ValueError("results: expected at least one Result, got none")
    for label, res in runs.items():
        if not all(hasattr(res, a) for a in ("t", "q", "u", "joint_names")):
            raise ValueError(f"results[{label!r}]: expected a torquelab Result, got {type(res).__name__}")
    sizes = {r.n for r in runs.values()}
    if len(sizes) != 1:
        raise ValueError(f"results: expected runs with the same number of joints, got {sorted(sizes)}")
    return runs


def color(k: int) -> str:
    """The k-th colour of the palette (cycling)."""
    return PALETTE[k % len(PALETTE)]


def spans(mask: np.ndarray, t: np.ndarray) -> list[tuple[float, float]]:
    """Time intervals where ``mask`` (shape (T,)) is True: sample k covers [t_k, t_k+1)."""
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return []
    edges = np.diff(np.concatenate([[0], mask.view(np.int8), [0]]))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    last = t[-1] + (t[-1] - t[-2] if len(t) > 1 else 0.0)
    return [(float(t[a]), float(t[b]) if b < len(t) else float(last)) for a, b in zip(starts, ends)]


def finish(fig, axes, runs: dict, title: str | None, *, xlabel: str = "t [s]") -> None:
    """Bottom x labels, one legend, the title."""
    rows, cols = axes.shape
    for j in range(cols):
        for i in reversed(range(rows)):
            if axes[i][j].get_visible():
                axes[i][j].set_xlabel(xlabel)
                break
    handles, labels = axes[0][0].get_legend_handles_labels()
    if labels:
        axes[0][0].legend(fontsize="x-small", loc="best")
    if title:
        fig.suptitle(title)
