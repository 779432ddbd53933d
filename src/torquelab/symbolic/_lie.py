"""Lie derivatives and brackets, relative degree (input-state linearizability: :mod:`._input_state`).

Conventions: ``L_f h = dh/dx f``; ``[f, g] = dg/dx f - df/dx g`` and
``ad_f^k g = [f, ad_f^(k-1) g]`` (Isidori; Khalil). The relative degree of
output ``y_i`` is the smallest ``r_i`` with ``L_G L_f^(r_i - 1) h_i`` not
identically zero; it is *defined at* ``x0`` when that row does not vanish
there (the lower-order rows vanish identically).

Every function here takes SymPy expressions (or numbers) and SymPy symbols
only: a string is refused, never handed to ``sympify`` (which evaluates it).
Parse text with :func:`torquelab.symbolic.parse_expression` first.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp

from .._validation import check_finite_scalar, check_int, check_vector, strict_kwargs
from ._limits import TIME_BUDGET, Budget
from ._parse import as_expression
from ._simplify import is_zero, simplify
from ._system import ControlAffineSystem

__all__ = [
    "lie_derivative",
    "lie_bracket",
    "ad",
    "relative_degree",
    "vector_relative_degree",
    "RelativeDegree",
    "analyze_relative_degree",
    "SingularSet",
]


def _states(states: Any) -> tuple[sp.Symbol, ...]:
    if isinstance(states, (str, bytes)) or not isinstance(states, Sequence) or not states:
        raise ValueError(f"states: expected a non-empty sequence of SymPy symbols, got {states!r}")
    for k, x in enumerate(states):
        if not isinstance(x, sp.Symbol):
            raise ValueError(f"states[{k}]: expected a SymPy symbol (e.g. from system.states), got {x!r}")
    return tuple(states)


def _field(v: Any, name: str, n: int) -> sp.Matrix:
    """A vector field as an (n, 1) matrix of checked expressions (strings refused)."""
    if isinstance(v, sp.MatrixBase):
        if 1 not in v.shape:
            raise ValueError(f"{name}: expected a vector of {n} expressions, got a matrix of shape {v.shape}")
        v = list(v)
    if isinstance(v, (str, bytes)) or not isinstance(v, Sequence):
        raise ValueError(f"{name}: expected a sequence of {n} expressions (one per state), got {v!r}")
    if len(v) != n:
        raise ValueError(f"{name}: expected {n} entries (one per state), got {len(v)}")
    return sp.Matrix([as_expression(e, f"{name}[{i}]") for i, e in enumerate(v)])


def _order(k: Any, name: str) -> int:
    return check_int(k, name, minimum=0)


@strict_kwargs
def lie_derivative(h: Any, f: Any, states: Sequence[sp.Symbol], order: int = 1) -> sp.Expr:
    """``L_f^order h``: the Lie derivative of the scalar ``h`` along ``f``.

    Parameters
    ----------
    h : sympy.Expr or number
        A scalar (not a matrix, not a string).
    f : sequence or sympy Matrix, length n
    states : sequence of sympy.Symbol, length n
    order : int, >= 0

    Returns
    -------
    sympy.Expr
        Always a scalar expression.
    """
    order = _order(order, "order")
    states = _states(states)
    h = as_expression(h, "h")
    f = _field(f, "f", len(states))
    out = h
    for _ in range(order):
        out = simplify(sum(sp.diff(out, x) * fi for x, fi in zip(states, f)))
    return out


@strict_kwargs
def lie_bracket(f: Any, g: Any, states: Sequence[sp.Symbol]) -> sp.Matrix:
    """The Lie bracket ``[f, g] = dg/dx f - df/dx g``.

    Parameters
    ----------
    f, g : sequence or sympy Matrix, length n
    states : sequence of sympy.Symbol, length n

    Returns
    -------
    sympy.Matrix, shape (n, 1)
    """
    states = _states(states)
    return _bracket(_field(f, "f", len(states)), _field(g, "g", len(states)), states)


def _bracket(f: sp.Matrix, g: sp.Matrix, states: tuple) -> sp.Matrix:
    X = sp.Matrix(states)
    return (g.jacobian(X) * f - f.jacobian(X) * g).applyfunc(simplify)


@strict_kwargs
def ad(f: Any, g: Any, states: Sequence[sp.Symbol], k: int = 1) -> sp.Matrix:
    """``ad_f^k g``: ``k`` nested brackets ``[f, [f, ... g]]`` (``ad_f^0 g = g``).

    Parameters
    ----------
    f, g : sequence or sympy Matrix, length n
    states : sequence of sympy.Symbol, length n
    k : int, >= 0

    Returns
    -------
    sympy.Matrix, shape (n, 1)
    """
    k = _order(k, "k")
    states = _states(states)
    f, out = _field(f, "f", len(states)), _field(g, "g", len(states))
    for _ in range(k):
        out = _bracket(f, out, states)
    return out


@dataclass(frozen=True)
class SingularSet:
    """The states where the relative degree is not defined.

    Attributes
    ----------
    condition : sympy.Expr
        The set is ``{x : condition(x) = 0}`` (the decoupling term, or the
        determinant of the decoupling matrix).
    empty : bool
        True when the condition is a non-zero constant (under the
        parameters' sign assumptions): the relative degree is defined everywhere.
    pieces : tuple of dict
        Solutions of ``condition = 0`` (each a mapping state -> expression),
        when SymPy finds them; empty when ``empty`` or not solved.
    states : tuple of sympy.Symbol
    """

    condition: sp.Expr
    empty: bool
    pieces: tuple
    states: tuple

    def contains(self, x: Any, params: Mapping[sp.Symbol, float] | None = None, *, tol: float = 1e-9) -> bool:
        """Whether a numeric state lies in the set.

        Parameters
        ----------
        x : array_like, shape (n,)
        params : mapping of sympy.Symbol to float, optional
            Values of parameters in the condition.
        tol : float
            ``|condition(x)| <= tol`` counts as zero.

        Returns
        -------
        bool
        """
        x = check_vector(x, "x", len(self.states))
        if params is not None and not isinstance(params, Mapping):
            raise ValueError(f"params: expected a mapping of SymPy symbols to numbers, got {params!r}")
        values = {}
        for key, value in (params or {}).items():
            if not isinstance(key, sp.Symbol):
                raise ValueError(f"params: expected SymPy symbols as keys (e.g. from system.params), got {key!r}")
            values[key] = check_finite_scalar(value, f"params[{key}]")  # never a string: subs would sympify it
        subs = {**dict(zip(self.states, x)), **values}
        value = complex(sp.N(self.condition.subs(subs)))
        return abs(value) <= tol

    def __str__(self) -> str:
        if self.empty:
            return "empty (the relative degree is defined at every state)"
        if self.pieces:
            parts = [" and ".join(f"{k} = {sp.sstr(v)}" for k, v in piece.items()) for piece in self.pieces]
            return "{x : " + " or ".join(parts) + "}" + f"  (where {sp.sstr(self.condition)} = 0)"
        return "{x : " + sp.sstr(self.condition) + " = 0}"


def _singular_set(condition: sp.Expr, states: tuple) -> SingularSet:
    condition = simplify(condition)
    pieces: tuple = ()
    numerator = sp.numer(sp.together(condition))
    if numerator.free_symbols.isdisjoint(states) and not is_zero(numerator):
        return SingularSet(condition, True, (), states)  # e.g. det D^-1 = 1/det D: never zero
    try:
        solved = sp.solve(numerator, [s for s in states if numerator.has(s)], dict=True)
        pieces = tuple(solved)
    except (NotImplementedError, ValueError, TypeError):
        pieces = ()
    return SingularSet(condition, False, pieces, states)


@dataclass(frozen=True)
class RelativeDegree:
    """Vector relative degree of a system, with its decoupling matrix.

    Attributes
    ----------
    degrees : tuple of int or None
        ``r_i`` per output; ``None`` where the inputs never reach the output
        (``L_G L_f^k h_i`` vanishes identically for k < n).
    decoupling : sympy.Matrix, shape (p, m)
        Row i: ``L_G L_f^(r_i - 1) h_i`` (for one input and one output, the
        1x1 decoupling term).
    drift : sympy.Matrix, shape (p, 1)
        Row i: ``L_f^(r_i) h_i``, so that ``y_i^(r_i) = drift_i + decoupling_i u``.
    chain : tuple of tuple of sympy.Expr
        ``(h_i, L_f h_i, ..., L_f^(r_i - 1) h_i)`` per output.
    singular_set : SingularSet
        Where the decoupling term vanishes (or the decoupling matrix is singular).
    """

    degrees: tuple
    decoupling: sp.Matrix
    drift: sp.Matrix
    chain: tuple
    singular_set: SingularSet

    @property
    def defined(self) -> bool:
        """Whether every output has a finite relative degree and, for p = m, the matrix is not identically singular."""
        if any(r is None for r in self.degrees):
            return False
        if self.decoupling.shape[0] == self.decoupling.shape[1]:
            return not is_zero(self.decoupling.det())
        return True

    @property
    def text(self) -> str:
        """The relative degree, decoupling term and singular set as text."""
        lines = []
        if len(self.degrees) == 1:
            r = self.degrees[0]
            if r is None:
                return "relative degree: not defined (the input does not affect the output)"
            lines.append(f"relative degree r = {r} (generically)")
            for k, term in enumerate(self.chain[0]):
                lines.append(f"  L_f^{k} h = {sp.sstr(term)}")
            lines.append(f"  L_f^{r} h = {sp.sstr(self.drift[0])}")
            lines.append(f"  L_g L_f^{r - 1} h = {sp.sstr(self.decoupling[0, 0])}")
        else:
            lines.append(f"vector relative degree {tuple(self.degrees)} (generically)")
            lines.append(f"  decoupling matrix A(x) = {sp.sstr(self.decoupling)}")
        lines.append(f"  not defined on the singular set: {self.singular_set}")
        return "\n".join(lines)


def _check_system(system: Any) -> ControlAffineSystem:
    if not isinstance(system, ControlAffineSystem):
        raise ValueError(f"system: expected a ControlAffineSystem, got {type(system).__name__}")
    return system


@strict_kwargs
def analyze_relative_degree(system: ControlAffineSystem, *, time_budget: float | None = TIME_BUDGET) -> RelativeDegree:
    """Generic (vector) relative degree, decoupling matrix and singular set.

    Parameters
    ----------
    system : ControlAffineSystem
    time_budget : float or None
        Seconds allowed (checked between steps; ``None``: no limit).
        Default ``TIME_BUDGET``.

    Returns
    -------
    RelativeDegree

    Raises
    ------
    ValueError
        When the time budget is spent, or an intermediate expression grows
        past ``MAX_INTERMEDIATE_TERMS``.
    """
    return _analyze(_check_system(system), Budget(time_budget, "analyze_relative_degree"))


def _analyze(system: ControlAffineSystem, budget: Budget) -> RelativeDegree:
    X = sp.Matrix(system.states)
    degrees, rows, drift, chains = [], [], [], []
    for i in range(system.p):
        term = simplify(system.h[i])
        chain = []
        found = None
        for k in range(system.n):
            budget.check(f"L_f^{k} h[{i}]")
            chain.append(term)
            grad = sp.Matrix([term]).jacobian(X)
            row = (grad * system.G).applyfunc(simplify)
            lf = simplify((grad * system.f)[0])
            if not all(is_zero(e) for e in row):
                found = k + 1
                rows.append(row)
                drift.append(lf)
                break
            term = lf
        degrees.append(found)
        if found is None:
            rows.append(sp.zeros(1, system.m))
            drift.append(sp.Integer(0))
        chains.append(tuple(chain[: found if found else len(chain)]))
    A = sp.Matrix.vstack(*rows)
    budget.check("the singular set")
    if A.shape[0] == A.shape[1]:
        condition = A[0, 0] if A.shape == (1, 1) else simplify(A.det())
    else:
        # non-square: full row rank fails where all maximal minors vanish; report the Gram determinant
        condition = simplify((A * A.T).det()) if A.shape[0] < A.shape[1] else simplify((A.T * A).det())
    if any(r is None for r in degrees):
        singular = SingularSet(sp.Integer(0), False, (), system.states)
    else:
        singular = _singular_set(condition, system.states)
    return RelativeDegree(tuple(degrees), A, sp.Matrix(drift), tuple(chains), singular)


def _at_point(info: RelativeDegree, system: ControlAffineSystem, at: Any) -> bool:
    x = check_vector(at, "at", system.n)
    if any(r is None for r in info.degrees):
        return False
    if info.singular_set.empty:
        return True
    missing = [s for s, v in system.params.items() if v is None and info.singular_set.condition.has(s)]
    if missing:
        raise ValueError(f"at: the singular set depends on parameters without values {list(map(str, missing))}")
    return not info.singular_set.contains(x, system.param_values())


@strict_kwargs
def relative_degree(system: ControlAffineSystem, *, at: Any = None) -> int | None:
    """Relative degree of a single-output system.

    Parameters
    ----------
    system : ControlAffineSystem
        With one output (use :func:`vector_relative_degree` for several).
    at : array_like, shape (n,), optional
        A state. Without it, the generic relative degree.

    Returns
    -------
    int or None
        ``r``; ``None`` when the input never affects the output, or (with
        ``at``) when the relative degree is not defined at that state, i.e.
        the state lies in the singular set where ``L_g L_f^(r-1) h = 0``.
    """
    _check_system(system)
    if system.p != 1:
        raise ValueError(f"system: expected one output, got {system.p} (use vector_relative_degree)")
    info = analyze_relative_degree(system)
    if at is not None and not _at_point(info, system, at):
        return None
    return info.degrees[0]


@strict_kwargs
def vector_relative_degree(system: ControlAffineSystem, *, at: Any = None) -> tuple | None:
    """Vector relative degree ``(r_1, ..., r_p)``.

    Parameters
    ----------
    system : ControlAffineSystem
    at : array_like, shape (n,), optional
        A state; the relative degree is defined there when the decoupling
        matrix has full rank there.

    Returns
    -------
    tuple of int, or None
        ``None`` when not defined (at ``at``, or anywhere).
    """
    info = analyze_relative_degree(_check_system(system))
    if not info.defined:
        return None
    if at is not None and not _at_point(info, system, at):
        return None
    return info.degrees


def _generic_rank(A: sp.Matrix) -> int:
    """Rank at a random point (generic rank), exact in rationals."""
    rng = np.random.default_rng(7)
    best = 0
    for _ in range(3):
        subs = {s: sp.Rational(int(rng.integers(3, 97)), int(rng.integers(5, 53))) for s in A.free_symbols}
        best = max(best, A.subs(subs).rank(simplify=True))
    return best
