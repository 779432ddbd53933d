"""Limits on the size of symbolic work, so that a small input cannot exhaust the machine.

SymPy expands, cancels and solves without bounds: ``(x1 + x2 + 1)**200``
fits in 16 characters and is still expanding after minutes, and
``((2**999)**999)**999`` asks for more memory than exists. Every expression
that enters the symbolic package (parsed from text, or handed over as a
SymPy object) is measured here before any expansion, and refused with a
``ValueError`` that names it, says what is too large and gives the limit.

The limits are far above what a hand-written model reaches: the lecture's
examples have degree 2 and a handful of terms, Spong's flexible joint 4
states and 6 terms per equation, and the 2-link arm from
:func:`torquelab.symbolic.lagrange` about 20 terms per entry of ``D^-1``.

The measure is an upper bound computed on the expression tree without
expanding anything: the polynomial degree (``(x + 1)**k``: ``k`` times the
degree of the base; a product: the sum; a quotient: numerator and
denominator together, as ``cancel`` sees them) and the number of terms the
full expansion can have (``(a_1 + ... + a_t)**k``: at most ``C(k + t - 1,
t - 1)`` monomials). Sines and cosines count their multiple angles, since
``expand_trig`` turns ``sin(k x)`` into a polynomial of degree ``k`` in
``sin x`` and ``cos x``.

Long steps (:func:`torquelab.symbolic.io_linearize`, the relative degree,
the zero dynamics) also carry a time budget, checked between steps: a run
that passes it stops with a ``ValueError`` saying where it was.
"""

from __future__ import annotations

import time
from math import ceil, comb

import sympy as sp

from .._validation import check_finite_scalar

__all__ = [
    "MAX_EXPRESSION_LENGTH",
    "MAX_EXPRESSION_NODES",
    "MAX_EXPRESSION_DEPTH",
    "MAX_DEGREE",
    "MAX_EXPANDED_TERMS",
    "MAX_INTERMEDIATE_TERMS",
    "MAX_CONSTANT_BITS",
    "TIME_BUDGET",
    "Budget",
    "check_expression",
    "check_growth",
]

#: Characters in one expression string.
MAX_EXPRESSION_LENGTH = 10_000
#: Tokens (names, numbers, operators) in one expression string, and nodes of one expression tree.
MAX_EXPRESSION_NODES = 2_000
#: Nesting depth of one expression (parentheses that group a sum or product, function calls,
#: unary signs). A chain ``a + b + c`` is one level; ``sin(cos(x))`` is three.
MAX_EXPRESSION_DEPTH = 50
#: Polynomial degree of one expression, an upper bound computed without expanding (also the
#: largest integer exponent of a non-constant base).
MAX_DEGREE = 50
#: Terms the full expansion of one input expression can have (upper bound).
MAX_EXPANDED_TERMS = 1_000
#: The same bound for the expressions the analysis builds (Lie derivatives, the law, the closed
#: loop) before each simplification: they grow with the relative degree, so the bound is wider.
MAX_INTERMEDIATE_TERMS = 20_000
#: Bits of the numerator or denominator of an exact number (4096 bits: about 1233 digits).
MAX_CONSTANT_BITS = 4_096
#: Seconds a long symbolic step may take (checked between steps) unless the caller gives another.
TIME_BUDGET = 120.0

_CAP = 10**15  # saturate the estimates: they only need to be compared with the limits
_TRIG = (sp.sin, sp.cos, sp.tan, sp.sinh, sp.cosh, sp.tanh)


class Budget:
    """A deadline for one long symbolic computation (created per call, never shared).

    Parameters
    ----------
    seconds : float or None
        Time allowed from now [s]; ``None``: no limit.
    what : str
        The computation, for the message (e.g. ``"io_linearize"``).
    """

    def __init__(self, seconds: float | None, what: str) -> None:
        self.seconds = None if seconds is None else check_finite_scalar(seconds, "time_budget", positive=True)
        self.what = what
        self._start = time.monotonic()

    def check(self, step: str) -> None:
        """Raise ``ValueError`` when the budget is spent.

        Parameters
        ----------
        step : str
            What is about to be done, for the message.
        """
        if self.seconds is None:
            return
        elapsed = time.monotonic() - self._start
        if elapsed > self.seconds:
            raise ValueError(
                f"{self.what}: gave up after {elapsed:.0f} s, over the time budget of {self.seconds:g} s "
                f"(time_budget), before {step}; the expressions are too large for a symbolic analysis "
                "(smaller degrees or fewer terms help), or pass a larger time_budget"
            )


def _bits(q: sp.Rational) -> int:
    return max(int(q.p).bit_length(), int(q.q).bit_length())


def _walk_limits(expr: sp.Basic, name: str) -> None:
    """Node count and depth, iteratively (a deep tree must not exhaust Python's stack)."""
    stack = [(expr, 1)]
    nodes = 0
    while stack:
        node, depth = stack.pop()
        nodes += 1
        if nodes > MAX_EXPRESSION_NODES:
            raise ValueError(
                f"{name}: expected an expression tree of at most MAX_EXPRESSION_NODES = {MAX_EXPRESSION_NODES} "
                f"nodes, got more (a hand-written model has far fewer)"
            )
        if depth > MAX_EXPRESSION_DEPTH:
            raise ValueError(
                f"{name}: expected an expression nested at most MAX_EXPRESSION_DEPTH = {MAX_EXPRESSION_DEPTH} "
                f"levels deep, got deeper"
            )
        if node.is_Rational and _bits(node) > MAX_CONSTANT_BITS:
            raise ValueError(
                f"{name}: expected exact numbers of at most MAX_CONSTANT_BITS = {MAX_CONSTANT_BITS} bits, "
                f"got one of {_bits(node)} bits"
            )
        if node in (sp.nan, sp.oo, -sp.oo, sp.zoo) or (node.is_Float and not node.is_finite):
            raise ValueError(f"{name}: expected finite constants, got {node} (in {_short(expr)})")
        stack.extend((arg, depth + 1) for arg in node.args)


def _short(expr: sp.Basic) -> str:
    text = sp.sstr(expr)
    return text if len(text) <= 80 else text[:77] + "..."


def _estimate(expr: sp.Basic) -> tuple[int, int]:
    """(degree, expanded terms) upper bounds, bottom-up over the distinct subtrees."""
    memo: dict = {}
    stack = [(expr, False)]
    while stack:  # post-order without recursion: children are estimated before their parent
        node, ready = stack.pop()
        if node in memo:
            continue
        if ready:
            memo[node] = _estimate_node(node, memo)
            continue
        stack.append((node, True))
        stack.extend((a, False) for a in node.args if a not in memo)
    return memo[expr]


def _estimate_node(node: sp.Basic, memo: dict) -> tuple[int, int]:
    if node.is_Symbol:
        return 1, 1
    if not node.args or node.is_number:
        return 0, 1
    parts = [memo[a] for a in node.args]
    if node.is_Add:
        return max(d for d, _ in parts), min(_CAP, sum(t for _, t in parts))
    if node.is_Mul:
        terms = 1
        for _, t in parts:
            terms = min(_CAP, terms * t)
        return min(_CAP, sum(d for d, _ in parts)), terms
    if node.is_Pow:
        (db, tb), _ = parts
        e = node.exp
        if e.is_Rational or e.is_Float:
            k = abs(float(e))
            whole = int(k)
            degree = min(_CAP, db * ceil(k)) if db else 0
            if degree > MAX_DEGREE or whole > _CAP:
                return int(degree), _CAP
            terms = comb(whole + tb - 1, tb - 1) if tb > 1 and whole > 0 else 1
            return int(degree), min(_CAP, terms)
        return 1, 1  # b**e with a symbolic exponent: a new variable for expansion
    if isinstance(node, _TRIG):
        # expand_trig: sin(a + b) has 2 products, sin(k a) is a polynomial of degree k in sin a, cos a
        terms = sp.Add.make_args(node.args[0])
        multiple, count = 0, 2 ** min(len(terms) - 1, 50)
        for term in terms:
            c, _ = term.as_coeff_Mul()
            k = max(1, int(min(abs(c), _CAP))) if c.is_Rational else 1
            multiple, count = multiple + k, count * k
        return min(_CAP, multiple), min(_CAP, count)
    return 1, 1  # exp, log, sqrt of a non-power...: an atom for expansion (its argument is bounded itself)


def check_expression(expr: sp.Basic, name: str) -> sp.Basic:
    """Refuse an input expression that is too large or not finite; return it unchanged.

    Parameters
    ----------
    expr : sympy.Basic
    name : str
        The argument, for the message (e.g. ``"f[1]"``).

    Returns
    -------
    sympy.Basic
        ``expr``.

    Raises
    ------
    ValueError
        Naming ``name``, the quantity over its limit and the limit: nodes,
        depth, constant size, non-finite constants (``oo``, ``nan``,
        ``zoo``), degree or expanded terms.
    """
    _walk_limits(expr, name)
    degree, terms = _estimate(expr)
    if degree > MAX_DEGREE:
        raise ValueError(
            f"{name}: expected a polynomial degree of at most MAX_DEGREE = {MAX_DEGREE}, got "
            f"{'more than ' + str(_CAP) if degree >= _CAP else degree} (in {_short(expr)})"
        )
    if terms > MAX_EXPANDED_TERMS:
        raise ValueError(
            f"{name}: expected at most MAX_EXPANDED_TERMS = {MAX_EXPANDED_TERMS} terms once expanded, got up to "
            f"{'more than ' + str(_CAP) if terms >= _CAP else terms} (in {_short(expr)})"
        )
    return expr


def check_growth(expr: sp.Basic, step: str) -> None:
    """Refuse to expand an expression the analysis built when its expansion would be too large.

    Parameters
    ----------
    expr : sympy.Basic
    step : str
        What is being simplified, for the message.

    Raises
    ------
    ValueError
        When the expansion could have more than ``MAX_INTERMEDIATE_TERMS``
        terms or a degree above ``4 * MAX_DEGREE``.
    """
    degree, terms = _estimate(expr)
    if terms > MAX_INTERMEDIATE_TERMS or degree > 4 * MAX_DEGREE:
        raise ValueError(
            f"{step}: an intermediate expression would expand to up to {terms} terms of degree up to {degree} "
            f"(limits MAX_INTERMEDIATE_TERMS = {MAX_INTERMEDIATE_TERMS}, 4 * MAX_DEGREE = {4 * MAX_DEGREE}); "
            "the system is too large for a symbolic analysis"
        )
