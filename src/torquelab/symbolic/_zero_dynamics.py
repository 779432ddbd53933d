"""Analysis of autonomous dynamics ``z' = F(z)``: equilibria, local
stability, finite escape, and a plain verdict.

Used for the internal dynamics (driven by the output chain ``xi``) and the
zero dynamics (``xi = 0``) of an input-output linearization.

What is decided, and how:

* equilibria: ``sympy.solve`` of ``F(z) = 0`` (real solutions only);
* local stability: eigenvalues of the Jacobian at each equilibrium (all real
  parts < 0: asymptotically stable; one > 0: unstable; otherwise the
  linearisation does not decide). In one dimension with a polynomial ``F``
  the lowest non-vanishing derivative at the equilibrium decides exactly;
* finite escape: in one dimension with a polynomial ``F`` of degree d,
  ``integral dz / F(z)`` converges at infinity iff d >= 2, so a trajectory
  beyond the outermost equilibrium, moving outwards, escapes in finite time
  (to +inf if F > 0 there, to -inf if F < 0); with no real equilibrium every
  trajectory escapes. A linear ``F`` never escapes. Other cases are left
  undecided (``None``) and the report says to simulate.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from ._limits import TIME_BUDGET, Budget
from ._simplify import is_zero, simplify

__all__ = ["Dynamics", "Equilibrium", "analyze_dynamics"]

STABLE = "locally asymptotically stable"
UNSTABLE = "unstable"
UNDECIDED = "not decided by the linearisation (eigenvalue on the imaginary axis)"


@dataclass(frozen=True)
class Equilibrium:
    """An equilibrium ``z*`` of ``z' = F(z)`` and its local stability.

    Attributes
    ----------
    point : dict of sympy.Symbol to sympy.Expr
    eigenvalues : tuple of sympy.Expr
        Of the Jacobian of ``F`` at the point.
    stability : str
        "locally asymptotically stable", "unstable..." or why it is not decided.
    """

    point: dict
    eigenvalues: tuple
    stability: str

    def __str__(self) -> str:
        where = ", ".join(f"{k} = {sp.sstr(v)}" for k, v in self.point.items())
        eig = ", ".join(sp.sstr(sp.nsimplify(e)) if e.is_number else sp.sstr(e) for e in self.eigenvalues)
        return f"{where}: eigenvalues [{eig}], {self.stability}"


@dataclass(frozen=True)
class Dynamics:
    """Autonomous (or output-driven) dynamics with their analysis.

    Attributes
    ----------
    variables : tuple of sympy.Symbol
        The state of these dynamics (e.g. the internal coordinates eta).
    rhs : sympy.Matrix, shape (k, 1)
        ``d(variables)/dt``; may also depend on ``drivers``.
    drivers : tuple of sympy.Symbol
        Exogenous signals in ``rhs`` (the output chain ``xi`` for internal
        dynamics, which the linear outer loop drives to zero); empty for
        zero dynamics.
    equilibria : tuple of Equilibrium
        With the drivers at zero.
    finite_escape : bool or None
        True: some trajectories escape to infinity in finite time; False:
        none do; None: not decided here.
    escape : str
        Which trajectories escape (or why it is not decided).
    constraints : tuple of sympy.Expr
        Extra equations the state must satisfy (``= 0``), when the dynamics
        live on a submanifold.
    solved : bool
        Whether the equilibria were found symbolically (all of them).
    notes : tuple of str
        Remarks for the report.
    """

    variables: tuple
    rhs: sp.Matrix
    drivers: tuple = ()
    equilibria: tuple = ()
    finite_escape: bool | None = None
    escape: str = ""
    constraints: tuple = ()
    solved: bool = True
    notes: tuple = field(default=())

    @property
    def dimension(self) -> int:
        """Number of variables."""
        return len(self.variables)

    def equations(self) -> list[str]:
        """The equations as text lines, ``z' = ...``."""
        return [f"{z}' = {sp.sstr(r)}" for z, r in zip(self.variables, self.rhs)]

    @property
    def text(self) -> str:
        """Equations, equilibria with their stability, finite escape."""
        if self.dimension == 0:
            return "  (none: the output and its derivatives are a full set of coordinates)"
        lines = [f"  {eq}" for eq in self.equations()]
        for c in self.constraints:
            lines.append(f"  on the set {sp.sstr(c)} = 0")
        if any(r.has(d) for r in self.rhs for d in self.drivers):
            lines.append(f"  (driven by {', '.join(map(str, self.drivers))}, which the outer loop sends to 0)")
        if not self.solved:
            lines.append("  equilibria: not found symbolically")
        elif not self.equilibria:
            lines.append("  equilibria: none (real)")
        for e in self.equilibria:
            lines.append(f"  equilibrium {e}")
        if self.escape:
            lines.append(f"  finite escape: {self.escape}")
        lines.extend(f"  note: {n}" for n in self.notes)
        return "\n".join(lines)


def _eigen(J: sp.Matrix) -> tuple:
    if J.shape == (1, 1):
        return (simplify(J[0, 0]),)
    try:
        return tuple(k for k, mult in J.eigenvals(multiple=False).items() for _ in range(mult))
    except (NotImplementedError, sp.MatrixError):
        import numpy as np

        return tuple(sp.Float(e) for e in np.linalg.eigvals(np.array(J.evalf(), dtype=complex)))


def _stability(eigs: tuple) -> str:
    parts = []
    for e in eigs:
        re_e = sp.re(sp.N(e)) if e.is_number else None
        if re_e is None or not re_e.is_number:
            return UNDECIDED.replace("eigenvalue on the imaginary axis", "eigenvalues depend on parameters")
        parts.append(float(re_e))
    if any(p > 1e-12 for p in parts):
        return UNSTABLE
    if all(p < -1e-12 for p in parts):
        return STABLE
    return UNDECIDED


def _one_dimensional(z: sp.Symbol, F: sp.Expr, roots: list) -> tuple[list[str], bool | None, str]:
    """Exact stability of the roots and finite escape for polynomial F(z)."""
    poly = sp.Poly(F, z)
    stabilities = []
    for r in roots:
        k, d = 1, sp.diff(F, z)
        while is_zero(d.subs(z, r)) and k <= poly.degree():
            k, d = k + 1, sp.diff(d, z)
        value = sp.N(d.subs(z, r))
        if k % 2 == 1 and value < 0:
            stabilities.append(STABLE)
        else:
            stabilities.append(UNSTABLE + ("" if k == 1 else f" (exactly: derivative of order {k} decides)"))
    degree = poly.degree()
    if degree <= 1:
        return stabilities, False, "no (the dynamics are linear)"
    lead = poly.LC()
    if not lead.is_number:
        return stabilities, None, "not decided (the leading coefficient depends on parameters)"
    up = lead > 0  # sign of F as z -> +inf
    left_up = (lead > 0) if degree % 2 == 0 else (lead < 0)  # sign of F as z -> -inf: moving up, back in
    pieces = []
    if not roots:
        direction = "+inf" if up else "-inf"
        return stabilities, True, f"yes: there is no equilibrium and {z}' has one sign, every trajectory escapes to {direction} in finite time"
    hi, lo = max(roots, key=lambda r: float(sp.N(r))), min(roots, key=lambda r: float(sp.N(r)))
    if up:
        pieces.append(f"from {z}(0) > {sp.sstr(hi)} to +inf")
    if not left_up:
        pieces.append(f"from {z}(0) < {sp.sstr(lo)} to -inf")
    if not pieces:
        return stabilities, False, "no (every trajectory stays between or converges to equilibria)"
    return stabilities, True, "yes: trajectories escape in finite time " + " and ".join(pieces)


def analyze_dynamics(
    variables: tuple,
    rhs: sp.Matrix,
    *,
    drivers: tuple = (),
    constraints: tuple = (),
    notes: tuple = (),
    budget: Budget | None = None,
) -> Dynamics:
    """Analyse ``z' = rhs(z, drivers)`` with the drivers at zero.

    Parameters
    ----------
    variables : tuple of sympy.Symbol, length k
    rhs : sympy.Matrix, shape (k, 1)
    drivers : tuple of sympy.Symbol
        Signals that tend to zero (set to zero for equilibria and stability).
    constraints : tuple of sympy.Expr
        The dynamics live on ``{constraints = 0}``; equilibria satisfy them too.
    notes : tuple of str
        Remarks for the report.
    budget : Budget, optional
        The caller's time budget, checked between steps.

    Returns
    -------
    Dynamics
    """
    budget = budget if budget is not None else Budget(TIME_BUDGET, "analyze_dynamics")
    if not isinstance(rhs, sp.MatrixBase):
        raise ValueError(f"rhs: expected a SymPy matrix, got {type(rhs).__name__}")
    rhs = sp.Matrix(rhs).applyfunc(simplify)
    if not variables:
        return Dynamics((), sp.zeros(0, 1), drivers, (), False, "", constraints, True, notes)
    zero = dict.fromkeys(drivers, 0)
    F = rhs.subs(zero).applyfunc(simplify)
    cons = tuple(c for c in (simplify(sp.sympify(c, strict=True).subs(zero)) for c in constraints) if not is_zero(c))
    solved = True
    budget.check("solving for the equilibria")
    try:
        sols = sp.solve(list(F) + list(cons), list(variables), dict=True)
    except (NotImplementedError, ValueError, TypeError):
        sols, solved = [], False
    real = []
    for s in sols:
        if all(v.is_real is not False and not sp.N(v).has(sp.I) for v in s.values()) and len(s) == len(variables):
            real.append({z: simplify(s[z]) for z in variables})
        elif len(s) < len(variables):
            solved = False  # a continuum of equilibria, described only in part
    J = F.jacobian(sp.Matrix(variables))
    polynomial_1d = (
        len(variables) == 1
        and not cons
        and F[0].is_polynomial(variables[0])
        and all(r[variables[0]].is_number for r in real)
    )
    equilibria = []
    if polynomial_1d:
        z = variables[0]
        roots = [r[z] for r in real]
        stabilities, escape, text = _one_dimensional(z, F[0], roots)
        for r, stab in zip(real, stabilities):
            equilibria.append(Equilibrium(r, _eigen(J.subs(r)), stab))
    else:
        for r in real:
            budget.check("the stability of an equilibrium")
            eigs = _eigen(J.subs(r).applyfunc(simplify))
            stab = _stability(eigs) if not cons else UNDECIDED.replace("eigenvalue on the imaginary axis", "constrained")
            equilibria.append(Equilibrium(r, eigs, stab))
        if all(is_zero(sp.diff(F[i], a, b)) for i in range(len(F)) for a in variables for b in variables):
            escape, text = False, "no (the dynamics are linear)"
        else:
            escape, text = None, "not decided symbolically (nonlinear, more than one dimension); simulate"
    driven = bool(drivers) and any(rhs[i].has(d) for i in range(len(rhs)) for d in drivers)
    if driven and escape is not None:
        text += " (with the drivers at 0; transients while they decay may differ)"
    return Dynamics(tuple(variables), rhs, tuple(drivers), tuple(equilibria), escape, text, cons, solved, tuple(notes))
