"""One look for every figure: the Okabe-Ito palette (colour-blind safe), sizes, grids, units."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = ["PALETTE", "figure", "as_runs", "spans", "finish", "thin", "LIMIT_STYLE", "REFERENCE_STYLE", "MAX_DRAWN"]

#: Okabe & Ito (2008), distinguishable under the common colour-vision deficiencies; black last.
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#000000")
REFERENCE_STYLE = {"color": "0.25", "linestyle": "--", "linewidth": 1.0}
LIMIT_STYLE = {"color": "0.35", "linestyle": ":", "linewidth": 1.2}
SATURATED_COLOR = "#D55E00"
#: A line of more samples than this is drawn as the lowest and highest sample of each of MAX_DRAWN / 2 bins:
#: the same picture at a figure's few hundred pixels across, drawn in a fraction of a second for a million
#: samples (matplotlib takes ~10 s for the whole line, most of it placing the legend)
MAX_DRAWN = 20_000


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


def thin(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` to draw: the line itself up to :data:`MAX_DRAWN` samples, else its min/max envelope.

    The samples are cut into ``MAX_DRAWN // 2`` bins of equal count; each bin
    keeps its lowest and highest sample, in time order (NaN samples count as
    neither, so a bin of NaN only keeps a NaN: the gap still shows). The first
    and last samples are always kept.

    Parameters
    ----------
    t : ndarray, shape (T,)
        Times [s].
    y : ndarray, shape (T,)
        Values.

    Returns
    -------
    (ndarray, ndarray)
        Both of the same length, at most about ``MAX_DRAWN`` + the bin size.
    """
    t, y = np.asarray(t), np.asarray(y)
    N = len(t)
    if N <= MAX_DRAWN:
        return t, y
    bins = MAX_DRAWN // 2
    m = -(-N // bins)  # samples per bin
    B = N // m
    head = y[: B * m].reshape(B, m)
    nan = np.isnan(head)
    lo = np.argmin(np.where(nan, np.inf, head), axis=1)
    hi = np.argmax(np.where(nan, -np.inf, head), axis=1)
    base = np.arange(B) * m
    keep = np.concatenate([base + np.minimum(lo, hi), base + np.maximum(lo, hi), [0], np.arange(B * m, N)])
    keep = np.unique(keep)  # sorted: time order
    return t[keep], y[keep]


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
