"""Bounded simplification and zero tests.

``sympy.simplify`` can run for minutes on a trigonometric expression. Here a
cheap chain is tried (cancel, then trigsimp for trigonometric terms) and the
question "is this identically zero?" is decided by evaluating at random
points first: one clearly non-zero value proves it is not zero; when every
sample vanishes, a symbolic simplification confirms, and failing that the
sampled verdict stands (a non-zero analytic function vanishing at several
random points has probability zero).

Both refuse, before expanding, an expression whose expansion could pass
``MAX_INTERMEDIATE_TERMS`` (see :mod:`._limits`), and take SymPy objects
only (``sympify(..., strict=True)``: a string is never parsed here).
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from ._limits import check_growth

__all__ = ["simplify", "is_zero"]

_SAMPLES = 6
_SAMPLE_DIGITS = 30
_ZERO_TOL = 1e-20  # relative to the size of the terms; 30-digit arithmetic leaves ~1e-28
_SEED = 20240613  # fixed: the verdict must not change between runs


def _reduce_pairs(expr: sp.Expr, pairs: list) -> sp.Expr:
    expr = sp.expand(expr)
    for s, c in pairs:
        if expr.has(s):
            terms = sp.Poly(expr, s).terms()
            expr = sp.expand(sum(k * s ** (e % 2) * (1 - c**2) ** (e // 2) for (e,), k in terms))
    return expr


def _trig_canonical(expr: sp.Expr) -> sp.Expr | None:
    """Sines and cosines of plain symbols as polynomial variables, reduced by ``s^2 + c^2 = 1``.

    Multiple angles are expanded first (``cos(q1 + q2)``, ``sin(2 q)``), the
    expression is put over one denominator, numerator and denominator are
    reduced to degree <= 1 in each sine, and common factors are cancelled.
    Returns None when some trigonometric argument is not a symbol.
    """
    expanded = sp.expand_trig(expr.rewrite(sp.cos, sp.sin) if expr.has(sp.tan) else expr)
    trig = expanded.atoms(sp.sin, sp.cos)
    if not all(t.args[0].is_Symbol for t in trig):
        return None
    angles = sorted({t.args[0] for t in trig}, key=str)
    pairs = [(sp.Dummy(f"s_{a}"), sp.Dummy(f"c_{a}")) for a in angles]
    forward = {}
    for a, (s_, c_) in zip(angles, pairs):
        forward[sp.sin(a)], forward[sp.cos(a)] = s_, c_
    rational = sp.cancel(sp.together(expanded.subs(forward)))
    num, den = sp.fraction(rational)
    num, den = _reduce_pairs(num, pairs), _reduce_pairs(den, pairs)
    out = sp.cancel(num / den)
    back = {v: k for k, v in forward.items()}
    return sp.factor_terms(out.subs(back))


def simplify(expr: sp.Expr) -> sp.Expr:
    """A bounded simplification: ``cancel`` for rational parts, a canonical sin/cos reduction when trigonometric."""
    expr = sp.sympify(expr, strict=True)
    if expr.is_number and not expr.free_symbols:
        return sp.nsimplify(expr) if expr.is_Float else expr
    check_growth(expr, "simplify")
    out = sp.cancel(sp.together(sp.expand(expr)))
    if out.has(sp.sin, sp.cos, sp.tan):
        try:
            trig = _trig_canonical(out)
        except (TypeError, ValueError, sp.PolynomialError, RecursionError):
            trig = None
        if trig is not None and sp.count_ops(trig) <= sp.count_ops(out):
            out = trig
        return out
    factored = sp.factor(out) if out.is_rational_function() else out
    return factored if sp.count_ops(factored) < sp.count_ops(out) else out


def _sample_values(expr: sp.Expr, rng: np.random.Generator) -> list[float]:
    symbols = sorted(expr.free_symbols, key=str)
    values = []
    for _ in range(_SAMPLES):
        point = {}
        for s in symbols:
            v = rng.uniform(0.3, 1.7)
            if not s.is_positive and rng.random() < 0.5:
                v = -v
            point[s] = sp.Float(v, _SAMPLE_DIGITS)
        value = sp.N(expr.subs(point), _SAMPLE_DIGITS)
        scale = sp.N(sum(abs(t.subs(point)) for t in sp.Add.make_args(sp.expand(expr))), _SAMPLE_DIGITS)
        if value.is_real is False or not value.is_number:
            values.append(float("inf"))
            continue
        try:
            values.append(abs(float(value)) / max(float(scale), 1e-300))
        except TypeError:
            values.append(float("inf"))
    return values


def is_zero(expr: sp.Expr) -> bool:
    """Whether ``expr`` is identically zero (for all values of its symbols)."""
    expr = sp.sympify(expr, strict=True)
    if expr == 0:
        return True
    if not expr.free_symbols:
        return bool(abs(sp.N(expr, _SAMPLE_DIGITS)) < _ZERO_TOL)
    check_growth(expr, "is_zero")
    expanded = sp.expand(expr)
    if expanded == 0:
        return True
    rng = np.random.default_rng(_SEED)
    values = _sample_values(expanded, rng)
    if any(v > _ZERO_TOL for v in values if np.isfinite(v)):
        return False
    return simplify(expanded) == 0 or all(np.isfinite(v) for v in values)
