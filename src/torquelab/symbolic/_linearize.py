"""Input-output linearization: the law, the outer loop, the normal form,
the internal and zero dynamics, and the minimum-phase verdict.

For output ``y_i`` with relative degree ``r_i``, ``y_i^(r_i) = b_i(x) + A_i(x) u``
with ``b_i = L_f^(r_i) h_i`` and ``A_i = L_G L_f^(r_i - 1) h_i``. Where the
decoupling matrix ``A`` is invertible, ``u = alpha + beta v`` with
``alpha = -A^-1 b`` and ``beta = A^-1`` gives ``y_i^(r_i) = v_i``; the outer
loop ``v_i = -a_i0 y_i - ... - a_i(r_i-1) y_i^(r_i - 1)`` makes
``s^r_i + a_i(r_i-1) s^(r_i-1) + ... + a_i0`` the output's characteristic
polynomial.
"""

from __future__ import annotations

from functools import cached_property

from collections.abc import Sequence
from dataclasses import dataclass
from math import comb
from typing import Any

import numpy as np
import sympy as sp

from .._validation import strict_kwargs
from ._coordinates import NormalForm, new_symbols, normal_form
from ._input_state import input_state_linearizability
from ._lie import RelativeDegree, SingularSet, _analyze
from ._limits import TIME_BUDGET, Budget
from ._simplify import is_zero, simplify
from ._system import ControlAffineSystem
from ._zero_dynamics import STABLE, UNSTABLE, Dynamics, analyze_dynamics

__all__ = ["MAX_GAIN", "IOLinearization", "NormalForm", "io_linearize", "default_gains", "gains_from_poles"]

_POLE_PAIR_TOL = 1e-9  # relative: how far a pole's conjugate may sit from another given pole (round-off)
# relative: a numerically found root whose imaginary part is below this is real. numpy.roots on a
# separable polynomial (the numeric path only sees irreducible factors, so simple roots) is accurate to
# ~1e-15 relative; 1e-9 leaves room for ill-conditioned coefficients and is far below any pole a user picks.
_REAL_ROOT_TOL = 1e-9
#: Largest outer-loop gain magnitude accepted (``gains``, or those that ``poles`` give). Beyond it the
#: closed loop's coefficients span more than float64's 16 digits against unit-size terms, so neither a
#: simulation nor numeric poles mean anything; a bandwidth of 1e7 rad/s at r = 2 is still far below.
MAX_GAIN = 1e15
_EVALF_DIGITS = 2000  # extra precision SymPy may use to evaluate an exact root without cancellation
_EXACT_DEGREE = 2  # factors up to this degree get exact roots; higher irreducible ones numeric (Cardano is unreadable)


def _poles(gains: tuple) -> tuple:
    """Roots of ``s^r + a_(r-1) s^(r-1) + ... + a_0``, with multiplicity, sorted by real then imaginary part.

    The polynomial is factored over the rationals; factors of degree <= 2
    get exact roots (so repeated poles are exactly repeated, real poles
    exactly real), higher irreducible factors numeric ones (``numpy.roots``
    on float coefficients, imaginary round-off removed, conjugates paired).
    """
    s = sp.Symbol("s")
    poly = sp.Poly(s ** len(gains) + sum(a * s**k for k, a in enumerate(gains)), s)
    out: list = []
    for factor, mult in sp.factor_list(poly)[1]:
        if factor.degree() <= _EXACT_DEGREE:
            roots = sp.roots(factor, multiple=True)
        else:
            roots = _numeric_roots(factor)
        out.extend(r for r in roots for _ in range(mult))
    return tuple(sorted(out, key=lambda z: (_complex(z).real, _complex(z).imag)))


def _numeric_roots(factor: sp.Poly) -> list:
    coeffs = [float(c) for c in factor.all_coeffs()]
    with np.errstate(all="ignore"):
        found = np.roots(coeffs) if all(np.isfinite(coeffs)) else np.array([np.nan])
    if not np.all(np.isfinite(found)):
        try:  # coefficients too large for float64: arbitrary precision
            found = np.array([complex(z) for z in factor.nroots(n=15, maxsteps=500)])
        except Exception:  # noqa: BLE001 - mpmath's NoConvergence and friends: report, never crash
            return [sp.nan] * factor.degree()
    roots = []
    for z in found:
        if abs(z.imag) <= _REAL_ROOT_TOL * max(1.0, abs(z)):
            roots.append(sp.Float(z.real))
        else:
            roots.append(sp.Float(z.real) + sp.I * sp.Float(z.imag))
    return roots


def _complex(z: sp.Expr) -> complex:
    try:
        return complex(z.evalf(15, maxn=_EVALF_DIGITS))
    except (TypeError, ValueError, AttributeError):
        return complex(np.nan, np.nan)


def _format_pole(z: sp.Expr) -> str:
    c = _complex(z)
    if not np.isfinite(c.real):
        return "(not computed)"
    if c.imag == 0:
        return f"{c.real:.4g}"
    return f"{c.real:.4g}{c.imag:+.4g}j"


def default_gains(r: int) -> tuple:
    """The outer-loop gains used when none are given.

    ``r = 2``: the lecture's ``v = -y - y'`` (``s^2 + s + 1``). Otherwise all
    poles at -1, ``(s + 1)^r`` (the lecture's all-ones pattern is not stable
    for ``r >= 3``: ``s^3 + s^2 + s + 1`` has roots at ``+-i``).

    Parameters
    ----------
    r : int
        Relative degree.

    Returns
    -------
    tuple of sympy.Integer, length r
        ``a_0 ... a_(r-1)``.
    """
    if r == 2:
        return (sp.Integer(1), sp.Integer(1))
    return tuple(sp.Integer(comb(r, k)) for k in range(r))


def gains_from_poles(poles: Sequence[complex], name: str = "poles") -> tuple:
    """Gains ``a_0 ... a_(r-1)`` whose polynomial has the given roots.

    Parameters
    ----------
    poles : sequence of complex
        Complex poles in conjugate pairs (numbers, not strings).
    name : str
        The argument's name, for error messages.

    Returns
    -------
    tuple of sympy.Rational
    """
    if isinstance(poles, (str, bytes)) or not isinstance(poles, (Sequence, np.ndarray)) \
            or any(isinstance(z, (str, bytes, bool)) for z in poles):
        raise ValueError(f"{name}: expected a list of numbers, got {poles!r}")
    try:
        p = np.asarray(poles, dtype=complex).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a list of numbers, got {poles!r}") from None
    if p.size == 0 or not np.all(np.isfinite(p)):
        raise ValueError(f"{name}: expected a non-empty list of finite poles, got {poles!r}")
    for z in p[np.abs(p.imag) > 0]:
        if not np.any(np.abs(p - np.conj(z)) <= _POLE_PAIR_TOL * max(1.0, abs(z))):
            raise ValueError(f"{name}: expected complex poles in conjugate pairs, got {z} without its conjugate")
    coeffs = np.real(np.poly(p))  # [1, c_(r-1), ..., c_0]
    if not np.all(np.abs(coeffs) <= MAX_GAIN):
        raise ValueError(f"{name}: expected poles whose gains are at most MAX_GAIN = {MAX_GAIN:g} in magnitude, "
                         f"got gains up to {np.max(np.abs(coeffs)):.3g} from {poles!r}")
    return tuple(sp.nsimplify(float(c), rational=True, tolerance=1e-12) for c in coeffs[::-1][:-1])


def _check_gains(gains: Any, r: int, name: str) -> tuple:
    if isinstance(gains, (str, bytes)) or not isinstance(gains, Sequence) or len(gains) != r:
        raise ValueError(f"{name}: expected {r} gains a_0 ... a_{r - 1}, got {gains!r}")
    out = []
    for k, a in enumerate(gains):
        if isinstance(a, sp.Basic) and a.is_number:
            a = float(a)
        if isinstance(a, bool) or not isinstance(a, (int, float, np.integer, np.floating)) or not np.isfinite(a):
            raise ValueError(f"{name}[{k}]: expected a finite real number, got {a!r}")
        if not abs(float(a)) <= MAX_GAIN:
            raise ValueError(f"{name}[{k}]: expected a gain of at most MAX_GAIN = {MAX_GAIN:g} in magnitude, got {a!r}")
        out.append(sp.Integer(int(a)) if float(a).is_integer() else sp.nsimplify(float(a), rational=True))
    return tuple(out)


@dataclass(frozen=True)
class IOLinearization:
    """Result of :func:`io_linearize`.

    Attributes
    ----------
    system : ControlAffineSystem
    info : RelativeDegree
        Relative degree, decoupling matrix, output chain, singular set.
    relative_degree : int
        ``r`` of the single output (a ``ValueError`` for several: use ``degrees``).
    degrees : tuple of int
        ``(r_1, ..., r_p)``, one per output.
    v : tuple of sympy.Symbol
        The new (synthetic) inputs.
    alpha, beta : sympy.Matrix, shapes (m, 1) and (m, m)
        ``u = alpha(x) + beta(x) v``.
    u : sympy.Matrix, shape (m, 1)
        The law ``alpha + beta v`` (a matrix also for one input).
    gains : tuple of tuple
        Outer-loop gains ``(a_0, ..., a_(r_i - 1))`` per output.
    outer_loop : sympy.Matrix, shape (p, 1)
        ``v`` as functions of the state.
    feedback : sympy.Matrix, shape (m, 1)
        The full law with its outer loop, in the states only.
    closed_loop : sympy.Matrix, shape (n, 1)
        ``f + G feedback``.
    singular_set : SingularSet
    normal_form : NormalForm or None
    internal_dynamics, zero_dynamics : Dynamics
    minimum_phase : bool or None
    minimum_phase_reason : str
    zero_in_singular_set : bool
        True when ``y = 0`` forces the state into the singular set (the
        lecture's examples: ``y = x1 = 0`` is where ``L_g L_f h = x1`` vanishes).
    """

    system: ControlAffineSystem
    info: RelativeDegree
    v: tuple
    alpha: sp.Matrix
    beta: sp.Matrix
    gains: tuple
    outer_loop: sp.Matrix
    feedback: sp.Matrix
    closed_loop: sp.Matrix
    normal_form: NormalForm | None
    internal_dynamics: Dynamics
    zero_dynamics: Dynamics
    minimum_phase: bool | None
    minimum_phase_reason: str
    zero_in_singular_set: bool

    @property
    def degrees(self) -> tuple:
        """The relative degree of each output, always a tuple."""
        return tuple(self.info.degrees)

    @property
    def relative_degree(self) -> int:
        """``r`` of the single output; for several outputs use :attr:`degrees` (``ValueError`` here)."""
        if self.system.p != 1:
            raise ValueError(f"relative_degree: the system has {self.system.p} outputs; use degrees, got {self.degrees}")
        return self.degrees[0]

    @property
    def singular_set(self) -> SingularSet:
        """Where the law is not defined (decoupling term zero, or matrix singular)."""
        return self.info.singular_set

    @property
    def u(self) -> sp.Matrix:
        """The law ``alpha + beta v`` in the states and ``v``, an (m, 1) matrix."""
        return (self.alpha + self.beta * sp.Matrix(self.v)).applyfunc(simplify)

    def characteristic_polynomials(self) -> tuple:
        """Per output, ``s^r + a_(r-1) s^(r-1) + ... + a_0`` (in the symbol ``s``).

        Returns
        -------
        tuple of sympy.Expr, length p
        """
        s = sp.Symbol("s")
        return tuple(s ** len(a) + sum(ak * s**k for k, ak in enumerate(a)) for a in self.gains)

    def output_poles(self) -> tuple:
        """Per output, the roots of its characteristic polynomial (the output error's poles).

        Exact (SymPy numbers, repeated with their multiplicity) for the
        rational factors of degree <= 2 of the polynomial; ``sympy.Float``
        values from ``numpy.roots`` for higher irreducible factors, with
        round-off imaginary parts removed. Sorted by real, then imaginary part.

        Returns
        -------
        tuple of tuple of sympy.Expr
            One tuple of r_i poles per output.
        """
        return tuple(_poles(a) for a in self.gains)

    @cached_property
    def text(self) -> str:
        """A readable account of the whole analysis (computed once)."""
        sysm = self.system
        lines = [sysm.text, "", self.info.text, ""]
        names = ", ".join(map(str, self.v))
        lines.append(f"input-output linearizing law (gives y^(r) = {names}):")
        for k, uk in enumerate(self.u):
            lines.append(f"  {sysm.inputs[k]} = {sp.sstr(uk)}")
        lines.append("outer loop:")
        polys = self.characteristic_polynomials()
        for i, (a, poly, roots) in enumerate(zip(self.gains, polys, self.output_poles())):
            hurwitz = all(_complex(z).real < 0 for z in roots)
            lines.append(f"  {self.v[i]} = {sp.sstr(self.outer_loop[i])}   (gains a = {[sp.sstr(x) for x in a]})")
            lines.append(f"  output error dynamics {sp.sstr(poly)} = 0, poles "
                         f"{', '.join(_format_pole(z) for z in roots)}"
                         f"{'' if hurwitz else '  (NOT all in the left half-plane)'}")
        lines.append("full law:")
        for k, uk in enumerate(self.feedback):
            lines.append(f"  {sysm.inputs[k]} = {sp.sstr(uk)}")
        lines.append("closed loop:")
        for x, rhs in zip(sysm.states, self.closed_loop):
            lines.append(f"  {x}' = {sp.sstr(rhs)}")
        if self.normal_form is not None:
            lines += ["normal-form coordinates:", self.normal_form.text]
        lines += ["internal dynamics under the law (with its outer loop):", self.internal_dynamics.text]
        lines += ["zero dynamics (output held at 0):", self.zero_dynamics.text]
        if self.zero_in_singular_set:
            lines.append("  warning: y = 0 lies in the singular set, where the law is not defined; the zero "
                         "dynamics shown are the limit of the closed loop there")
        verdict = {True: "minimum phase", False: "NOT minimum phase", None: "undecided"}[self.minimum_phase]
        lines.append(f"verdict: {verdict}: {self.minimum_phase_reason}")
        if sysm.m == 1:
            lines += ["", input_state_linearizability(sysm).text]
        return "\n".join(lines)


def _verdict(zero: Dynamics, in_singular: bool) -> tuple[bool | None, str]:
    where = "; y = 0 forces the state into the singular set" if in_singular else ""
    if zero.dimension == 0:
        if in_singular:
            return None, "no internal states, but y = 0 lies in the singular set where the law is not defined"
        return True, "there are no zero dynamics (the relative degree equals the number of states)"
    escape = f"; finite escape: {zero.escape}" if zero.finite_escape else ""
    if not zero.solved:
        return None, "the equilibria of the zero dynamics were not found symbolically" + where
    if not zero.equilibria:
        return False, "the zero dynamics have no equilibrium" + escape + where
    origin = [e for e in zero.equilibria if all(is_zero(v) for v in e.point.values())]
    ref = origin or (zero.equilibria if len(zero.equilibria) == 1 else [])
    if ref:
        e = ref[0]
        if e.stability == STABLE:
            extra = f" (locally only{escape})" if zero.finite_escape else ""
            return True, f"the zero dynamics are locally asymptotically stable at {_point(e)}{extra}" + where
        if e.stability.startswith(UNSTABLE):
            return False, f"the zero dynamics are unstable at {_point(e)}{escape}" + where
        return None, f"at {_point(e)}: {e.stability}" + where
    stable = [e for e in zero.equilibria if e.stability == STABLE]
    if stable:
        return True, f"locally about {_point(stable[0])}, where the zero dynamics are asymptotically stable{escape}" + where
    if all(e.stability.startswith(UNSTABLE) for e in zero.equilibria):
        return False, "every equilibrium of the zero dynamics is unstable" + escape + where
    return None, "the linearisation does not decide the stability of the zero dynamics" + where


def _point(e) -> str:
    return ", ".join(f"{k} = {sp.sstr(v)}" for k, v in e.point.items())


@strict_kwargs
def io_linearize(
    system: ControlAffineSystem, *, gains: Any = None, poles: Any = None, time_budget: float | None = TIME_BUDGET
) -> IOLinearization:
    """Input-output linearize ``system`` and analyse what the law leaves inside.

    Parameters
    ----------
    system : ControlAffineSystem
        As many outputs as inputs.
    gains : sequence of float, length r (one output), or sequence of such per output, optional
        Outer-loop gains ``a_0 ... a_(r-1)``: ``v = -a_0 y - ... - a_(r-1) y^(r-1)``.
        Default: :func:`default_gains` (the lecture's ``v = -y - y'`` for r = 2).
    poles : sequence of complex (or one per output), optional
        Desired output poles instead of ``gains``.
    time_budget : float or None
        Seconds the analysis may take, checked between its steps (``None``:
        no limit). Default ``TIME_BUDGET`` (120 s; the lecture's examples
        take well under a second, the 2-link arm a few seconds).

    Returns
    -------
    IOLinearization

    Raises
    ------
    ValueError
        When p != m, when some output's relative degree is not defined, when
        the decoupling matrix is singular everywhere, or when the analysis
        runs past ``time_budget`` or an intermediate expression past
        ``MAX_INTERMEDIATE_TERMS`` (the message says which step).
    """
    if not isinstance(system, ControlAffineSystem):
        raise ValueError(f"system: expected a ControlAffineSystem, got {type(system).__name__}")
    if system.p != system.m:
        raise ValueError(f"system: expected as many outputs as inputs, got p = {system.p}, m = {system.m}")
    if gains is not None and poles is not None:
        raise ValueError("gains, poles: expected one of them, got both")
    budget = Budget(time_budget, "io_linearize")
    info = _analyze(system, budget)
    if any(r is None for r in info.degrees):
        bad = [i for i, r in enumerate(info.degrees) if r is None]
        raise ValueError(f"system: the input does not affect output(s) {bad}; no relative degree")
    A, b = info.decoupling, info.drift
    if system.m == 1:
        beta = sp.Matrix([[simplify(1 / A[0, 0])]])
    else:
        if is_zero(A.det()):
            raise ValueError(f"system: the decoupling matrix {A} is singular at every state")
        beta = A.inv().applyfunc(simplify)
    alpha = (-beta * b).applyfunc(simplify)
    taken = {str(s) for s in (*system.states, *system.inputs, *system.params)}
    v = new_symbols("v", system.p, taken)

    degrees = info.degrees
    per = gains if gains is not None else poles
    if per is not None and system.p == 1 and (len(per) == 0 or not isinstance(per[0], Sequence)):
        per = [per]
    if per is not None and (isinstance(per, (str, bytes)) or len(per) != system.p):
        raise ValueError(f"{'gains' if gains is not None else 'poles'}: expected one list per output ({system.p}), got {per!r}")
    all_gains = []
    for i, r in enumerate(degrees):
        label = "gains" if system.p == 1 else f"gains[{i}]"
        if gains is not None:
            all_gains.append(_check_gains(per[i], r, label))
        elif poles is not None:
            g = gains_from_poles(per[i], "poles" if system.p == 1 else f"poles[{i}]")
            if len(g) != r:
                raise ValueError(f"poles: expected {r} poles (the relative degree), got {len(per[i])}")
            all_gains.append(g)
        else:
            all_gains.append(default_gains(r))
    outer = sp.Matrix([-sum(a * c for a, c in zip(all_gains[i], info.chain[i])) for i in range(system.p)])
    budget.check("the full law")
    feedback = (alpha + beta * outer).applyfunc(simplify)
    budget.check("the closed loop")
    closed = (system.f + system.G * feedback).applyfunc(simplify)

    chain = [c for ch in info.chain for c in ch]
    nf, internal, zero, in_singular = None, None, None, False
    found = normal_form(system, chain, closed, taken | {str(s) for s in v}, budget)
    if found is not None:
        nf, rhs, others = found
        k, xi, eta, inverse = len(nf.xi), nf.xi, nf.eta, nf.inverse
        notes: list[str] = []
        if inverse is not None:
            rhs_xi = rhs.subs(inverse).applyfunc(simplify)
            constraints = tuple(simplify(c.subs(inverse)) for c in chain[k:])
            cond = simplify(info.singular_set.condition.subs(inverse).subs(dict.fromkeys(xi, 0)))
            in_singular = not info.singular_set.empty and is_zero(cond)
            internal = analyze_dynamics(eta, rhs_xi, drivers=xi, budget=budget)
            zero_rhs = rhs_xi.subs(dict.fromkeys(xi, 0))
            zero_cons = tuple(c.subs(dict.fromkeys(xi, 0)) for c in constraints)
            zero = analyze_dynamics(eta, zero_rhs, constraints=zero_cons, budget=budget)
        else:
            notes.append("the other states could not be solved for in terms of (xi, eta); shown in the original states")
            internal = analyze_dynamics(eta, rhs, drivers=tuple(others), notes=tuple(notes), budget=budget)
            zero = analyze_dynamics(eta, rhs.subs(dict.fromkeys(others, 0)), notes=("states other than eta set to 0",),
                                    budget=budget)
    else:
        internal = analyze_dynamics((), sp.zeros(0, 1))
        zero = internal
    mp, reason = _verdict(zero, in_singular)
    if zero is not None and zero.constraints and mp is not None:
        mp, reason = None, reason + "; the zero dynamics live on a constrained set, not analysed further"
    return IOLinearization(system, info, v, alpha, beta, tuple(all_gains), outer, feedback, closed, nf,
                           internal, zero, mp, reason, in_singular)
