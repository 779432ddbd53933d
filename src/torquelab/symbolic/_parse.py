"""Safe parsing of expressions that come from files users download and share.

``sympy.sympify`` and ``sympy.parse_expr`` call ``eval``; a shared system file
could then run any Python. Here the text is parsed by :mod:`ast` only and the
tree is walked against a whitelist: numbers, the declared names, arithmetic
(``+ - * / **`` and unary ``+ -``), and calls of a fixed set of functions by
their bare name. Anything else (attribute access, subscripts, keyword
arguments, lambdas, comprehensions, strings, undeclared names, ...) is
refused with a ``ValueError`` naming the offending token. Nothing is ever
evaluated by Python; the SymPy expression is built node by node.

Size is bounded before SymPy does any work (see :mod:`._limits`): the length
of the text, its number of tokens, the nesting depth, the size of exact
numbers (checked before a power of numbers is computed), the exponents, and
then the degree and expanded size of the result. Non-finite numbers
(``1e400``, ``nan``, ``inf``, a division by zero) are refused.

:func:`as_expression` is the other door: it takes SymPy objects and plain
numbers from Python code, applies the same limits, and refuses strings (which
SymPy's own ``sympify`` would evaluate).
"""

from __future__ import annotations

import ast
import math
import re
from collections.abc import Mapping
from typing import Any

import numpy as np
import sympy as sp

from ._limits import (
    MAX_CONSTANT_BITS,
    MAX_DEGREE,
    MAX_EXPRESSION_DEPTH,
    MAX_EXPRESSION_LENGTH,
    MAX_EXPRESSION_NODES,
    check_expression,
)

__all__ = ["ALLOWED_FUNCTIONS", "parse_expression", "as_expression"]

#: Functions an expression may call, by name, with their arity.
ALLOWED_FUNCTIONS: Mapping[str, tuple[object, int]] = {
    "sin": (sp.sin, 1),
    "cos": (sp.cos, 1),
    "tan": (sp.tan, 1),
    "asin": (sp.asin, 1),
    "acos": (sp.acos, 1),
    "atan": (sp.atan, 1),
    "atan2": (sp.atan2, 2),
    "sinh": (sp.sinh, 1),
    "cosh": (sp.cosh, 1),
    "tanh": (sp.tanh, 1),
    "exp": (sp.exp, 1),
    "log": (sp.log, 1),
    "sqrt": (sp.sqrt, 1),
    "abs": (sp.Abs, 1),
    "sign": (sp.sign, 1),
}

#: Named constants an expression may use.
ALLOWED_CONSTANTS: Mapping[str, sp.Expr] = {"pi": sp.pi, "E": sp.E}

_TOKEN = re.compile(r"[A-Za-z_][A-Za-z_0-9]*|[0-9.]+(?:[eE][-+]?[0-9]+)?|\*\*|\S")

_BINARY = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}
# a left-nested chain of one family (a + b - c, a * b / c) is one level of nesting, not one per operator
_FAMILY = {ast.Add: "add", ast.Sub: "add", ast.Mult: "mul", ast.Div: "mul"}


def _token(node: ast.AST, text: str) -> str:
    segment = ast.get_source_segment(text, node)
    if not segment:
        return type(node).__name__
    return segment if len(segment) <= 60 else segment[:57] + "..."


def _family(node: ast.AST) -> str | None:
    return _FAMILY.get(type(node.op)) if isinstance(node, ast.BinOp) else None


def _depth_and_nodes(tree: ast.AST) -> tuple[int, int]:
    """Nesting depth (chains of one family count once) and node count, without recursion."""
    deepest, nodes = 0, 0
    stack = [(tree, 1)]
    while stack:
        node, depth = stack.pop()
        nodes += 1
        deepest = max(deepest, depth)
        if depth > MAX_EXPRESSION_DEPTH:
            break
        fam = _family(node)
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.expr_context, ast.operator, ast.unaryop)):
                continue
            same = fam is not None and child is node.left and _family(child) == fam
            stack.append((child, depth if same else depth + 1))
    return deepest, nodes


_DIGITS = re.compile(r"(?<![A-Za-z_0-9])[0-9][0-9_]*")  # a literal's digits, not the tail of a name
# digits of the largest literal MAX_CONSTANT_BITS admits (4096 bits: 1234 digits); a longer run of
# digits is refused from the text, before int() meets Python's 4300-digit conversion limit
_MAX_DIGITS = math.ceil(MAX_CONSTANT_BITS * math.log10(2)) + 1


def _bits(q: sp.Rational) -> int:
    return max(int(q.p).bit_length(), int(q.q).bit_length())


def _number(value: float | int, name: str, token: str) -> sp.Expr:
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}: expected an expression (string or number), got {value!r}")
    if isinstance(value, (int, np.integer)):
        out = sp.Integer(int(value))
    else:
        if not math.isfinite(value):
            raise ValueError(f"{name}: refused token {token!r}: expected a finite number, got {float(value)}")
        out = sp.nsimplify(float(value), rational=True)
    if _bits(out) > MAX_CONSTANT_BITS:
        raise ValueError(f"{name}: refused token {token!r}: numbers are limited to MAX_CONSTANT_BITS = "
                         f"{MAX_CONSTANT_BITS} bits, got {_bits(out)}")
    return out


def parse_expression(text: str, symbols: Mapping[str, sp.Symbol], *, name: str = "expression") -> sp.Expr:
    """Parse ``text`` into a SymPy expression without evaluating any Python.

    Parameters
    ----------
    text : str or number
        The expression, e.g. ``"x1*x2 - sin(x1)"``. ``^`` is read as a power.
        A plain int or finite float is accepted as a constant.
    symbols : mapping of str to sympy.Symbol
        The names the expression may use (states, inputs, parameters).
    name : str
        What the expression is, for error messages (e.g. ``"f[1]"``).

    Returns
    -------
    sympy.Expr

    Raises
    ------
    ValueError
        On a syntax error, or on any token outside the whitelist (named in
        the message): undeclared names, attribute access, subscripts,
        keyword arguments, strings, comparisons, other functions. Also on
        an expression over the size limits of :mod:`torquelab.symbolic`
        (``MAX_EXPRESSION_LENGTH`` characters, ``MAX_EXPRESSION_NODES``
        tokens, ``MAX_EXPRESSION_DEPTH`` levels, ``MAX_CONSTANT_BITS`` per
        number, ``MAX_DEGREE``, ``MAX_EXPANDED_TERMS``) and on non-finite
        numbers; the message gives the limit.
    """
    if isinstance(text, (bool, np.bool_)):
        raise ValueError(f"{name}: expected an expression (string or number), got {text!r}")
    if isinstance(text, (int, float, np.integer, np.floating)):
        return _number(text, name, repr(text))
    if not isinstance(text, str):
        raise ValueError(f"{name}: expected an expression (string or number), got {type(text).__name__}")
    if not isinstance(symbols, Mapping) or not all(isinstance(k, str) and isinstance(v, sp.Symbol) for k, v in symbols.items()):
        raise ValueError(f"symbols: expected a mapping of names to SymPy symbols, got {symbols!r}")
    if len(text) > MAX_EXPRESSION_LENGTH:
        raise ValueError(f"{name}: expected at most MAX_EXPRESSION_LENGTH = {MAX_EXPRESSION_LENGTH} characters, "
                         f"got {len(text)}")
    source = text.replace("^", "**").strip()
    if not source:
        raise ValueError(f"{name}: expected an expression, got an empty string")
    longest = max((len(m) for m in _DIGITS.findall(source)), default=0)
    if longest > _MAX_DIGITS:  # before Python's parser converts it (its own limit names no field)
        raise ValueError(f"{name}: numbers are limited to MAX_CONSTANT_BITS = {MAX_CONSTANT_BITS} bits (about "
                         f"{_MAX_DIGITS} digits), got a literal of {longest} digits")
    tokens = sum(1 for _ in _TOKEN.finditer(source))
    if tokens > MAX_EXPRESSION_NODES:
        raise ValueError(f"{name}: expected at most MAX_EXPRESSION_NODES = {MAX_EXPRESSION_NODES} names, numbers "
                         f"and operators, got {tokens} (a hand-written model has far fewer)")
    try:
        tree = ast.parse(source, mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"{name}: invalid expression {_short(text)!r} ({exc.msg})") from None
    except (RecursionError, MemoryError):
        raise ValueError(f"{name}: expected an expression nested at most MAX_EXPRESSION_DEPTH = "
                         f"{MAX_EXPRESSION_DEPTH} levels deep, got one too deep for Python's parser") from None
    depth, _ = _depth_and_nodes(tree.body)
    if depth > MAX_EXPRESSION_DEPTH:
        raise ValueError(f"{name}: expected an expression nested at most MAX_EXPRESSION_DEPTH = "
                         f"{MAX_EXPRESSION_DEPTH} levels deep (parentheses, calls, signs), got deeper")
    for key in symbols:
        if key in ALLOWED_FUNCTIONS or key in ALLOWED_CONSTANTS:
            raise ValueError(f"{name}: the symbol name {key!r} clashes with a built-in function or constant")

    def combine(node: ast.BinOp, left: sp.Expr, right: sp.Expr) -> sp.Expr:
        if isinstance(node.op, ast.Pow) and right.is_Rational:
            if left.is_Rational:
                # a power of exact numbers is computed by SymPy at once: bound its size before
                if _bits(left) * abs(float(right)) > MAX_CONSTANT_BITS and abs(left) != 1 and left != 0:
                    raise ValueError(f"{name}: refused token {_token(node, source)!r}: the number would have about "
                                     f"{_bits(left) * abs(float(right)):.3g} bits (limit MAX_CONSTANT_BITS = "
                                     f"{MAX_CONSTANT_BITS})")
            elif abs(right) > MAX_DEGREE:
                raise ValueError(f"{name}: refused token {_token(node, source)!r}: exponent above "
                                 f"MAX_DEGREE = {MAX_DEGREE}")
        out = _BINARY[type(node.op)](left, right)
        if out.is_Rational and _bits(out) > MAX_CONSTANT_BITS:
            raise ValueError(f"{name}: refused token {_token(node, source)!r}: numbers are limited to "
                             f"MAX_CONSTANT_BITS = {MAX_CONSTANT_BITS} bits, got {_bits(out)}")
        return out

    def build(node: ast.AST) -> sp.Expr:
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise ValueError(f"{name}: refused token {_token(node, source)!r}: only numbers are allowed as constants")
            return _number(node.value, name, _token(node, source))
        if isinstance(node, ast.Name):
            if node.id in symbols:
                return symbols[node.id]
            if node.id in ALLOWED_CONSTANTS:
                return ALLOWED_CONSTANTS[node.id]
            allowed = sorted(symbols)
            raise ValueError(f"{name}: refused token {node.id!r}: unknown name (expected one of {allowed})")
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            fam = _family(node)
            if fam is None:
                return combine(node, build(node.left), build(node.right))
            chain = []  # the left spine of a + b - c ...: built in a loop, not by recursion
            while _family(node) == fam:
                chain.append(node)
                node = node.left
            out = build(node)
            for link in reversed(chain):
                out = combine(link, out, build(link.right))
            return out
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
            operand = build(node.operand)
            return -operand if isinstance(node.op, ast.USub) else operand
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in ALLOWED_FUNCTIONS:
                raise ValueError(
                    f"{name}: refused token {_token(node.func, source)!r}: only the functions "
                    f"{sorted(ALLOWED_FUNCTIONS)} may be called"
                )
            if node.keywords:
                raise ValueError(f"{name}: refused token {_token(node, source)!r}: keyword arguments are not allowed")
            func, arity = ALLOWED_FUNCTIONS[node.func.id]
            if len(node.args) != arity:
                raise ValueError(
                    f"{name}: {node.func.id} takes {arity} argument(s), got {len(node.args)} in {_token(node, source)!r}"
                )
            return func(*(build(arg) for arg in node.args))
        raise ValueError(f"{name}: refused token {_token(node, source)!r} ({type(node).__name__} is not allowed)")

    return check_expression(build(tree.body), name)


def as_expression(value: Any, name: str) -> sp.Expr:
    """A SymPy expression or a real number from Python code, checked; strings are refused.

    Parameters
    ----------
    value : sympy.Expr, int or float
        A finite number, or a SymPy expression within the size limits.
    name : str
        The argument, for the message (e.g. ``"G[1, 0]"``).

    Returns
    -------
    sympy.Expr
        Integers as ``sympy.Integer``, floats as ``sympy.Float``, SymPy
        expressions unchanged.

    Raises
    ------
    ValueError
        On a string (SymPy's ``sympify`` would evaluate it: parse it with
        :func:`parse_expression` or build the system with
        ``ControlAffineSystem.from_strings``), on anything that is not a
        scalar expression, on non-finite numbers and on expressions over the
        size limits.
    """
    if isinstance(value, (str, bytes)):
        raise ValueError(
            f"{name}: expected a SymPy expression or a number, got the string {_short(value)!r}; strings are read "
            "only by parse_expression or ControlAffineSystem.from_strings (never evaluated)"
        )
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}: expected a SymPy expression or a real number, got {value!r}")
    if isinstance(value, (int, np.integer)):
        return check_expression(sp.Integer(int(value)), name)
    if isinstance(value, (float, np.floating)):
        if not math.isfinite(value):
            raise ValueError(f"{name}: expected a finite number, got {float(value)}")
        return sp.Float(float(value))
    if not isinstance(value, sp.Expr) or isinstance(value, sp.MatrixBase):
        raise ValueError(f"{name}: expected a SymPy expression or a real number, got {type(value).__name__}")
    return check_expression(value, name)


def _short(text: Any) -> str:
    text = str(text)
    return text if len(text) <= 60 else text[:57] + "..."
