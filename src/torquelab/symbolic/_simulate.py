"""Closed-loop simulation of a feedback law on a nonlinear system.

The plant ``xdot = f(x) + G(x) u(x)`` is integrated step by step with one of
:func:`scipy.integrate.solve_ivp`'s solvers, so that a blow-up (a state
beyond ``escape_bound``, a non-finite law near a singular set, or the solver
failing as the step size collapses) ends the run with the samples up to it
kept and a message saying when and what.

A right-hand side that is not finite where the solver evaluates it (``1/x1``
at ``x1 = 0``, ``log`` of a negative number: NaN makes the solver's step-size
control loop forever at the same time) stops the run at once, also at t = 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp
from scipy.integrate import DOP853, LSODA, RK45, Radau

from .._validation import check_finite_scalar, check_int, check_vector, strict_kwargs
from ._linearize import IOLinearization
from ._parse import as_expression, parse_expression
from ._system import ControlAffineSystem

__all__ = ["SimulationResult", "simulate", "law_from_strings", "MAX_SAMPLES", "MAX_STEPS"]

_METHODS = {"RK45": RK45, "DOP853": DOP853, "Radau": Radau, "LSODA": LSODA}
_BISECT_STEPS = 60  # halvings of a step to locate the escape time: 2^-60 of a step is round-off
#: The most samples a run logs: each keeps a state, output and input row in Python lists (~200 bytes
#: with their objects), so 10^6 samples are ~200 MB; a phase portrait needs a few thousand.
MAX_SAMPLES = 1_000_000
#: The most solver steps of one run. A stiff closed loop (``u = -1e6 x2``) makes an explicit
#: solver take steps of ~1e-6 s, millions of them at 0.1-0.6 ms each of Python (DOP853: 12
#: evaluations of the lambdified law a step); 10^4 steps are 1-6 s, and a well-posed example of
#: the lecture needs a few hundred to a few thousand.
MAX_STEPS = 10_000


class _NonFinite(Exception):
    """Raised from inside the solver's right-hand side; caught around ``step``."""

    def __init__(self, t: float, x: np.ndarray, what: str) -> None:
        super().__init__(what)
        self.t, self.x, self.what = t, x, what


@dataclass(frozen=True)
class SimulationResult:
    """Samples of a closed-loop run.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times [s]; the last is the escape time when the run blew up.
    x : ndarray, shape (T, n)
    y : ndarray, shape (T, p)
    u : ndarray, shape (T, m)
    success : bool
        False when the state escaped, the law was not finite or the solver failed.
    message : str
    t_escape : float or None
        When the state left ``|x_i| <= escape_bound`` (or the law stopped being finite).
    nfev : int
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    success: bool
    message: str
    t_escape: float | None
    nfev: int


def law_from_strings(system: ControlAffineSystem, law: Any) -> sp.Matrix:
    """Parse a user's law (a string per input, in the states and parameters) safely.

    Parameters
    ----------
    system : ControlAffineSystem
    law : str, sympy.Expr or number, or a sequence of them (one per input)
        Strings go through :func:`parse_expression`; SymPy expressions are
        checked like any input (size limits, finite constants).

    Returns
    -------
    sympy.Matrix, shape (m, 1)
    """
    table = {str(s): s for s in (*system.states, *system.params)}
    if isinstance(law, (str, sp.Basic, int, float, np.integer, np.floating)):
        items = [law]
    elif isinstance(law, (list, tuple)):
        items = list(law)
    else:
        raise ValueError(f"law: expected an IOLinearization, or an expression per input, got {type(law).__name__}")
    if len(items) != system.m:
        raise ValueError(f"law: expected {system.m} expression(s) (one per input), got {len(items)}")
    out = []
    for k, item in enumerate(items):
        name = "law" if system.m == 1 else f"law[{k}]"
        if isinstance(item, sp.Basic):
            item = as_expression(item, name)
            stray = item.free_symbols - set(table.values())
            if stray:
                raise ValueError(f"{name}: expected an expression in the states and parameters, got symbols {sorted(map(str, stray))}")
            out.append(item)
        else:
            out.append(parse_expression(item, table, name=name))
    return sp.Matrix(out)


@strict_kwargs
def simulate(
    system: ControlAffineSystem,
    law: Any,
    *,
    x0: Any,
    t_final: float,
    n_samples: int = 501,
    method: str = "DOP853",
    rtol: float = 1e-9,
    atol: float = 1e-11,
    escape_bound: float = 1e6,
    max_step: float = np.inf,
    max_steps: int = MAX_STEPS,
) -> SimulationResult:
    """Simulate ``xdot = f(x) + G(x) u`` under the feedback ``u = law(x)``.

    Parameters
    ----------
    system : ControlAffineSystem
        Every parameter must have a numeric value.
    law : IOLinearization, or str / sympy expression (one per input)
        An :func:`io_linearize` result (its full law, outer loop included),
        or a user's law in the states and parameters (strings are parsed
        safely, never evaluated).
    x0 : array_like, shape (n,)
    t_final : float
        [s], > 0.
    n_samples : int
        Samples on a uniform grid over ``[0, t_final]`` (cut at a blow-up),
        2 <= n_samples <= ``MAX_SAMPLES`` (10^6, about 200 MB of samples).
    method : {"DOP853", "RK45", "Radau", "LSODA"}
    rtol, atol : float
    escape_bound : float
        A state component beyond this magnitude counts as escaped to infinity.
    max_step : float
    max_steps : int
        The most solver steps, >= 1 (default ``MAX_STEPS`` = 10,000, a few
        seconds). A run that needs more (a stiff closed loop with
        an explicit method, or a tiny ``max_step``) stops there with
        ``success=False`` and a message that says so, keeping its samples.

    Returns
    -------
    SimulationResult
    """
    if not isinstance(system, ControlAffineSystem):
        raise ValueError(f"system: expected a ControlAffineSystem, got {type(system).__name__}")
    if isinstance(law, IOLinearization):
        if law.system != system:  # by value: the same system built twice is the same system
            raise ValueError("law: expected a linearization of this system, got one of another system")
        expr = law.feedback
    else:
        expr = law_from_strings(system, law)
    x0 = check_vector(x0, "x0", system.n)
    t_final = check_finite_scalar(t_final, "t_final", positive=True)
    escape_bound = check_finite_scalar(escape_bound, "escape_bound", positive=True)
    n_samples = check_int(n_samples, "n_samples", minimum=2, maximum=MAX_SAMPLES)
    max_steps = check_int(max_steps, "max_steps", minimum=1)
    if method not in _METHODS:
        raise ValueError(f"method: expected one of {sorted(_METHODS)}, got {method!r}")
    values = system.param_values(require=True)
    xs = list(system.states)
    u_fun = sp.lambdify([xs], list(expr.subs(values)), modules="numpy")
    f_fun = sp.lambdify([xs], list(system.f.subs(values)), modules="numpy")
    G_fun = sp.lambdify([xs], system.G.subs(values).tolist(), modules="numpy")
    h_fun = sp.lambdify([xs], list(system.h.subs(values)), modules="numpy")

    def law_at(x: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            return np.asarray(u_fun(x), dtype=float).reshape(system.m)

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            u = law_at(x)
            out = np.asarray(f_fun(x), dtype=float).reshape(system.n) + np.asarray(G_fun(x), dtype=float).reshape(system.n, system.m) @ u
        if not np.all(np.isfinite(out)):
            what = "the law" if not np.all(np.isfinite(u)) else "the dynamics f(x) + G(x) u"
            raise _NonFinite(float(t), np.array(x, dtype=float), what)
        return out

    grid = np.linspace(0.0, t_final, int(n_samples))
    ts, xs_out = [0.0], [x0.copy()]
    k = 1
    message, success, t_escape = "reached t_final", True, None
    try:
        solver = _METHODS[method](rhs, 0.0, x0, t_final, rtol=rtol, atol=atol, max_step=max_step)
    except _NonFinite as exc:
        return _stopped(system, exc, ts, xs_out, h_fun, law_at, 1)

    def bad(x: np.ndarray) -> bool:
        return not np.all(np.isfinite(x)) or np.max(np.abs(x)) > escape_bound or not np.all(np.isfinite(law_at(x)))

    steps = 0
    while solver.status == "running":
        if steps >= max_steps:
            success, t_escape = False, None
            message = (f"gave up after max_steps = {max_steps} solver steps at t = {solver.t:.6g} s of {t_final:g} s "
                       f"(last step {solver.step_size:.3g} s): the closed loop is stiff for {method} (a large gain) or "
                       "max_step is small; try method='Radau' or 'LSODA', or a larger max_steps")
            break
        steps += 1
        t_prev = solver.t
        try:
            status = solver.step()
        except _NonFinite as exc:
            # the solver keeps its last accepted state when a stage evaluation raises
            if solver.t > ts[-1]:
                while k < grid.size and grid[k] < solver.t:
                    ts.append(grid[k])
                    xs_out.append(solver.dense_output()(grid[k]) if solver.t_old is not None else solver.y.copy())
                    k += 1
                ts.append(float(solver.t))
                xs_out.append(solver.y.copy())
            return _stopped(system, exc, ts, xs_out, h_fun, law_at, int(solver.nfev))
        if solver.status == "failed" or status is not None:
            success = False
            t_escape = float(solver.t)
            message = f"solver failed at t = {solver.t:.6g} s ({status}); state {np.array2string(solver.y, precision=4)}"
            break
        dense = solver.dense_output()
        if bad(solver.y):
            lo, hi = t_prev, solver.t
            for _ in range(_BISECT_STEPS):
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if bad(dense(mid)) else (mid, hi)
            while k < grid.size and grid[k] < lo:
                ts.append(grid[k])
                xs_out.append(dense(grid[k]))
                k += 1
            x_last = dense(lo)
            ts.append(lo)
            xs_out.append(x_last)
            success, t_escape = False, float(hi)
            worst = int(np.argmax(np.abs(np.nan_to_num(x_last, nan=np.inf))))
            if np.all(np.isfinite(x_last)) and np.max(np.abs(x_last)) <= escape_bound and not np.all(np.isfinite(law_at(dense(hi)))):
                message = f"the law is not finite at t = {hi:.6g} s (a singular set); state {np.array2string(x_last, precision=4)}"
            else:
                message = (f"finite escape: {system.states[worst]} left |{system.states[worst]}| <= {escape_bound:g} "
                           f"at t = {hi:.6g} s ({system.states[worst]} = {x_last[worst]:.4g})")
            break
        while k < grid.size and grid[k] <= solver.t:
            ts.append(grid[k])
            xs_out.append(dense(grid[k]))
            k += 1
    return _result(system, ts, xs_out, h_fun, law_at, success, message, t_escape, int(solver.nfev))


def _result(system, ts, xs_out, h_fun, law_at, success, message, t_escape, nfev) -> SimulationResult:
    t = np.asarray(ts, dtype=float)
    x = np.asarray(xs_out, dtype=float).reshape(len(ts), system.n)
    with np.errstate(all="ignore"):
        y = np.array([np.asarray(h_fun(xi), dtype=float).reshape(system.p) for xi in x]).reshape(len(ts), system.p)
        u = np.array([law_at(xi) for xi in x]).reshape(len(ts), system.m)
    return SimulationResult(t, x, y, u, success, message, t_escape, nfev)


def _stopped(system, exc: _NonFinite, ts, xs_out, h_fun, law_at, nfev) -> SimulationResult:
    message = (f"{exc.what} is not finite at t = {exc.t:.6g} s, state {np.array2string(exc.x, precision=4)} "
               f"(a division by zero, a log or square root of a negative number, or a singular set); "
               f"stopped, the samples up to t = {ts[-1]:.6g} s are kept")
    return _result(system, ts, xs_out, h_fun, law_at, False, message, exc.t, nfev)
