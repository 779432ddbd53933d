"""Euler-Lagrange equations of motion from a DH table, symbolically.

``D(q) qdd + C(q, qd) qd + g(q) = u`` with

* ``D = sum_i m_i Jv_i^T Jv_i + Jw_i^T R_i I_i R_i^T Jw_i`` (``Jv_i`` of the
  centre of mass, ``Jw_i`` the angular-velocity Jacobian, ``I_i`` about the
  centre of mass in link frame i, as in :class:`torquelab.robot.DHLink`);
* ``C_ij = sum_k c_ijk qd_k``, ``c_ijk = (dD_ij/dq_k + dD_ik/dq_j - dD_jk/dq_i) / 2``
  (Christoffel symbols of the first kind), so ``Ddot - 2C`` is skew-symmetric;
* ``P = -sum_i m_i g0 . p_ci`` and ``g = dP/dq``: the torque that holds the arm still.

Frames follow :func:`torquelab.robot.from_dh` exactly: standard
``Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` (joint i about z_(i-1), link frame
at the far end); modified ``Rx(alpha_(i-1)) Tx(a_(i-1)) Rz(theta_i) Tz(d_i)``
(joint i about z_i). Numbers in the table are made exact (angles that are
multiples of pi/12 become exact multiples of pi; other numbers the rational
of their decimal form) so that simplification is exact. Beyond three joints
the same quantities come from the link Jacobians, unexpanded
(:mod:`._lagrange_jacobian`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp

from .._validation import check_vector, strict_kwargs
from ..robot import as_dh_links
from ._lagrange_jacobian import Tape, jacobian_terms
from ._parse import as_expression
from ._simplify import simplify as _bounded_simplify
from ._system import ControlAffineSystem

__all__ = ["LagrangeModel", "NumericLagrange", "lagrange"]

_MAX_EXACT_JOINTS = 3  # canonical polynomials grow fast: 4 joints take minutes, so beyond 3 the Jacobian path
# the Jacobian path's trees grow ~n^4 (the n^3 Christoffel symbols, each a sum over the links): 6 joints take
# ~10 s here; 12 is far beyond any serial arm and still bounded
_MAX_JOINTS = 12
_METHODS = ("auto", "exact", "jacobian")
_PI_FRACTION_TOL = 1e-12  # an angle within this of k*pi/12 is that exact angle (float round-off)


def _exact(x: float, angle: bool = False) -> sp.Expr:
    if angle:
        k = round(x / (np.pi / 12))
        if abs(x - k * np.pi / 12) <= _PI_FRACTION_TOL:
            return sp.pi * sp.Rational(k, 12)
    return sp.nsimplify(sp.Float(repr(float(x))), rational=True)  # a Float from digits: no sympify of a string


def _rot_z(t: sp.Expr) -> sp.Matrix:
    c, s = sp.cos(t), sp.sin(t)
    return sp.Matrix([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def _rot_x(t: sp.Expr) -> sp.Matrix:
    c, s = sp.cos(t), sp.sin(t)
    return sp.Matrix([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def _trans(x: sp.Expr = 0, y: sp.Expr = 0, z: sp.Expr = 0) -> sp.Matrix:
    return sp.Matrix([[1, 0, 0, x], [0, 1, 0, y], [0, 0, 1, z], [0, 0, 0, 1]])


@dataclass(frozen=True)
class NumericLagrange:
    """Fast numeric functions from a :class:`LagrangeModel` (NumPy)."""

    n: int
    _D: Callable
    _C: Callable
    _g: Callable
    _P: Callable

    def mass_matrix(self, q: Any) -> np.ndarray:
        """D(q), shape (n, n)."""
        return np.asarray(self._D(check_vector(q, "q", self.n)), dtype=float).reshape(self.n, self.n)

    def coriolis_matrix(self, q: Any, qd: Any) -> np.ndarray:
        """C(q, qd), shape (n, n) (Christoffel)."""
        q, qd = check_vector(q, "q", self.n), check_vector(qd, "qd", self.n)
        return np.asarray(self._C(q, qd), dtype=float).reshape(self.n, self.n)

    def gravity_torque(self, q: Any) -> np.ndarray:
        """g(q), shape (n,): the torque that holds the arm still."""
        return np.asarray(self._g(check_vector(q, "q", self.n)), dtype=float).reshape(self.n)

    def potential_energy(self, q: Any) -> float:
        """P(q) [J]."""
        return float(self._P(check_vector(q, "q", self.n)))


@dataclass(frozen=True)
class LagrangeModel:
    """Symbolic equations of motion of a DH arm.

    For the Jacobian path (``simplified`` False) the entries, and what
    :meth:`kinetic_energy` and :meth:`torque` return, are expressions in q,
    qd and the intermediate symbols of ``definitions``; :meth:`lambdify`
    evaluates them.

    Attributes
    ----------
    q, qd : tuple of sympy.Symbol, length n
    D : sympy.Matrix, shape (n, n)
    christoffel : sympy.Array, shape (n, n, n)
        ``christoffel[i, j, k] = c_ijk`` with ``C_ij = sum_k c_ijk qd_k``.
    C : sympy.Matrix, shape (n, n)
    g : sympy.Matrix, shape (n, 1)
    P : sympy.Expr
    gravity : tuple of sympy.Expr
    simplified : bool
        True: entries are canonical polynomials in sines and cosines of q
        (the exact path); False: the Jacobian path (more than three joints),
        whose entries are short expressions in q and the intermediate
        symbols of ``definitions``.
    definitions : tuple of (sympy.Symbol, sympy.Expr)
        ``(w_k, expression)`` in order, each expression in q and earlier
        ``w``; substituted from the last to the first they give every entry
        in q alone (large for six joints). Empty for the exact path.
    """

    q: tuple
    qd: tuple
    D: sp.Matrix
    christoffel: sp.Array
    C: sp.Matrix
    g: sp.Matrix
    P: sp.Expr
    gravity: tuple
    simplified: bool = True
    definitions: tuple = ()

    @property
    def n(self) -> int:
        return len(self.q)

    def kinetic_energy(self) -> sp.Expr:
        """``qd^T D qd / 2`` (expanded when the model is simplified)."""
        qd = sp.Matrix(self.qd)
        energy = (qd.T * self.D * qd)[0] / 2
        return sp.expand(energy) if self.simplified else energy

    def torque(self, qdd: Sequence[sp.Expr] | None = None) -> sp.Matrix:
        """``D qdd + C qd + g``.

        Parameters
        ----------
        qdd : sequence of sympy expressions, length n, optional
            Default: symbols ``qdd1 ... qddn``.
        """
        if qdd is None:
            qdd = sp.symbols(f"qdd1:{self.n + 1}", real=True)
        if isinstance(qdd, (str, bytes)) or not isinstance(qdd, Sequence) or len(qdd) != self.n:
            raise ValueError(f"qdd: expected {self.n} expressions (one per joint), got {qdd!r}")
        qdd = [as_expression(a, f"qdd[{k}]") for k, a in enumerate(qdd)]
        return self.D * sp.Matrix(qdd) + self.C * sp.Matrix(self.qd) + self.g

    def lambdify(self) -> NumericLagrange:
        """Numeric functions ``mass_matrix(q)``, ``coriolis_matrix(q, qd)``, ``gravity_torque(q)``, ``potential_energy(q)``."""
        q, qd = list(self.q), list(self.qd)
        cse = self._program if self.definitions else False
        return NumericLagrange(
            self.n,
            sp.lambdify([q], self.D.tolist(), modules="numpy", cse=cse),
            sp.lambdify([q, qd], self.C.tolist(), modules="numpy", cse=cse),
            sp.lambdify([q], list(self.g), modules="numpy", cse=cse),
            sp.lambdify([q], self.P, modules="numpy", cse=cse),
        )

    def _program(self, exprs: Any) -> tuple:
        """The definitions these expressions need, in order (lambdify's ``cse`` hook), and the expressions."""
        flat = list(sp.flatten(exprs)) if isinstance(exprs, (list, tuple)) else [exprs]
        needed = set().union(*(sp.sympify(e).free_symbols for e in flat))
        keep = []
        for w, e in reversed(self.definitions):
            if w in needed:
                keep.append((w, e))
                needed |= e.free_symbols
        return keep[::-1], exprs

    def as_system(self, *, name: str = "manipulator") -> ControlAffineSystem:
        """The arm as ``xdot = f + G u`` with x = (q, qd), y = q (computed torque is its linearization).

        Parameters
        ----------
        name : str

        Raises
        ------
        ValueError
            For a model that is not simplified (more than three joints):
            ``D^-1`` of unexpanded trees is out of reach symbolically.
        """
        if not self.simplified:
            raise ValueError(f"as_system: the {self.n}-joint model is not simplified (the Jacobian path), so D^-1 "
                             "cannot be formed symbolically; use lambdify() or the Robot for numbers")
        Dinv = self.D.inv().applyfunc(_bounded_simplify)
        qd = sp.Matrix(self.qd)
        acc = (-Dinv * (self.C * qd + self.g)).applyfunc(_bounded_simplify)
        f = [*self.qd, *acc]
        G = sp.Matrix.vstack(sp.zeros(self.n, self.n), Dinv)
        return ControlAffineSystem([*self.q, *self.qd], [f"u{i + 1}" for i in range(self.n)], f, G, list(self.q), name=name)


class _TrigAlgebra:
    """Polynomials in ``(sin, cos)`` pairs, reduced modulo ``s^2 + c^2 - 1``.

    Every non-trivial angle (joint angle or constant twist) gets a pair of
    generators of a polynomial ring over the rationals (prismatic joint
    variables are generators too). Each polynomial is kept as its remainder
    modulo the relations ``s_i^2 + c_i^2 - 1`` (a Groebner basis in lex order
    with the sines first: the leading terms ``s_i^2`` are coprime), which is a
    canonical form: cancellation is exact, and ring arithmetic is fast where
    ``trigsimp`` on the same entries takes minutes for three joints.
    """

    def __init__(self, angles: list[tuple[str, sp.Expr]], prismatic: list[sp.Symbol]) -> None:
        self.trivial = {label: v for label, v in angles if v.is_number and (2 * v / sp.pi).is_integer}
        labels = [label for label, _ in angles if label not in self.trivial]
        names = [f"_s{lb}" for lb in labels] + [f"_c{lb}" for lb in labels] + [str(q) for q in prismatic]
        self.ring, *gens = sp.xring(names, sp.QQ, order=sp.lex) if names else (sp.xring(["_unused"], sp.QQ)[0], None)
        gens = gens[0] if gens and isinstance(gens[0], tuple) else gens
        k = len(labels)
        self.pairs = {lb: (gens[i], gens[k + i]) for i, lb in enumerate(labels)}
        self.prismatic = {q: gens[2 * k + i] for i, q in enumerate(prismatic)}
        self.relations = [s * s + c * c - 1 for s, c in self.pairs.values()]
        self.values = dict(angles)
        self.joint_pair: dict[sp.Symbol, str] = {}

    def const(self, x: sp.Expr):
        return self.ring(sp.Rational(x)) if not isinstance(x, sp.Basic) or x.is_Rational else self.ring(x)

    def sin_cos(self, label: str):
        if label in self.trivial:
            v = self.trivial[label]
            return self.ring(sp.sin(v)), self.ring(sp.cos(v))
        return self.pairs[label]

    def reduce(self, p):
        return p.rem(self.relations) if self.relations else p

    def diff(self, p, q: sp.Symbol):
        if q in self.prismatic:
            return p.diff(self.prismatic[q])
        label = self.joint_pair.get(q)
        if label is None or label in self.trivial:
            return self.ring(0)
        s, c = self.pairs[label]
        return self.reduce(p.diff(s) * c - p.diff(c) * s)

    def finish(self, p) -> sp.Expr:
        back = {}
        for label, (s, c) in self.pairs.items():
            back[sp.Symbol(f"_s{label}")] = sp.sin(self.values[label])
            back[sp.Symbol(f"_c{label}")] = sp.cos(self.values[label])
        for q in self.prismatic:
            back[sp.Symbol(str(q))] = q
        return sp.expand(p.as_expr().xreplace(back))


def _matmul(A: list, B: list) -> list:
    return [[sum((A[i][k] * B[k][j] for k in range(len(B))), A[0][0].ring(0)) for j in range(len(B[0]))]
            for i in range(len(A))]


@strict_kwargs
def lagrange(
    dh_table: Sequence[Any],
    *,
    convention: str = "standard",
    gravity: Any = (0.0, 0.0, -9.81),
    method: str = "auto",
) -> LagrangeModel:
    """Euler-Lagrange equations of motion of a DH arm (1 to 12 joints).

    Two paths give the same values (both agree with Pinocchio to round-off):

    * ``"exact"`` (1-3 joints): every entry a canonical polynomial in the
      sines and cosines of the joint angles (and of constant twists), with
      ``sin^2 = 1 - cos^2`` applied until every sine appears at most to the
      first power; readable and exact, but four joints take minutes;
    * ``"jacobian"``: ``D`` from the link Jacobians and ``dD/dq`` from the
      derivatives of the geometry, kept as unexpanded trees that share
      their common subexpressions (``simplified`` is False); a 6-joint arm
      takes seconds, and :meth:`LagrangeModel.lambdify` evaluates it with
      common subexpression elimination.

    Parameters
    ----------
    dh_table : sequence of DHLink (or mappings of its fields), length 1-12
        At most 3 rows for ``method="exact"``.
    convention : {"standard", "modified"}
    gravity : array_like, shape (3,)
        Gravity acceleration in the base frame [m/s^2].
    method : {"auto", "exact", "jacobian"}
        ``"auto"``: exact up to 3 joints, the Jacobian path beyond.

    Returns
    -------
    LagrangeModel

    Raises
    ------
    ValueError
        For a bad table, convention, gravity or method, more than 12 rows,
        or more than 3 rows with ``method="exact"``.
    """
    if convention not in ("standard", "modified"):
        raise ValueError(f"convention: expected 'standard' or 'modified', got {convention!r}")
    if not isinstance(method, str) or method not in _METHODS:
        raise ValueError(f"method: expected one of {_METHODS}, got {method!r}")
    if isinstance(dh_table, (str, bytes)) or not isinstance(dh_table, Sequence) or not 1 <= len(dh_table) <= _MAX_JOINTS:
        raise ValueError(f"dh_table: expected 1 to {_MAX_JOINTS} DH rows, got {dh_table!r}")
    if method == "exact" and len(dh_table) > _MAX_EXACT_JOINTS:
        raise ValueError(f"dh_table: method='exact' takes 1 to {_MAX_EXACT_JOINTS} DH rows (its canonical polynomials "
                         f"take minutes beyond), got {len(dh_table)}; use method='jacobian' or 'auto'")
    rows = as_dh_links(dh_table, "dh_table")
    g0 = [_exact(v) for v in check_vector(gravity, "gravity", 3)]
    n = len(rows)
    q = sp.symbols(f"q1:{n + 1}", real=True)
    qd = sp.symbols(f"qd1:{n + 1}", real=True)
    if method == "jacobian" or (method == "auto" and n > _MAX_EXACT_JOINTS):
        return _from_jacobians(rows, q, qd, convention, g0)
    angles, prismatic = [], []
    for i, row in enumerate(rows):
        revolute = row.joint == "revolute"
        angles.append((f"t{i + 1}", q[i] + _exact(row.offset, True) if revolute else _exact(row.offset, True)))
        angles.append((f"a{i + 1}", _exact(row.alpha, True)))
        if not revolute:
            prismatic.append(q[i])
    alg = _TrigAlgebra(angles, prismatic)
    R0, R1 = alg.ring(0), alg.ring(1)

    def rot_z(s, c):
        return [[c, -s, R0, R0], [s, c, R0, R0], [R0, R0, R1, R0], [R0, R0, R0, R1]]

    def rot_x(s, c):
        return [[R1, R0, R0, R0], [R0, c, -s, R0], [R0, s, c, R0], [R0, R0, R0, R1]]

    def trans(x=None, z=None):
        T = [[R1 if i == j else R0 for j in range(4)] for i in range(4)]
        if x is not None:
            T[0][3] = x
        if z is not None:
            T[2][3] = z
        return T

    T = trans()
    D = [[R0] * n for _ in range(n)]
    P = R0
    axes: list = []
    for i, row in enumerate(rows):
        revolute = row.joint == "revolute"
        st, ct = alg.sin_cos(f"t{i + 1}")
        sa, ca = alg.sin_cos(f"a{i + 1}")
        if revolute:
            alg.joint_pair[q[i]] = f"t{i + 1}"
            d = alg.const(_exact(row.d))
        else:
            d = alg.const(_exact(row.d)) + alg.prismatic[q[i]]
        a = alg.const(_exact(row.a))
        if convention == "standard":
            axis = [T[r][2] for r in range(3)]
            steps = (rot_z(st, ct), trans(z=d), trans(x=a), rot_x(sa, ca))
        else:
            steps = (rot_x(sa, ca), trans(x=a), rot_z(st, ct), trans(z=d))
        for step in steps:
            T = [[alg.reduce(e) for e in r] for r in _matmul(T, step)]
        if convention == "modified":
            axis = [T[r][2] for r in range(3)]
        axes.append(axis if revolute else None)
        if row.mass == 0 and not np.any(row.inertia):
            continue
        com = [alg.const(_exact(c)) for c in row.com]
        R = [r[:3] for r in T[:3]]
        p = [alg.reduce(sum((R[r][k] * com[k] for k in range(3)), T[r][3])) for r in range(3)]
        Jv = [[alg.diff(p[r], q[j]) for j in range(n)] for r in range(3)]
        Jw = [[(axes[j][r] if j <= i and axes[j] is not None else R0) for j in range(n)] for r in range(3)]
        inertia = [[alg.const(_exact(v)) for v in line] for line in np.asarray(row.inertia)]
        Iw = _matmul(_matmul(R, inertia), [list(col) for col in zip(*R)])
        Iw = [[alg.reduce(e) for e in line] for line in Iw]
        m = alg.const(_exact(row.mass))
        JvT = [list(col) for col in zip(*Jv)]
        JwT = [list(col) for col in zip(*Jw)]
        lin, rot = _matmul(JvT, Jv), _matmul(_matmul(JwT, Iw), Jw)
        for r in range(n):
            for c in range(r, n):
                D[r][c] = alg.reduce(D[r][c] + m * lin[r][c] + rot[r][c])
        P = alg.reduce(P - m * sum((alg.const(g0[k]) * p[k] for k in range(3)), R0))
    for r in range(n):
        for c in range(r):
            D[r][c] = D[c][r]
    gvec = [alg.diff(P, qi) for qi in q]
    dD = [[[alg.diff(D[i][j], q[k]) for k in range(n)] for j in range(n)] for i in range(n)]
    half = sp.Rational(1, 2)
    c = [[[alg.finish((dD[i][j][k] + dD[i][k][j] - dD[j][k][i]) * half) for k in range(n)] for j in range(n)]
         for i in range(n)]
    Df = sp.Matrix(n, n, lambda i, j: alg.finish(D[i][j]))
    C = sp.Matrix(n, n, lambda i, j: sum(c[i][j][k] * qd[k] for k in range(n)))
    return LagrangeModel(q, qd, Df, sp.Array(c), C, sp.Matrix([alg.finish(e) for e in gvec]), alg.finish(P), tuple(g0))


def _from_jacobians(rows: list, q: tuple, qd: tuple, convention: str, g0: list) -> LagrangeModel:
    n = len(rows)
    tape = Tape()
    D, dD, gvec, P = jacobian_terms(rows, q, convention, _exact, g0, tape)
    half = sp.Rational(1, 2)
    c = [[[(dD[i][j][k] + dD[i][k][j] - dD[j][k][i]) * half for k in range(n)] for j in range(n)] for i in range(n)]
    C = sp.Matrix(n, n, lambda i, j: sum((c[i][j][k] * qd[k] for k in range(n)), sp.Integer(0)))
    return LagrangeModel(q, qd, sp.Matrix(D), sp.Array(c), C, sp.Matrix(gvec), P, tuple(g0), False,
                         tuple(tape.definitions))
