"""Control-affine systems ``xdot = f(x) + G(x) u``, ``y = h(x)``.

A :class:`ControlAffineSystem` is constant: SymPy matrices of the drift
``f`` (n, 1), the input matrix ``G`` (n, m) and the output ``h`` (p, 1), the
state, input and parameter symbols, and the parameters' numeric values (used
by :func:`torquelab.symbolic.simulate`; the analysis keeps parameters as
symbols, so a result holds for every value but the special ones it names).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Any

import sympy as sp

from .._validation import check_finite_scalar, strict_kwargs
from ._parse import ALLOWED_CONSTANTS, ALLOWED_FUNCTIONS, as_expression, parse_expression
from ._simplify import is_zero, simplify

__all__ = ["ControlAffineSystem"]

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def _symbols(names: Any, what: str, *, allow_empty: bool = False) -> tuple[sp.Symbol, ...]:
    if isinstance(names, (str, bytes, sp.Symbol)) or not isinstance(names, Sequence):
        raise ValueError(f"{what}: expected a list of names or SymPy symbols, got {names!r}")
    if not names and not allow_empty:
        raise ValueError(f"{what}: expected at least one name, got an empty list")
    out = []
    for k, item in enumerate(names):
        if isinstance(item, sp.Symbol):
            out.append(item)
        elif isinstance(item, str) and _NAME.match(item):
            if item in ALLOWED_FUNCTIONS or item in ALLOWED_CONSTANTS:
                raise ValueError(f"{what}[{k}]: the name {item!r} is a built-in function or constant")
            out.append(sp.Symbol(item, real=True))
        else:
            raise ValueError(f"{what}[{k}]: expected a name (letter, then letters, digits, _), got {item!r}")
        if str(out[-1]) in map(str, out[:-1]):
            raise ValueError(f"{what}: expected distinct names, got {str(out[-1])!r} twice")
    return tuple(out)


def _column(values: Any, what: str, length: int | None = None) -> sp.ImmutableMatrix:
    if isinstance(values, sp.MatrixBase):
        values = list(values)
    if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
        raise ValueError(f"{what}: expected a list of expressions, got {_describe(values)}")
    if length is not None and len(values) != length:
        raise ValueError(f"{what}: expected {length} expressions, got {len(values)}")
    return sp.ImmutableMatrix([as_expression(v, f"{what}[{k}]") for k, v in enumerate(values)])


def _input_matrix(G: Any, n: int, m: int) -> sp.ImmutableMatrix:
    """G as an (n, m) matrix: a SymPy matrix, n rows of m entries, or (one input) n entries."""
    if isinstance(G, sp.MatrixBase):
        rows = G.tolist()
    elif isinstance(G, (str, bytes)) or not isinstance(G, Sequence):
        raise ValueError(f"G: expected {n} rows of {m} expressions (or a SymPy matrix), got {_describe(G)}")
    else:
        rows = list(G)
    if m == 1 and len(rows) == 1 and n != 1 and isinstance(rows[0], Sequence) and len(rows[0]) == n:
        rows = [[v] for v in rows[0]]  # a (1, n) row for one input
    if len(rows) != n:
        raise ValueError(f"G: expected {n} rows (one per state), got {len(rows)}")
    out = []
    for i, row in enumerate(rows):
        if m == 1 and (isinstance(row, (str, bytes)) or not isinstance(row, (Sequence, sp.MatrixBase))):
            row = [row]
        if isinstance(row, (str, bytes)) or not isinstance(row, Sequence) or len(row) != m:
            raise ValueError(f"G[{i}]: expected {m} expression(s) (one per input), got {_describe(row)}")
        out.append([as_expression(v, f"G[{i}, {j}]") for j, v in enumerate(row)])
    return sp.ImmutableMatrix(out)


def _describe(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class ControlAffineSystem:
    """A control-affine system ``xdot = f(x) + G(x) u``, ``y = h(x)``.

    Parameters
    ----------
    states : sequence of sympy.Symbol or str, length n
    inputs : sequence of sympy.Symbol or str, length m
    f : sequence of sympy expressions, length n
        Drift vector field.
    G : sequence of length n of sequences of length m, or sympy Matrix (n, m)
        Input vector fields (the columns). For one input a flat list of n
        expressions is accepted.
    h : sequence of sympy expressions, length p
        Outputs.
    params : mapping of sympy.Symbol (or str) to float or None, optional
        Parameters appearing in the expressions and their numeric values
        (``None``: symbolic only; such a system cannot be simulated).
    name : str

    Raises
    ------
    ValueError
        On a string anywhere in ``f``, ``G`` or ``h`` (SymPy's own parser
        evaluates Python; use :meth:`from_strings`, which parses through a
        whitelist), on non-finite constants, on expressions over the size
        limits of :mod:`torquelab.symbolic` (``MAX_DEGREE``,
        ``MAX_EXPANDED_TERMS``, ...), on repeated names and wrong shapes.

    Notes
    -----
    The system is constant. Two systems are equal (``==``, and equal
    hashes) when their states, inputs, ``f``, ``G``, ``h`` and parameters
    with their values are equal; the name is a label and does not count.
    """

    @strict_kwargs
    def __init__(
        self,
        states: Sequence[Any],
        inputs: Sequence[Any],
        f: Sequence[Any],
        G: Any,
        h: Sequence[Any],
        *,
        params: Mapping[Any, Any] | None = None,
        name: str = "system",
    ) -> None:
        self.states = _symbols(states, "states")
        self.inputs = _symbols(inputs, "inputs")
        n, m = len(self.states), len(self.inputs)
        if len({str(s) for s in (*self.states, *self.inputs)}) != n + m:
            raise ValueError(f"states, inputs: expected distinct names, got {self.states} and {self.inputs}")
        self.f = _column(f, "f", n)
        self.G = _input_matrix(G, n, m)
        self.h = _column(h, "h")
        if len(self.h) == 0:
            raise ValueError("h: expected at least one output, got none")
        if params is not None and not isinstance(params, Mapping):
            raise ValueError(f"params: expected a mapping of parameter names to numbers (or None), got {_describe(params)}")
        values: dict[sp.Symbol, float | None] = {}
        for key, value in (params or {}).items():
            sym = key if isinstance(key, sp.Symbol) else _symbols([key], "params")[0]
            values[sym] = None if value is None else check_finite_scalar(value, f"params[{key!s}]")
        taken = {str(s) for s in (*self.states, *self.inputs)}
        clash = sorted(str(s) for s in values if str(s) in taken)
        if clash or len({str(s) for s in values}) != len(values):
            raise ValueError(f"params: expected names distinct from each other, the states and the inputs, got {clash or list(map(str, values))}")
        self._params = values
        self.name = str(name)
        allowed = set(self.states) | set(values)
        for what, mat in (("f", self.f), ("G", self.G), ("h", self.h)):
            stray = sorted((mat.free_symbols - allowed), key=str)
            if stray:
                raise ValueError(
                    f"{what}: expected expressions in the states {list(map(str, self.states))} and "
                    f"parameters {list(map(str, values))}, got unknown symbol(s) {list(map(str, stray))}"
                )

    @property
    def params(self) -> dict[sp.Symbol, float | None]:
        """The parameters and their values (``None``: symbolic only); a new dict on each access."""
        return dict(self._params)

    def _key(self) -> tuple:
        return (self.states, self.inputs, self.f, self.G, self.h)

    def __eq__(self, other: object) -> bool:
        """Equal when states, inputs, ``f``, ``G``, ``h`` and the parameters with their values are equal.

        The name is a label and does not count: two systems built the same
        way twice are equal.
        """
        if not isinstance(other, ControlAffineSystem):
            return NotImplemented
        return self._key() == other._key() and self._params == other._params

    def __hash__(self) -> int:
        return hash((self._key(), frozenset(self._params.items())))

    # ------------------------------------------------------------ builders
    @classmethod
    @strict_kwargs
    def from_strings(
        cls,
        *,
        states: Sequence[str],
        inputs: Sequence[str],
        h: Sequence[str],
        f: Sequence[str] | None = None,
        g: Any = None,
        F: Sequence[str] | None = None,
        params: Mapping[str, Any] | None = None,
        name: str = "system",
    ) -> "ControlAffineSystem":
        """Build a system from expression strings, parsed safely.

        Give either ``f`` and ``g`` (control-affine form), or ``F``, a general
        ``xdot = F(x, u)`` which must be affine in ``u`` (see
        :meth:`from_vector_field`).

        Parameters
        ----------
        states, inputs : sequence of str
        h : sequence of str, length p
        f : sequence of str, length n
        g : sequence, length n, of str (one input) or of sequences of m str
            Row i holds ``G[i, :]``.
        F : sequence of str, length n
            Alternative to ``f`` and ``g``.
        params : mapping of str to float or None
        name : str

        Returns
        -------
        ControlAffineSystem

        Raises
        ------
        ValueError
            On any refused token (see :func:`parse_expression`), on wrong
            lengths, or when ``F`` is not affine in the inputs.
        """
        xs = _symbols(states, "states")
        us = _symbols(inputs, "inputs")
        if params is not None and not isinstance(params, Mapping):
            raise ValueError(f"params: expected a mapping of parameter names to numbers (or None), got {_describe(params)}")
        ps = {}
        for key, value in (params or {}).items():
            if not isinstance(key, str):
                raise ValueError(f"params: expected parameter names (strings), got {key!r}")
            sym = _symbols([key], "params")[0]
            value = None if value is None else check_finite_scalar(value, f"params[{key}]")
            positive = value is None or value > 0
            ps[sp.Symbol(str(sym), real=True, positive=True) if positive else sym] = value
        taken = {str(s) for s in (*xs, *us)}
        clash = sorted(str(p) for p in ps if str(p) in taken)
        if clash:
            raise ValueError(f"params: expected names distinct from the states and inputs, got {clash}")
        table = {str(s): s for s in (*xs, *ps)}
        table_u = {**table, **{str(s): s for s in us}}

        def parse_list(values: Any, what: str, names: Mapping[str, sp.Symbol]) -> list[sp.Expr]:
            if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
                raise ValueError(f"{what}: expected a list of expressions, got {values!r}")
            return [parse_expression(v, names, name=f"{what}[{k}]") for k, v in enumerate(values)]

        hs = parse_list(h, "h", table)
        if F is not None:
            if f is not None or g is not None:
                raise ValueError("F: expected either F, or f and g, got both")
            Fs = parse_list(F, "F", table_u)
            return cls.from_vector_field(xs, us, Fs, hs, params=ps, name=name)
        if f is None or g is None:
            raise ValueError("f, g: expected both f and g (or F alone), got " + ("no f" if f is None else "no g"))
        fs = parse_list(f, "f", table)
        if isinstance(g, (str, bytes)) or not isinstance(g, Sequence) or len(g) != len(xs):
            raise ValueError(f"g: expected {len(xs)} rows (one per state), got {g!r}")
        rows = []
        for i, row in enumerate(g):
            if isinstance(row, (str, int, float)):
                row = [row]
            if isinstance(row, (str, bytes)) or not isinstance(row, Sequence) or len(row) != len(us):
                raise ValueError(f"g[{i}]: expected {len(us)} expression(s) (one per input), got {row!r}")
            rows.append([parse_expression(v, table, name=f"g[{i}][{j}]") for j, v in enumerate(row)])
        return cls(xs, us, fs, sp.Matrix(rows), hs, params=ps, name=name)

    @classmethod
    @strict_kwargs
    def from_vector_field(
        cls,
        states: Sequence[Any],
        inputs: Sequence[Any],
        F: Sequence[Any],
        h: Sequence[Any],
        *,
        params: Mapping[Any, Any] | None = None,
        name: str = "system",
    ) -> "ControlAffineSystem":
        """Build a system from a general ``xdot = F(x, u)`` that is affine in ``u``.

        ``f = F(x, 0)`` and ``G = dF/du``; ``F`` is refused when ``dF/du``
        still depends on ``u`` (the error names the entry and the input).

        Parameters
        ----------
        states, inputs : sequence of sympy.Symbol, lengths n and m
        F : sequence of sympy expressions, length n
        h : sequence of sympy expressions, length p
        params, name : see :class:`ControlAffineSystem`

        Returns
        -------
        ControlAffineSystem
        """
        xs = _symbols(states, "states")
        us = _symbols(inputs, "inputs")
        Fm = _column(F, "F", len(xs))
        zero = dict.fromkeys(us, 0)
        G = sp.zeros(len(xs), len(us))
        for i in range(len(xs)):
            for j, u in enumerate(us):
                dF = sp.diff(Fm[i], u)
                for w in us:
                    if not is_zero(sp.diff(dF, w)):
                        raise ValueError(
                            f"F[{i}]: expected an expression affine in the inputs {list(map(str, us))}, "
                            f"got {Fm[i]} (d/d{u} still depends on {w}); feedback linearization "
                            "needs xdot = f(x) + G(x) u"
                        )
                G[i, j] = simplify(dF.subs(zero))
        f = [simplify(Fm[i].subs(zero)) for i in range(len(xs))]
        return cls(xs, us, f, G, h, params=params, name=name)

    # ------------------------------------------------------------ queries
    @property
    def n(self) -> int:
        """Number of states."""
        return len(self.states)

    @property
    def m(self) -> int:
        """Number of inputs."""
        return len(self.inputs)

    @property
    def p(self) -> int:
        """Number of outputs."""
        return len(self.h)

    def vector_field(self) -> sp.ImmutableMatrix:
        """``f(x) + G(x) u`` as an (n, 1) SymPy matrix in the states and inputs."""
        return sp.ImmutableMatrix(self.f + self.G * sp.Matrix(self.inputs))

    def param_values(self, *, require: bool = False) -> dict[sp.Symbol, float]:
        """The parameters that have numeric values.

        Parameters
        ----------
        require : bool
            Raise ``ValueError`` naming the parameters that have no value.

        Returns
        -------
        dict of sympy.Symbol to float
        """
        missing = [str(s) for s, v in self.params.items() if v is None]
        if require and missing:
            raise ValueError(f"params: expected numeric values for {missing} (needed to simulate), got None")
        return {s: v for s, v in self.params.items() if v is not None}

    def __repr__(self) -> str:
        return f"ControlAffineSystem({self.name!r}, n={self.n}, m={self.m}, p={self.p})"

    @property
    def text(self) -> str:
        """The equations as text."""
        lines = [f"{self.name}: states {', '.join(map(str, self.states))}; inputs {', '.join(map(str, self.inputs))}"]
        xdot = self.vector_field()
        for x, rhs in zip(self.states, xdot):
            lines.append(f"  d{x}/dt = {sp.sstr(rhs)}")
        for k, y in enumerate(self.h):
            lines.append(f"  y{k + 1 if self.p > 1 else ''} = {sp.sstr(y)}")
        if self.params:
            lines.append("  parameters: " + ", ".join(f"{s} = {v}" for s, v in self.params.items()))
        return "\n".join(lines)
