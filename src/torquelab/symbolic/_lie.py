"""Lie derivatives and brackets, relative degree, input-state linearizability.

Conventions: ``L_f h = dh/dx f``; ``[f, g] = dg/dx f - df/dx g`` and
``ad_f^k g = [f, ad_f^(k-1) g]`` (Isidori; Khalil). The relative degree of
output ``y_i`` is the smallest ``r_i`` with ``L_G L_f^(r_i - 1) h_i`` not
identically zero; it is *defined at* ``x0`` when that row does not vanish
there (the lower-order rows vanish identically).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import combinations
from typing import Any

import numpy as np
import sympy as sp

from .._validation import check_vector, strict_kwargs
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
    "InputStateLinearizability",
    "input_state_linearizability",
]


def _col(v: Any) -> sp.Matrix:
    return sp.Matrix(v).reshape(len(v), 1) if not isinstance(v, sp.MatrixBase) else sp.Matrix(v).reshape(len(v), 1)


@strict_kwargs
def lie_derivative(h: Any, f: Any, states: Sequence[sp.Symbol], order: int = 1) -> sp.Expr:
    """``L_f^order h``: the Lie derivative of the scalar ``h`` along ``f``.

    Parameters
    ----------
    h : sympy expression
    f : sequence or sympy Matrix, length n
    states : sequence of sympy.Symbol, length n
    order : int, >= 0

    Returns
    -------
    sympy.Expr
    """
    if isinstance(order, bool) or not isinstance(order, int) or order < 0:
        raise ValueError(f"order: expected an integer >= 0, got {order!r}")
    f = _col(f)
    if len(f) != len(states):
        raise ValueError(f"f: expected {len(states)} entries (one per state), got {len(f)}")
    out = sp.sympify(h)
    for _ in range(order):
        out = simplify(sum(sp.diff(out, x) * fi for x, fi in zip(states, f)))
    return out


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
    f, g = _col(f), _col(g)
    X = sp.Matrix(states)
    return (g.jacobian(X) * f - f.jacobian(X) * g).applyfunc(simplify)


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
    out = _col(g)
    for _ in range(k):
        out = lie_bracket(f, out, states)
    return out


@dataclass(frozen=True)
class SingularSet:
    """The states where the relative degree is not defined.

    Attributes
    ----------
    condition : sympy.Expr
        The set is ``{x : condition(x) = 0}`` (the decoupling term, or the
        determinant of the decoupling matrix); ``0`` never vanishes... see ``empty``.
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
        """
        x = check_vector(x, "x", len(self.states))
        subs = {**dict(zip(self.states, x)), **(params or {})}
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
    if condition.free_symbols.isdisjoint(states):
        nonzero = condition.is_zero is False or (condition.is_number and condition != 0)
        if nonzero:
            return SingularSet(condition, True, (), states)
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

    def report(self) -> str:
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


def _params_subs(system: ControlAffineSystem) -> dict:
    return system.param_values()


@strict_kwargs
def analyze_relative_degree(system: ControlAffineSystem) -> RelativeDegree:
    """Generic (vector) relative degree, decoupling matrix and singular set.

    Parameters
    ----------
    system : ControlAffineSystem

    Returns
    -------
    RelativeDegree
    """
    if not isinstance(system, ControlAffineSystem):
        raise ValueError(f"system: expected a ControlAffineSystem, got {type(system).__name__}")
    X = sp.Matrix(system.states)
    degrees, rows, drift, chains = [], [], [], []
    for i in range(system.p):
        term = simplify(system.h[i])
        chain = []
        found = None
        for k in range(system.n):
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
    if not isinstance(system, ControlAffineSystem):
        raise ValueError(f"system: expected a ControlAffineSystem, got {type(system).__name__}")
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
    info = analyze_relative_degree(system)
    if not info.defined:
        return None
    if at is not None and not _at_point(info, system, at):
        return None
    return info.degrees


@dataclass(frozen=True)
class InputStateLinearizability:
    """The input-state (full state) linearizability test, single input.

    Attributes
    ----------
    distribution : tuple of sympy.Matrix
        ``g, ad_f g, ..., ad_f^(n-1) g``.
    rank : int
        Generic rank of the controllability matrix ``[g, ad_f g, ..., ad_f^(n-1) g]``.
    rank_condition : sympy.Expr
        Its determinant; the rank drops where it vanishes.
    involutive : bool
        Whether ``span{g, ..., ad_f^(n-2) g}`` is involutive (generically).
    linearizable : bool
        ``rank == n`` and ``involutive``.
    output : sympy.Expr or None
        A function ``lambda(x)`` with relative degree n, when found among the
        candidates (the states, the given output); ``None`` otherwise.
    reason : str
    """

    distribution: tuple
    rank: int
    rank_condition: sp.Expr
    involutive: bool
    linearizable: bool
    output: sp.Expr | None
    reason: str

    def report(self) -> str:
        """The test as text."""
        lines = ["input-state linearizability (single input):"]
        for k, v in enumerate(self.distribution):
            lines.append(f"  ad_f^{k} g = {sp.sstr(list(v))}")
        lines.append(f"  rank of [g, ad_f g, ...] = {self.rank} (det = {sp.sstr(self.rank_condition)})")
        lines.append(f"  span{{g, ..., ad_f^(n-2) g}} involutive: {self.involutive}")
        lines.append(f"  verdict: {self.reason}")
        if self.output is not None:
            lines.append(f"  an output of relative degree n: lambda(x) = {sp.sstr(self.output)}")
        return "\n".join(lines)


def _in_span(vectors: list, w: sp.Matrix) -> bool:
    """Whether ``w`` lies (generically) in the span of ``vectors``."""
    base = sp.Matrix.hstack(*vectors)
    rank = _generic_rank(base)
    return _generic_rank(sp.Matrix.hstack(base, w)) == rank


def _generic_rank(A: sp.Matrix) -> int:
    """Rank at a random point (generic rank), exact in rationals."""
    rng = np.random.default_rng(7)
    best = 0
    for _ in range(3):
        subs = {s: sp.Rational(int(rng.integers(3, 97)), int(rng.integers(5, 53))) for s in A.free_symbols}
        best = max(best, A.subs(subs).rank(simplify=True))
    return best


@strict_kwargs
def input_state_linearizability(system: ControlAffineSystem) -> InputStateLinearizability:
    """Test whether a single-input system is input-state linearizable.

    The test (Isidori, Thm 4.2.3; Spong, Hutchinson & Vidyasagar, Thm 12.2):
    ``[g, ad_f g, ..., ad_f^(n-1) g]`` has rank n and ``span{g, ...,
    ad_f^(n-2) g}`` is involutive. Then an output ``lambda(x)`` with
    ``L_(ad_f^k g) lambda = 0`` for k < n-1 has relative degree n; the states
    and the system's own output are tried as candidates.

    Parameters
    ----------
    system : ControlAffineSystem
        With one input.

    Returns
    -------
    InputStateLinearizability
    """
    if not isinstance(system, ControlAffineSystem):
        raise ValueError(f"system: expected a ControlAffineSystem, got {type(system).__name__}")
    if system.m != 1:
        raise ValueError(f"system: expected one input for the input-state test, got {system.m}")
    n, xs = system.n, system.states
    g = sp.Matrix(system.G[:, 0])
    dist = [g]
    for _ in range(n - 1):
        dist.append(lie_bracket(system.f, dist[-1], xs))
    C = sp.Matrix.hstack(*dist)
    det = simplify(C.det())
    rank = _generic_rank(C)
    lower = dist[: n - 1]
    involutive = True
    for a, b in combinations(range(len(lower)), 2):
        if not _in_span(lower, lie_bracket(lower[a], lower[b], xs)):
            involutive = False
            break
    linearizable = rank == n and involutive
    output = None
    if linearizable:
        candidates = [*xs, *system.h]
        for lam in candidates:
            grad = sp.Matrix([lam]).jacobian(sp.Matrix(xs))
            if all(is_zero((grad * v)[0]) for v in lower) and not is_zero((grad * dist[-1])[0]):
                output = lam
                break
    if rank < n:
        reason = f"not input-state linearizable: the controllability distribution has rank {rank} < n = {n}"
    elif not involutive:
        reason = "not input-state linearizable: span{g, ..., ad_f^(n-2) g} is not involutive"
    else:
        where = "" if det.free_symbols.isdisjoint(xs) else f" where {sp.sstr(det)} != 0"
        reason = f"input-state linearizable{where} (rank n and involutive)"
        if output is None:
            reason += "; no output of relative degree n among the states or h (solve the PDE by hand)"
    return InputStateLinearizability(tuple(dist), rank, det, involutive, linearizable, output, reason)
