"""The sweep's report.html: metric against each swept parameter, heat maps, distributions, worst runs.

Computing and plotting stay apart: the figures take the results table and
return matplotlib Figures; the page is built with the run report's helpers
(self-contained, images inline, checked in a browser by the tests).
"""

from __future__ import annotations

import math
import os
from html import escape
from typing import Any

import numpy as np

from .._io import atomic_write
from ._sweep import METRICS

__all__ = ["parameter_figure", "heatmap_figure", "distribution_figure", "write_report"]


def _numeric(series) -> bool:
    import pandas as pd

    return pd.api.types.is_numeric_dtype(series) and not pd.api.types.is_bool_dtype(series)


def _label(metric: str) -> str:
    return f"{metric} [{METRICS[metric][0]}]"


def parameter_figure(frame, parameter: str, metrics: list[str]):
    """Each metric against one swept parameter: every run as a dot, the median per value as a line."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 2.2 * len(metrics) + 0.4), layout="constrained")
    axes = fig.subplots(len(metrics), 1, sharex=True, squeeze=False)[:, 0]
    x = frame[parameter]
    numeric = _numeric(x)
    levels = sorted(x.unique(), key=lambda v: (0, v) if numeric else (1, str(v)))
    pos = x.to_numpy(dtype=float) if numeric else x.map({v: i for i, v in enumerate(levels)}).to_numpy(float)
    ok = (frame["status"] == "ok").to_numpy()
    for ax, m in zip(axes, metrics):
        y = frame[m].to_numpy(dtype=float)
        ax.plot(pos[ok], y[ok], "o", ms=3, alpha=0.6, color="#0072B2", label="ok")
        if (~ok).any():
            ax.plot(pos[~ok], np.where(np.isfinite(y[~ok]), y[~ok], np.nan), "x", color="#D55E00",
                    label="failed")
        if len(levels) < len(frame):
            lv = [float(v) if numeric else float(i) for i, v in enumerate(levels)]
            med = [np.nanmedian(y[(x == v).to_numpy() & ok]) if ((x == v).to_numpy() & ok).any() else np.nan
                   for v in levels]
            ax.plot(lv, med, "-", color="#222", lw=1, label="median")
        ax.set_ylabel(_label(m))
        ax.grid(alpha=0.3)
    if not numeric:
        axes[-1].set_xticks(range(len(levels)), [str(v) for v in levels], rotation=20)
    axes[-1].set_xlabel(parameter)
    axes[0].legend(fontsize=8, loc="best")
    return fig


def heatmap_figure(frame, p1: str, p2: str, metric: str):
    """The median of a metric over the grid of two parameters (one cell per pair, the value written in)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    a = sorted(frame[p1].unique(), key=lambda v: (0, v) if _numeric(frame[p1]) else (1, str(v)))
    b = sorted(frame[p2].unique(), key=lambda v: (0, v) if _numeric(frame[p2]) else (1, str(v)))
    grid = np.full((len(b), len(a)), np.nan)
    for i, vb in enumerate(b):
        for j, va in enumerate(a):
            cell = frame[(frame[p1] == va) & (frame[p2] == vb)][metric].to_numpy(float)
            cell = cell[np.isfinite(cell)]
            if cell.size:
                grid[i, j] = np.median(cell)
    fig = Figure(figsize=(1.0 + 0.9 * len(a) + 1.5, 0.9 + 0.6 * len(b)), layout="constrained")
    ax = fig.subplots()
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
    for i in range(len(b)):
        for j in range(len(a)):
            text = "failed" if not math.isfinite(grid[i, j]) else f"{grid[i, j]:.3g}"
            ax.text(j, i, text, ha="center", va="center", fontsize=8, color="w")
    ax.set_xticks(range(len(a)), [f"{v:g}" if isinstance(v, float) else str(v) for v in a])
    ax.set_yticks(range(len(b)), [f"{v:g}" if isinstance(v, float) else str(v) for v in b])
    ax.set_xlabel(p1)
    ax.set_ylabel(p2)
    fig.colorbar(im, ax=ax, label=_label(metric))
    return fig


def distribution_figure(frame, metrics: list[str]):
    """Histogram and empirical CDF of each metric over the runs that reached their end."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 2.2 * len(metrics) + 0.4), layout="constrained")
    axes = fig.subplots(len(metrics), 2, squeeze=False)
    ok = frame["status"] == "ok"
    for row, m in zip(axes, metrics):
        y = np.sort(frame.loc[ok, m].to_numpy(float))
        y = y[np.isfinite(y)]
        if y.size:
            row[0].hist(y, bins=min(30, max(5, y.size // 4)), color="#0072B2", alpha=0.8)
            row[1].step(y, np.arange(1, y.size + 1) / y.size, where="post", color="#0072B2")
        row[0].set_xlabel(_label(m))
        row[0].set_ylabel("runs")
        row[1].set_xlabel(_label(m))
        row[1].set_ylabel("fraction of runs <= x")
        for ax in row:
            ax.grid(alpha=0.3)
    return fig


def _command(output: str, path: str) -> str:
    return f"torquelab run {os.path.relpath(path)}"


def write_report(output: str, p, frame) -> list[str]:
    """Figures (PNG), the worst and failed runs' experiments, and report.html; returns the files written."""
    from ._report import _image, _page, table_html
    from ._run import write_figures
    from ._sweep_api import WORST_LISTED, WORST_VIEWED, write_experiment

    metrics = list(p.block.metrics)
    worst_metric = p.block.worst or metrics[0]
    items: list[tuple[str, str, Any]] = []
    grid = list(p.block.grid)
    swept = grid + (list(p.block.random.draws) if p.block.random else [])
    for i, par in enumerate(swept):
        items.append((f"vs_{i}.png", f"Each metric against {par} (dots: runs; line: median per value)",
                      parameter_figure(frame, par, metrics)))
    if len(grid) == 2:
        for m in metrics:
            items.append((f"heatmap_{m}.png", f"{m}: median over the grid of {grid[0]} and {grid[1]}",
                          heatmap_figure(frame, grid[0], grid[1], m)))
    if p.block.random is not None:
        items.append(("distribution.png", "Histogram and empirical CDF of each metric (runs that reached their end)",
                      distribution_figure(frame, metrics)))
    images = write_figures(output, items)
    files = [n for n, _, _ in images]

    by_id = {r.run_id: r for r in p.runs}
    ok = frame[frame["status"] == "ok"]
    worst = ok.sort_values(worst_metric, ascending=False, na_position="first").head(WORST_LISTED)
    failed = frame[frame["status"] != "ok"].head(WORST_LISTED)
    commands = {}
    for rid in list(worst["run_id"]) + list(failed["run_id"]):
        try:
            commands[rid] = _command(output, write_experiment(output, p, by_id[rid]))
        except (ValueError, OSError) as exc:  # a run that cannot be built: its message says why
            commands[rid] = f"(not rebuildable: {exc})"
    files.append("experiments/")
    view = _worst_view(output, p, [by_id[rid] for rid in list(worst["run_id"])[:WORST_VIEWED]])
    if view is not None:
        from ._view import VIEW_FILE

        files.append(VIEW_FILE)

    n, n_ok = len(frame), int((frame["status"] == "ok").sum())
    parts = [f"<h1>{escape(p.name)}: sweep</h1>"]
    desc = p.context.data.get("description") or ""
    if desc:
        parts.append(f'<p class="description">{escape(str(desc))}</p>')
    cls = "ok" if n_ok == n else "failed"
    parts.append(f'<p id="status" class="status {cls}">{n} runs: {n_ok} reached their end, {n - n_ok} failed; '
                 f'{int(frame["success"].sum())} succeeded'
                 + (f" (criteria: {escape(', '.join(f'{k} <= {v:g}' for k, v in p.block.success.items()))})"
                    if p.block.success else "") + ".</p>")
    parts.append("<p>Swept: " + escape(", ".join(swept)) + f". Definition hash <code>{p.digest}</code>. "
                 "The table of every run is <code>results.parquet</code> (and <code>results.csv</code>).</p>")
    parts.append("<h2>Summary</h2>")
    stats = [[m, float(ok[m].min()) if len(ok) else math.nan, float(ok[m].median()) if len(ok) else math.nan,
              float(ok[m].max()) if len(ok) else math.nan] for m in metrics]
    parts.append(table_html(["metric", "min", "median", "max"], [[_label(r[0]), *r[1:]] for r in stats], "summary"))
    parts.append(f"<h2>Worst runs by {escape(worst_metric)}</h2><p>Each command reruns one alone "
                 "(its resolved experiment is in <code>experiments/</code>).</p>")
    cols = ["run_id", *swept, *metrics, "rerun"]
    rows = [[r["run_id"], *[_cell(r[c]) for c in swept], *[r[m] for m in metrics], commands[r["run_id"]]]
            for _, r in worst.iterrows()]
    parts.append(table_html(cols, rows, "worst"))
    if view is not None:
        from ._report import _view_section

        parts += _view_section(view, f"The {len(view.frames)} worst runs by {escape(worst_metric)} side by side "
                               "(the first the worst), simulated again from their experiments; also "
                               "<code>view3d.html</code> in this folder.")
    if len(failed):
        parts.append("<h2>Failed runs</h2>")
        rows = [[r["run_id"], r["status"], *[_cell(r[c]) for c in swept], r["message"], commands[r["run_id"]]]
                for _, r in failed.iterrows()]
        parts.append(table_html(["run_id", "status", *swept, "message", "rerun"], rows, "failed"))
    parts.append("<h2>Plots</h2>")
    parts += [_image(nm, c, d) for nm, c, d in images]
    page = _page(f"{p.name}: sweep", "\n".join(parts))
    atomic_write(os.path.join(output, "report.html"), lambda fh: fh.write(page.encode()))
    return files + ["report.html"]


def _worst_view(output: str, p, runs: list) -> Any:
    """The worst runs simulated again (a sweep keeps no samples) and drawn side by side, or None."""
    from ._build import build, validate
    from ._run import simulate_built
    from ._sweep import apply_run
    from ._view import write_view

    results, robots = {}, {}
    for run in runs:
        try:
            built = build(validate(apply_run(p.context.data, run), p.source, folder=p.context.source_dir),
                          source=p.source, source_dir=p.context.source_dir)
            results[run.run_id] = simulate_built(built)
        except (ValueError, OSError):  # a run that cannot be built again: the table's command says why
            continue
        robots[run.run_id] = built.plant
    return write_view(output, results, robots, layout="side") if results else None


def _cell(value):
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return float(value) if isinstance(value, (float, np.floating)) else str(value)
