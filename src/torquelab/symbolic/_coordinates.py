"""Normal-form coordinates ``(xi, eta)`` of an input-output linearization.

``xi`` is the output chain ``h, L_f h, ..., L_f^(r-1) h`` (or its first
entries, when the full chain is a change of coordinates only off a singular
set). ``eta`` completes it: Byrnes-Isidori functions with ``L_g eta = 0``
when they are found (:mod:`._byrnes_isidori`), otherwise a pick of the
original states that makes ``(xi, eta)`` a change of coordinates (a
constant Jacobian determinant preferred).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import sympy as sp

from ._byrnes_isidori import byrnes_isidori
from ._limits import Budget
from ._simplify import is_zero, simplify
from ._system import ControlAffineSystem

__all__ = ["NormalForm", "normal_form", "new_symbols", "BYRNES_ISIDORI_SHARE"]

#: Fraction of the caller's time budget the search for Byrnes-Isidori coordinates may use (SymPy's
#: integrate and dsolve are the slow steps; the lecture's cases take well under a second).
BYRNES_ISIDORI_SHARE = 0.25


@dataclass(frozen=True)
class NormalForm:
    """Coordinates ``(xi, eta)``: the output chain and internal states.

    Attributes
    ----------
    xi : tuple of sympy.Symbol
        Names of the output-chain coordinates kept.
    xi_functions : tuple of sympy.Expr
        ``xi_j`` as functions of the state (``h, L_f h, ...``).
    eta : tuple of sympy.Symbol
        The internal coordinates: original states, or new symbols
        ``eta1, ...`` for Byrnes-Isidori functions that are not states.
    jacobian_det : sympy.Expr
        ``det d(xi, eta)/dx``; a constant means a global change of coordinates.
    inverse : dict or None
        The other states as functions of ``(xi, eta)``, when solvable.
    partial : bool
        True when only the first ``len(xi)`` chain functions are kept because
        the full chain is a change of coordinates only away from a singular
        set (e.g. ``(x1, x1 x2)`` fails at ``x1 = 0``); the remaining chain
        functions are then functions of ``(xi, eta)``.
    eta_functions : tuple of sympy.Expr
        ``eta_j`` as functions of the state (the state itself for a state).
    byrnes_isidori : bool
        True when ``L_G eta = 0`` for every input (checked symbolically):
        then ``eta' = L_f eta`` does not depend on the input.
    note : str
        How the internal coordinates were found (or why Byrnes-Isidori
        coordinates were not).
    """

    xi: tuple
    xi_functions: tuple
    eta: tuple
    jacobian_det: sp.Expr
    inverse: dict | None
    partial: bool
    eta_functions: tuple = ()
    byrnes_isidori: bool = False
    note: str = ""

    @property
    def text(self) -> str:
        """The coordinates as text."""
        lines = [f"  {x} = {sp.sstr(e)}" for x, e in zip(self.xi, self.xi_functions)]
        funcs = self.eta_functions or self.eta
        bi = ", L_g = 0" if self.byrnes_isidori else ""
        lines += [f"  {e} (internal, an original state{bi})" if e == phi else
                  f"  {e} = {sp.sstr(phi)} (internal{bi})" for e, phi in zip(self.eta, funcs)]
        lines.append(f"  det d(xi, eta)/dx = {sp.sstr(self.jacobian_det)}")
        if self.note:
            lines.append(f"  ({self.note})")
        if self.partial:
            lines.append("  (partial: the full output chain is a change of coordinates only where the relative "
                         "degree is defined, so the internal states above are the ones it does not fix globally)")
        return "\n".join(lines)


def _choose_coordinates(chain: list, states: tuple, siso: bool, budget: Budget) -> tuple[int, tuple, sp.Expr] | None:
    n, rho = len(states), len(chain)
    X = sp.Matrix(states)
    ks = [rho] + (list(range(rho - 1, 0, -1)) if siso else [])
    generic = None
    for k in ks:
        for S in combinations(range(n), n - k):
            budget.check("choosing normal-form coordinates")
            J = sp.Matrix([*chain[:k], *(states[j] for j in S)]).jacobian(X)
            det = simplify(J.det())
            if is_zero(det):
                continue
            if det.free_symbols.isdisjoint(states):
                return k, S, det
            if k == rho and generic is None:
                generic = (k, S, det)
    return generic


def new_symbols(base: str, count: int, taken: set) -> tuple:
    names = [base] if count == 1 else [f"{base}{i + 1}" for i in range(count)]
    while any(n in taken for n in names):
        base += "_"
        names = [base] if count == 1 else [f"{base}{i + 1}" for i in range(count)]
    return tuple(sp.Symbol(n, real=True) for n in names)




def _candidates(system: ControlAffineSystem, chain: list, budget: Budget) -> list:
    """``(k, eta functions, det, byrnes_isidori, note)`` to try in order: Byrnes-Isidori first where found."""
    xs, rho = system.states, len(chain)
    picked = _choose_coordinates(chain, xs, system.p == 1, budget)
    state_pick = None
    if picked is not None:
        k, S, det = picked
        eta = tuple(xs[j] for j in S)
        bi = all(is_zero(e) for j in S for e in system.G[j, :])
        state_pick = (k, eta, det, bi, "")
        if bi or not eta:
            return [state_pick]  # the states are Byrnes-Isidori coordinates already (or there are none)
    if system.m != 1 or rho >= system.n:
        return [state_pick] if state_pick else []  # several inputs, or r = n: the chain (or its partial pick)
    note = "no Byrnes-Isidori coordinates found (L_g eta = 0 not solved); eta are original states"
    share = BYRNES_ISIDORI_SHARE * budget.seconds if budget.seconds is not None else None
    try:  # a share of the caller's budget: running out here falls back to the states, not to an error
        found = byrnes_isidori(sp.Matrix(system.G[:, 0]), chain, xs, Budget(share, "Byrnes-Isidori coordinates"))
    except ValueError as exc:
        if "gave up" not in str(exc):
            raise
        found, note = None, f"no Byrnes-Isidori coordinates within {share:g} s of the time budget; eta are original states"
    budget.check("the normal-form coordinates")
    if found is None:
        return [] if state_pick is None else [(*state_pick[:4], note)]
    eta, det = found
    never_zero = sp.numer(sp.together(det)).free_symbols.isdisjoint(xs)  # e.g. exp(-x2): a global diffeomorphism
    if not never_zero and state_pick is not None and state_pick[2].free_symbols.isdisjoint(xs):
        return [(*state_pick[:4], "Byrnes-Isidori coordinates found only with a state-dependent Jacobian "
                 f"det = {sp.sstr(det)}; the original states above give a global change of coordinates")]
    out = [(rho, eta, det, True, "Byrnes-Isidori coordinates: L_g eta = 0, solved by the characteristics of g")]
    if state_pick is not None:
        out.append((*state_pick[:4], "Byrnes-Isidori coordinates were found but the states could not be solved "
                    "for in terms of them; eta are original states"))
    return out


def normal_form(system: ControlAffineSystem, chain: list, closed: sp.Matrix, taken: set, budget: Budget):
    """The normal form, ``eta'`` under the closed loop (in the states) and the states not in eta; or None.

    Parameters
    ----------
    system : ControlAffineSystem
    chain : list of sympy.Expr
        The output chains, concatenated.
    closed : sympy.Matrix, shape (n, 1)
        The closed-loop vector field.
    taken : set of str
        Names already in use (new symbols avoid them).
    budget : Budget

    Returns
    -------
    tuple (NormalForm, sympy.Matrix, list) or None
        A Byrnes-Isidori candidate is taken only when the states can be
        solved for in its coordinates; otherwise the next candidate.
    """
    options = _candidates(system, chain, budget)
    X = sp.Matrix(system.states)
    for number, (k, funcs, det, bi, note) in enumerate(options):
        xi = new_symbols("xi", k, taken) if k > 1 else (sp.Symbol("xi1", real=True),)
        fresh = iter(new_symbols("eta", len(funcs), taken | {str(s) for s in xi}))
        eta = tuple(phi if phi in system.states else next(fresh) for phi in funcs)
        others = [x for x in system.states if x not in eta]
        inverse = None
        budget.check("solving for the normal-form coordinates")
        try:
            eqs = [c - z for c, z in zip(chain[:k], xi)] + [phi - e for phi, e in zip(funcs, eta) if phi != e]
            sols = sp.solve(eqs, others, dict=True)
            if len(sols) == 1 and set(sols[0]) == set(others):
                inverse = {x: simplify(e) for x, e in sols[0].items()}
        except (NotImplementedError, ValueError, TypeError):
            inverse = None
        if inverse is None and eta != tuple(funcs) and number + 1 < len(options):
            continue  # new symbols with no way back to the states: take the pick of states
        nf = NormalForm(xi, tuple(chain[:k]), eta, det, inverse, k < len(chain), tuple(funcs), bi, note)
        rhs = sp.Matrix([simplify((sp.Matrix([phi]).jacobian(X) * closed)[0]) for phi in funcs])
        return nf, rhs, others
    return None
