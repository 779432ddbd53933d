"""Figures of an input-output linearization (matplotlib, Agg; never shown)."""

from __future__ import annotations

from typing import Any

import numpy as np
import sympy as sp

from ._linearize import IOLinearization

__all__ = ["plot_internal_dynamics"]


def plot_internal_dynamics(result: IOLinearization, *, window: Any = None, resolution: int = 25):
    """Phase portrait of the internal dynamics under the law.

    One internal state: the phase line ``eta' = q(eta)`` (with the output at
    zero), equilibria marked. Two: a streamplot of the zero dynamics. Also,
    when the system has two states, the closed-loop phase plane in the
    original states with the singular set drawn.

    Parameters
    ----------
    result : IOLinearization
    window : (float, float), optional
        Range of each plotted coordinate; default (-3, 3).
    resolution : int
        Grid points per axis.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    if not isinstance(result, IOLinearization):
        raise ValueError(f"result: expected an IOLinearization, got {type(result).__name__}")
    lo, hi = (-3.0, 3.0) if window is None else (float(window[0]), float(window[1]))
    if not lo < hi:
        raise ValueError(f"window: expected (low, high) with low < high, got {window!r}")
    system = result.system
    values = system.param_values()
    zero = result.zero_dynamics
    panels = (1 if zero.dimension in (1, 2) else 0) + (1 if system.n == 2 else 0)
    fig = Figure(figsize=(5.5 * max(panels, 1), 4.5))
    k = 1
    grid = np.linspace(lo, hi, resolution * 8 if zero.dimension == 1 else resolution)
    if zero.dimension == 1:
        ax = fig.add_subplot(1, max(panels, 1), k)
        k += 1
        (z,) = zero.variables
        q = sp.lambdify([z], zero.rhs[0].subs(values), modules="numpy")
        qs = np.broadcast_to(np.asarray(q(grid), dtype=float), grid.shape)
        ax.plot(grid, qs, color="C0")
        ax.axhline(0.0, color="0.5", lw=0.8)
        for e in zero.equilibria:
            zv = float(sp.N(e.point[z].subs(values)))
            ax.plot([zv], [0.0], "o", color="C2" if e.stability.startswith("locally") else "C3")
        ax.set_xlabel(f"{z}")
        ax.set_ylabel(f"d{z}/dt")
        ax.set_title(f"zero dynamics: {z}' = {sp.sstr(zero.rhs[0])}", fontsize=9)
    elif zero.dimension == 2:
        ax = fig.add_subplot(1, max(panels, 1), k)
        k += 1
        a, b = zero.variables
        F = sp.lambdify([a, b], list(zero.rhs.subs(values)), modules="numpy")
        A, B = np.meshgrid(grid, grid)
        U, V = (np.broadcast_to(np.asarray(c, dtype=float), A.shape) for c in F(A, B))
        ax.streamplot(A, B, U, V, density=1.0, color="C0")
        ax.set_xlabel(str(a))
        ax.set_ylabel(str(b))
        ax.set_title("zero dynamics", fontsize=9)
    if system.n == 2:
        ax = fig.add_subplot(1, max(panels, 1), k)
        x1, x2 = system.states
        F = sp.lambdify([x1, x2], list(result.closed_loop.subs(values)), modules="numpy")
        g2 = np.linspace(lo, hi, resolution)
        A, B = np.meshgrid(g2, g2)
        with np.errstate(all="ignore"):
            U, V = (np.broadcast_to(np.asarray(c, dtype=float), A.shape) for c in F(A, B))
        ax.streamplot(A, B, np.nan_to_num(U), np.nan_to_num(V), density=1.0, color="C0")
        cond = result.singular_set.condition.subs(values)
        if not result.singular_set.empty:
            S = sp.lambdify([x1, x2], cond, modules="numpy")
            with np.errstate(all="ignore"):
                Z = np.broadcast_to(np.asarray(S(A, B), dtype=float), A.shape)
            if np.nanmin(Z) < 0 < np.nanmax(Z) or np.any(Z == 0):
                ax.contour(A, B, Z, levels=[0.0], colors="C3", linewidths=2)
        ax.set_xlabel(str(x1))
        ax.set_ylabel(str(x2))
        ax.set_title("closed loop (singular set in red)", fontsize=9)
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
    fig.tight_layout()
    return fig
