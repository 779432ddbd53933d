"""Byrnes-Isidori internal coordinates: ``eta(x)`` with ``L_g eta = 0``.

For one input and relative degree ``r < n``, coordinates ``(xi, eta)``
with ``xi = (h, L_f h, ..., L_f^(r-1) h)`` and ``n - r`` functions ``eta``
whose derivative along ``g`` vanishes put the system in the normal form
``eta' = q(xi, eta)``, free of the input (Isidori, Prop. 4.1.3; Khalil,
Sec. 13.2). The functions ``eta`` are first integrals of the vector field
``g``: solutions of the PDE ``L_g eta = 0``, found here by characteristics.

* A state ``x_j`` with ``g_j = 0`` is one already.
* Otherwise a component ``g_k`` that is a non-zero constant makes the flow of
  ``g`` reach the plane ``x_k = 0`` at the time ``t* = -x_k / g_k``; the
  other components of the flow, solved one at a time (each ``x_i' = g_i``
  whose right-hand side depends only on the time and components already
  solved is integrated; one that depends on ``x_i`` itself goes to
  ``sympy.dsolve``), evaluated at ``t*``, are ``n - 1`` independent first
  integrals (the point where the trajectory of ``g`` through x meets the plane).

From these candidates, ``n - r`` are chosen whose Jacobian with the output
chain is nonsingular (a constant determinant preferred, then states before
other functions). Each is checked: ``L_g eta`` must simplify to zero. When
no choice is found (no constant component of g, an ODE SymPy does not solve,
a singular Jacobian) the caller falls back to a pick of the original states
and says so.
"""

from __future__ import annotations

from itertools import combinations

import sympy as sp

from ._limits import Budget
from ._simplify import is_zero, simplify

__all__ = ["byrnes_isidori"]

_MAX_CHOICES = 200  # subsets of candidates tried before giving up (each costs one determinant)


def _flow_integrals(g: list, xs: tuple, budget: Budget) -> list:
    """First integrals of g from its flow to the plane x_k = 0, or [] when not solved."""
    n = len(xs)
    pivot = next((k for k in range(n) if g[k].is_number and not is_zero(g[k])), None)
    if pivot is None:
        return []
    t = sp.Dummy("t", real=True)
    tau = sp.Dummy("tau", real=True)
    solved = {xs[pivot]: xs[pivot] + g[pivot] * t}
    pending = [i for i in range(n) if i != pivot]
    while pending:
        budget.check("the flow of g (Byrnes-Isidori coordinates)")
        for i in pending:
            rhs = g[i].xreplace(solved)  # in t, the initial state and x_i(t) itself only through xs[i]
            others = rhs.free_symbols & {xs[j] for j in pending if j != i}
            if others:
                continue
            if not rhs.has(xs[i]):
                part = sp.integrate(rhs.subs(t, tau), (tau, 0, t))
                if part.has(sp.Integral):
                    return []
                solved[xs[i]] = xs[i] + part
            else:
                y = sp.Function("y")
                try:
                    sol = sp.dsolve(sp.Eq(y(t).diff(t), rhs.subs(xs[i], y(t))), y(t), ics={y(0): xs[i]})
                except (NotImplementedError, ValueError, TypeError):
                    return []
                if isinstance(sol, list) or sol.rhs.has(sp.Integral):
                    return []
                solved[xs[i]] = sol.rhs
            pending.remove(i)
            break
        else:
            return []  # coupled components: not solved one at a time
    at_plane = {t: -xs[pivot] / g[pivot]}
    return [simplify(solved[xs[i]].subs(at_plane)) for i in range(n) if i != pivot]


def byrnes_isidori(g: sp.Matrix, chain: list, xs: tuple, budget: Budget) -> tuple | None:
    """``n - r`` functions eta with ``L_g eta = 0`` and the Jacobian of (chain, eta), or None.

    Parameters
    ----------
    g : sympy.Matrix, shape (n, 1)
        The input vector field.
    chain : list of sympy.Expr, length r
        ``h, L_f h, ..., L_f^(r-1) h``.
    xs : tuple of sympy.Symbol, length n
    budget : Budget

    Returns
    -------
    tuple (eta, det) or None
        ``eta``: tuple of sympy.Expr (states where they suffice);
        ``det``: the determinant of ``d(chain, eta)/dx``.
    """
    n, r = len(xs), len(chain)
    X = sp.Matrix(xs)
    g = [simplify(e) for e in g]
    candidates = [x for x, gi in zip(xs, g) if is_zero(gi)]
    if len(candidates) < n - r:
        budget.check("the first integrals of g (Byrnes-Isidori coordinates)")
        for phi in _flow_integrals(g, xs, budget):
            if phi not in candidates and not phi.is_number:
                candidates.append(phi)
    candidates = [c for c in candidates if is_zero(sum(sp.diff(c, x) * gi for x, gi in zip(xs, g)))]
    generic = None
    for tried, S in enumerate(combinations(candidates, n - r)):
        if tried >= _MAX_CHOICES:
            break
        budget.check("choosing Byrnes-Isidori coordinates")
        det = simplify(sp.Matrix([*chain, *S]).jacobian(X).det())
        if is_zero(det):
            continue
        if det.free_symbols.isdisjoint(xs):
            return tuple(S), det
        generic = generic or (tuple(S), det)
    return generic
