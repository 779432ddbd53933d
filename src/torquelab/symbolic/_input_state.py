"""Input-state (full state) linearizability, one input or several.

With m inputs ``g_1 ... g_m`` define the distributions
``G_i = span{ad_f^k g_j : 0 <= k <= i, j = 1..m}``. The system is
input-state linearizable by static feedback near ``x0`` iff (Jakubczyk &
Respondek; Hunt, Su & Meyer; Isidori, Thm 5.2.3; Khalil, Sec. 13.2 for one input):

* each ``G_i`` has constant dimension near ``x0``,
* ``G_(n-1)`` has dimension n,
* each ``G_i`` with ``i <= n - 2`` is involutive.

The controllability (Kronecker) indices come from the dimension jumps:
``r_0 = dim G_0``, ``r_k = dim G_k - dim G_(k-1)`` and
``kappa_j = #{k : r_k >= j}`` (``kappa_1 >= ... >= kappa_m``, summing to n).
Linearizing outputs are functions ``h_j`` whose differentials annihilate
``G_(kappa_j - 2)``, with a decoupling matrix
``A_jl = L_(g_l) L_f^(kappa_j - 1) h_j`` that is nonsingular: then
``h_j, L_f h_j, ..., L_f^(kappa_j - 1) h_j`` are new coordinates in which the
system is m chains of integrators. For one input this is the classical test
(rank of ``[g, ad_f g, ..., ad_f^(n-1) g]`` and involutivity of
``span{g, ..., ad_f^(n-2) g}``) and ``kappa = (n,)``.

Outputs are searched among the states, the system's outputs and the exact
1-forms of each annihilator (a basis of the annihilator from its null space,
each basis form tried as it is and scaled by each of its entries, integrated
where it is closed); a form that is exact only after a less obvious
integrating factor is not found, and the result says so.

"Generic" dimensions are ranks at random rational points; with ``at`` the
dimensions at that state are compared with them (equal ranks there mean
the dimension is constant near it: the rank cannot rise nearby).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations, product
from typing import Any

import sympy as sp

from .._validation import check_vector, strict_kwargs
from ._lie import _bracket, _check_system, _generic_rank
from ._limits import TIME_BUDGET, Budget
from ._simplify import is_zero, simplify
from ._system import ControlAffineSystem

__all__ = ["InputStateLinearizability", "input_state_linearizability"]

_MAX_COMBINATIONS = 200  # output tuples tried before giving up (each costs one decoupling matrix)


@dataclass(frozen=True)
class InputStateLinearizability:
    """The input-state (full state) linearizability test, for one input or several.

    Attributes
    ----------
    distribution : tuple of sympy.Matrix, each shape (n, 1)
        ``ad_f^k g_j`` for ``k = 0 .. n-1`` and ``j = 1 .. m``, in that order
        (k outer, j inner; for one input ``g, ad_f g, ..., ad_f^(n-1) g``).
    rank : int
        Generic dimension of ``G_(n-1)`` (for one input the rank of the
        controllability matrix ``[g, ad_f g, ..., ad_f^(n-1) g]``).
    rank_condition : sympy.Expr
        Determinant of the n columns that span ``G_(n-1)`` generically (the
        first independent ones in the order of ``distribution``; for one input
        all of them); the dimension drops where it vanishes. Zero when ``rank < n``.
    involutive : bool
        Whether every ``G_i``, ``i <= n - 2``, is involutive (generically).
    linearizable : bool
        ``rank == n``, every ``G_i`` involutive for ``i <= n - 2`` and, with
        ``at``, the dimensions at ``at`` equal to the generic ones.
    output : sympy.Expr or None
        One input: a function ``lambda(x)`` with relative degree n, when found;
        ``None`` otherwise and always for several inputs (see ``outputs``).
    reason : str
    dimensions : tuple of int, length n
        Generic ``dim G_i`` for ``i = 0 .. n-1``.
    involutive_each : tuple of bool, length max(n - 1, 0)
        Whether ``G_i`` is involutive, ``i = 0 .. n-2``.
    indices : tuple of int, length m
        Controllability (Kronecker) indices ``kappa_1 >= ... >= kappa_m``
        (they sum to ``rank``; an index 0 is an input that adds nothing).
    outputs : tuple of sympy.Expr or None
        Linearizing outputs ``h_j`` (``h_j`` has relative degree
        ``indices[j]``), one per non-zero index, when found; ``None`` otherwise.
    decoupling : sympy.Matrix or None, shape (p, m)
        ``A_jl = L_(g_l) L_f^(kappa_j - 1) h_j`` for the found outputs, of
        full row rank; p is the number of non-zero indices (m unless an
        input adds nothing to the others).
    dimensions_at : tuple of int or None
        ``dim G_i`` at the state ``at`` when given.
    """

    distribution: tuple
    rank: int
    rank_condition: sp.Expr
    involutive: bool
    linearizable: bool
    output: sp.Expr | None
    reason: str
    dimensions: tuple = ()
    involutive_each: tuple = ()
    indices: tuple = ()
    outputs: tuple | None = None
    decoupling: sp.Matrix | None = None
    dimensions_at: tuple | None = None

    @property
    def text(self) -> str:
        """The test as text."""
        m = len(self.indices) or 1
        if m == 1:
            lines = ["input-state linearizability (single input):"]
            for k, v in enumerate(self.distribution):
                lines.append(f"  ad_f^{k} g = {sp.sstr(list(v))}")
            lines.append(f"  rank of [g, ad_f g, ...] = {self.rank} (det = {sp.sstr(self.rank_condition)})")
            lines.append(f"  span{{g, ..., ad_f^(n-2) g}} involutive: {self.involutive}")
        else:
            lines = [f"input-state linearizability ({m} inputs):"]
            for idx, v in enumerate(self.distribution):
                lines.append(f"  ad_f^{idx // m} g_{idx % m + 1} = {sp.sstr(list(v))}")
            lines.append(f"  dim G_i, i = 0..n-1: {list(self.dimensions)}"
                         + ("" if self.dimensions_at is None else f" (at the given state: {list(self.dimensions_at)})"))
            lines.append(f"  G_i involutive, i = 0..n-2: {list(self.involutive_each)}")
            lines.append(f"  controllability indices: {tuple(self.indices)}")
        lines.append(f"  verdict: {self.reason}")
        if m == 1 and self.output is not None:
            lines.append(f"  an output of relative degree n: lambda(x) = {sp.sstr(self.output)}")
        elif m > 1 and self.outputs is not None:
            for j, (h, kappa) in enumerate(zip(self.outputs, self.indices)):
                lines.append(f"  linearizing output h_{j + 1} = {sp.sstr(h)} (relative degree {kappa})")
            lines.append(f"  decoupling matrix = {sp.sstr(self.decoupling)}")
        return "\n".join(lines)


def _involutive(basis: list, xs: tuple, budget: Budget, label: str) -> bool:
    if len(basis) <= 1 or len(basis) == len(xs):
        return True  # a line field, or all of R^n
    base = sp.Matrix.hstack(*basis)
    for a, b in combinations(range(len(basis)), 2):
        budget.check(f"the involutivity of {label}")
        if _generic_rank(sp.Matrix.hstack(base, _bracket(basis[a], basis[b], xs))) > len(basis):
            return False
    return True


def _rank_at(vectors: list, point: dict) -> int:
    return sp.Matrix.hstack(*vectors).subs(point).rank(simplify=True)


def _integrate(omega: list, xs: tuple, budget: Budget) -> sp.Expr | None:
    """A function h with dh = omega, or None when omega is not closed or SymPy cannot integrate it."""
    n = len(xs)
    for i in range(n):
        for j in range(i + 1, n):
            if not is_zero(sp.diff(omega[i], xs[j]) - sp.diff(omega[j], xs[i])):
                return None
    h = sp.Integer(0)
    for i, x in enumerate(xs):
        budget.check("integrating a closed 1-form")
        rest = simplify(omega[i] - sp.diff(h, x))
        if is_zero(rest):
            continue
        part = sp.integrate(rest, x)
        if part.has(sp.Integral):
            return None
        h = h + part
    h = simplify(h)
    return h if all(is_zero(sp.diff(h, x) - w) for x, w in zip(xs, omega)) else None


def _candidates(system: ControlAffineSystem, basis: list, budget: Budget) -> list:
    """Functions whose differential annihilates span(basis): states, outputs, exact annihilator forms."""
    xs = system.states
    X = sp.Matrix(xs)
    out: list = []

    def keep(h: sp.Expr) -> None:
        grad = sp.Matrix([h]).jacobian(X)
        if all(is_zero(e) for e in grad):
            return
        if all(is_zero((grad * v)[0]) for v in basis) and not any(is_zero(h - o) for o in out):
            out.append(h)

    for h in (*xs, *system.h):
        keep(simplify(h))
    if basis and len(basis) < len(xs):
        budget.check("the annihilator")
        forms = sp.Matrix.hstack(*basis).T.nullspace(simplify=simplify)
        for w in forms:
            w = [simplify(e) for e in w]
            scales = [sp.Integer(1)] + [e for e in w if not is_zero(e) and not e.is_number]
            for s in scales:
                h = _integrate([simplify(e / s) for e in w], xs, budget)
                if h is not None:
                    keep(h)
                    break
    return out


def _outputs(system: ControlAffineSystem, indices: tuple, dims_basis: list, budget: Budget) -> tuple:
    """Linearizing outputs for the indices, or (None, None); a decoupling matrix that is never singular is preferred."""
    m, xs = system.m, system.states
    X = sp.Matrix(xs)
    f = sp.Matrix(system.f)
    levels = sorted(set(k for k in indices if k > 0), reverse=True)
    pools = {}
    for kappa in levels:
        budget.check(f"the outputs of relative degree {kappa}")
        pools[kappa] = _candidates(system, dims_basis[kappa - 2] if kappa >= 2 else [], budget)
    groups = [[c for c in combinations(pools[k], indices.count(k))] for k in levels]
    tried, first = 0, None
    for choice in product(*groups):
        tried += 1
        if tried > _MAX_COMBINATIONS:
            break
        budget.check("the decoupling matrix of candidate outputs")
        hs, rows = [], []
        for kappa, group in zip(levels, choice):
            for h in group:
                term = h
                for _ in range(kappa - 1):
                    term = simplify((sp.Matrix([term]).jacobian(X) * f)[0])
                rows.append((sp.Matrix([term]).jacobian(X) * system.G).applyfunc(simplify))
                hs.append(h)
        A = sp.Matrix.vstack(*rows)
        if _generic_rank(A) == len(hs):  # one row per input that counts (an index 0 adds no output)
            if A.shape[0] == A.shape[1] and simplify(A.det()).free_symbols.isdisjoint(xs):
                return tuple(hs), A  # nonsingular everywhere: no better choice
            first = first or (tuple(hs), A)
    return first or (None, None)


def _check_at(at: Any, system: ControlAffineSystem) -> dict | None:
    if at is None:
        return None
    x = check_vector(at, "at", system.n)
    missing = [str(s) for s, v in system.params.items() if v is None]
    if missing:
        raise ValueError(f"at: the system has parameters without values {missing}; give them values to test at a state")
    point = {s: sp.nsimplify(float(v), rational=True) for s, v in zip(system.states, x)}
    point.update({s: sp.nsimplify(float(v), rational=True) for s, v in system.param_values().items()})
    return point


@strict_kwargs
def input_state_linearizability(
    system: ControlAffineSystem, *, at: Any = None, time_budget: float | None = TIME_BUDGET
) -> InputStateLinearizability:
    """Test whether a system (one input or several) is input-state linearizable.

    The test (Isidori, Thm 4.2.3 for one input and 5.2.3 for several;
    Spong, Hutchinson & Vidyasagar, Thm 12.2): with
    ``G_i = span{ad_f^k g_j : k <= i}``, every ``G_i`` has constant
    dimension, ``G_(n-1)`` has dimension n and ``G_i`` is involutive for
    ``i <= n - 2``. Then outputs ``h_j`` with ``dh_j`` annihilating
    ``G_(kappa_j - 2)`` and a nonsingular decoupling matrix linearize it;
    they are searched among the states, the system's outputs and the exact
    forms of the annihilators.

    Parameters
    ----------
    system : ControlAffineSystem
        Any number of inputs m >= 1.
    at : array_like, shape (n,), optional
        A state: the dimensions of the ``G_i`` there must equal the generic
        ones (constant dimension near ``at``). Without it, the generic test.
    time_budget : float or None
        Seconds allowed (checked between steps; ``None``: no limit).
        Default ``TIME_BUDGET``.

    Returns
    -------
    InputStateLinearizability

    Raises
    ------
    ValueError
        On a system that is not a ``ControlAffineSystem``, on a bad ``at``
        (wrong length, not finite, or parameters without values), or when the
        time budget is spent (the message says at which step).
    """
    _check_system(system)
    point = _check_at(at, system)
    return _input_state(system, point, Budget(time_budget, "input_state_linearizability"))


def _input_state(system: ControlAffineSystem, point: dict | None, budget: Budget) -> InputStateLinearizability:
    n, m, xs = system.n, system.m, system.states
    f = sp.Matrix(system.f)
    levels = [[sp.Matrix(system.G[:, j]) for j in range(m)]]
    for k in range(n - 1):
        budget.check(f"ad_f^{k + 1} g")
        levels.append([_bracket(f, v, xs) for v in levels[-1]])
    dist = [v for level in levels for v in level]
    budget.check("the dimensions of G_0 ... G_(n-1)")
    bases, dims, chosen = [], [], []
    for level in levels:
        for v in level:
            if _generic_rank(sp.Matrix.hstack(*chosen, v)) > len(chosen):
                chosen.append(v)
        bases.append(list(chosen))
        dims.append(len(chosen))
    rank = dims[-1]
    C = sp.Matrix.hstack(*dist) if m == 1 else sp.Matrix.hstack(*bases[-1])
    det = simplify(C.det()) if rank == n else sp.Integer(0)
    inv_each = tuple(_involutive(bases[i], xs, budget, f"G_{i}") for i in range(n - 1))
    involutive = all(inv_each)
    jumps = [dims[0]] + [dims[k] - dims[k - 1] for k in range(1, n)]
    indices = tuple(sum(1 for r in jumps if r >= j) for j in range(1, m + 1))
    dims_at = None
    if point is not None:
        budget.check("the dimensions at the given state")
        dims_at = tuple(_rank_at([v for level in levels[: i + 1] for v in level], point) for i in range(n))
    constant = dims_at is None or dims_at == tuple(dims)
    linearizable = rank == n and involutive and constant
    outputs, A = (None, None)
    if linearizable:
        outputs, A = _outputs(system, indices, bases, budget)
    if rank < n:
        reason = f"not input-state linearizable: G_(n-1) has dimension {rank} < n = {n}"
        if not involutive:
            bad = [i for i, ok in enumerate(inv_each) if not ok]
            reason += f", and G_i is not involutive for i in {bad}"
    elif not involutive:
        bad = [i for i, ok in enumerate(inv_each) if not ok]
        reason = ("not input-state linearizable: span{g, ..., ad_f^(n-2) g} is not involutive" if m == 1 else
                  f"not input-state linearizable by static feedback: G_i is not involutive for i in {bad}")
    elif not constant:
        reason = (f"not input-state linearizable near the given state: dim G_i there is {list(dims_at)}, "
                  f"not the generic {dims} (the dimension is not constant near it)")
    else:
        where = "" if det.free_symbols.isdisjoint(xs) else f" where {sp.sstr(det)} != 0"
        reason = f"input-state linearizable{where} (rank n and involutive)"
        if m > 1:
            reason += f", controllability indices {indices}"
        if outputs is None:
            reason += ("; no output of relative degree n among the states or h (solve the PDE by hand)" if m == 1 else
                       "; no linearizing outputs found among the states, h and the exact annihilator forms")
    output = outputs[0] if (m == 1 and outputs is not None) else None
    return InputStateLinearizability(tuple(dist), rank, det, involutive, linearizable, output, reason, tuple(dims),
                                     inv_each, indices, outputs, A, dims_at)
