"""Safe parsing of expressions that come from files users download and share.

``sympy.sympify`` and ``sympy.parse_expr`` call ``eval``; a shared system file
could then run any Python. Here the text is parsed by :mod:`ast` only and the
tree is walked against a whitelist: numbers, the declared names, arithmetic
(``+ - * / **`` and unary ``+ -``), and calls of a fixed set of functions by
their bare name. Anything else (attribute access, subscripts, keyword
arguments, lambdas, comprehensions, strings, undeclared names, ...) is
refused with a ``ValueError`` naming the offending token. Nothing is ever
evaluated by Python; the SymPy expression is built node by node.
"""

from __future__ import annotations

import ast
from collections.abc import Mapping

import sympy as sp

__all__ = ["ALLOWED_FUNCTIONS", "parse_expression"]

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

_MAX_LENGTH = 10_000  # characters; a longer "expression" is not a hand-written model
_MAX_POWER = 1000  # |integer exponent|; x**10**10 would hang SymPy's expansion

_BINARY = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}


def _token(node: ast.AST, text: str) -> str:
    segment = ast.get_source_segment(text, node)
    return segment if segment else type(node).__name__


def parse_expression(text: str, symbols: Mapping[str, sp.Symbol], *, name: str = "expression") -> sp.Expr:
    """Parse ``text`` into a SymPy expression without evaluating any Python.

    Parameters
    ----------
    text : str or number
        The expression, e.g. ``"x1*x2 - sin(x1)"``. ``^`` is read as a power.
        A plain int or float is accepted as a constant.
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
        keyword arguments, strings, comparisons, other functions.
    """
    if isinstance(text, bool):
        raise ValueError(f"{name}: expected an expression (string or number), got {text!r}")
    if isinstance(text, (int, float)):
        return sp.nsimplify(text, rational=True) if isinstance(text, float) else sp.Integer(text)
    if not isinstance(text, str):
        raise ValueError(f"{name}: expected an expression (string or number), got {type(text).__name__}")
    if len(text) > _MAX_LENGTH:
        raise ValueError(f"{name}: expected at most {_MAX_LENGTH} characters, got {len(text)}")
    source = text.replace("^", "**").strip()
    if not source:
        raise ValueError(f"{name}: expected an expression, got an empty string")
    try:
        tree = ast.parse(source, mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"{name}: invalid expression {text!r} ({exc.msg})") from None
    for key in symbols:
        if key in ALLOWED_FUNCTIONS or key in ALLOWED_CONSTANTS:
            raise ValueError(f"{name}: the symbol name {key!r} clashes with a built-in function or constant")

    def build(node: ast.AST) -> sp.Expr:
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise ValueError(f"{name}: refused token {_token(node, source)!r}: only numbers are allowed as constants")
            if isinstance(node.value, int):
                return sp.Integer(node.value)
            return sp.nsimplify(node.value, rational=True)
        if isinstance(node, ast.Name):
            if node.id in symbols:
                return symbols[node.id]
            if node.id in ALLOWED_CONSTANTS:
                return ALLOWED_CONSTANTS[node.id]
            allowed = sorted(symbols)
            raise ValueError(f"{name}: refused token {node.id!r}: unknown name (expected one of {allowed})")
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            left, right = build(node.left), build(node.right)
            if isinstance(node.op, ast.Pow) and right.is_Integer and abs(int(right)) > _MAX_POWER:
                raise ValueError(f"{name}: refused token {_token(node, source)!r}: exponent above {_MAX_POWER}")
            return _BINARY[type(node.op)](left, right)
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

    return build(tree.body)
