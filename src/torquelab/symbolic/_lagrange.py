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
of their decimal form) so that simplification is exact.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp

from .._validation import check_vector, strict_kwargs
from ..robot import DHLink
from ._simplify import simplify as _bounded_simplify
from ._system import ControlAffineSystem

__all__ = ["LagrangeModel", "NumericLagrange", "lagrange"]

_MAX_JOINTS = 3  # symbolic expressions grow fast; beyond 3 joints use the Pinocchio path
_PI_FRACTION_TOL = 1e-12  # an angle within this of k*pi/12 is that exact angle (float round-off)


def _exact(x: float, angle: bool = False) -> sp.Expr:
    if angle:
        k = round(x / (np.pi / 12))
        if abs(x - k * np.pi / 12) <= _PI_FRACTION_TOL:
            return sp.pi * sp.Rational(k, 12)
    return sp.nsimplify(repr(float(x)), rational=True)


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
    """Symbolic equations of motion of a small arm.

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
    """

    q: tuple
    qd: tuple
    D: sp.Matrix
    christoffel: sp.Array
    C: sp.Matrix
    g: sp.Matrix
    P: sp.Expr
    gravity: tuple

    @property
    def n(self) -> int:
        return len(self.q)

    def kinetic_energy(self) -> sp.Expr:
        """``qd^T D qd / 2``."""
        qd = sp.Matrix(self.qd)
        return sp.expand((qd.T * self.D * qd)[0] / 2)

    def torque(self, qdd: Sequence[sp.Expr] | None = None) -> sp.Matrix:
        """``D qdd + C qd + g`` (symbols ``qdd1..`` when ``qdd`` is not given)."""
        if qdd is None:
            qdd = sp.symbols(f"qdd1:{self.n + 1}", real=True)
        return self.D * sp.Matrix(qdd) + self.C * sp.Matrix(self.qd) + self.g

    def lambdify(self) -> NumericLagrange:
        """Numeric functions ``mass_matrix(q)``, ``coriolis_matrix(q, qd)``, ``gravity_torque(q)``, ``potential_energy(q)``."""
        q, qd = list(self.q), list(self.qd)
        return NumericLagrange(
            self.n,
            sp.lambdify([q], self.D.tolist(), modules="numpy"),
            sp.lambdify([q, qd], self.C.tolist(), modules="numpy"),
            sp.lambdify([q], list(self.g), modules="numpy"),
            sp.lambdify([q], self.P, modules="numpy"),
        )

    def as_system(self, *, name: str = "manipulator") -> ControlAffineSystem:
        """The arm as ``xdot = f + G u`` with x = (q, qd), y = q (computed torque is its linearization)."""
        Dinv = self.D.inv().applyfunc(_bounded_simplify)
        qd = sp.Matrix(self.qd)
        acc = (-Dinv * (self.C * qd + self.g)).applyfunc(_bounded_simplify)
        f = [*self.qd, *acc]
        G = sp.Matrix.vstack(sp.zeros(self.n, self.n), Dinv)
        return ControlAffineSystem([*self.q, *self.qd], [f"u{i + 1}" for i in range(self.n)], f, G, list(self.q), name=name)


def _as_link(row: Any, k: int) -> DHLink:
    if isinstance(row, DHLink):
        return row
    if isinstance(row, dict):
        try:
            return DHLink(**row)
        except TypeError as exc:
            raise ValueError(f"dh_table[{k}]: {exc}") from None
    raise ValueError(f"dh_table[{k}]: expected a DHLink or a mapping of its fields, got {type(row).__name__}")


class _TrigAlgebra:
    """Polynomials in ``(sin, cos)`` pairs reduced modulo ``s^2 + c^2 - 1``.

    Every angle (joint angle or constant twist) gets a pair of symbols; a
    polynomial is kept with each ``s`` to degree <= 1, which is a canonical
    form (the relations are a Groebner basis: their leading terms ``s_i^2``
    are coprime), so cancellation is exact and fast where ``trigsimp`` on
    the same entries takes minutes for three joints.
    """

    def __init__(self) -> None:
        self.pairs: list[tuple[sp.Symbol, sp.Symbol]] = []
        self.values: dict[sp.Symbol, sp.Expr] = {}
        self.derivative: dict[sp.Symbol, tuple[sp.Symbol, sp.Symbol]] = {}  # q_i -> (s_i, c_i)

    def angle(self, value: sp.Expr, label: str) -> tuple[sp.Expr, sp.Expr]:
        if value.is_number and (2 * value / sp.pi).is_integer:
            return sp.sin(value), sp.cos(value)  # exactly 0 or +-1
        s, c = sp.Symbol(f"_s{label}", real=True), sp.Symbol(f"_c{label}", real=True)
        self.pairs.append((s, c))
        self.values[s], self.values[c] = sp.sin(value), sp.cos(value)
        return s, c

    def reduce(self, expr: sp.Expr) -> sp.Expr:
        expr = sp.expand(expr)
        for s, c in self.pairs:
            if not expr.has(s):
                continue
            terms = sp.Poly(expr, s).terms()
            expr = sp.expand(sum(coeff * s ** (k % 2) * (1 - c**2) ** (k // 2) for (k,), coeff in terms))
        return expr

    def diff(self, expr: sp.Expr, q: sp.Symbol) -> sp.Expr:
        out = sp.diff(expr, q)
        if q in self.derivative:
            s, c = self.derivative[q]
            out += sp.diff(expr, s) * c - sp.diff(expr, c) * s
        return self.reduce(out)

    def finish(self, expr: sp.Expr) -> sp.Expr:
        return sp.collect(sp.expand(expr.subs(self.values)), list(self.values.values()))


@strict_kwargs
def lagrange(
    dh_table: Sequence[Any],
    *,
    convention: str = "standard",
    gravity: Any = (0.0, 0.0, -9.81),
) -> LagrangeModel:
    """Euler-Lagrange equations of motion of a 1-3 joint arm from its DH table.

    Entries are simplified exactly: polynomials in the sines and cosines of
    the joint angles (and of constant twists) with ``sin^2 = 1 - cos^2``
    applied until every sine appears at most to the first power.

    Parameters
    ----------
    dh_table : sequence of DHLink (or mappings of its fields), length 1-3
    convention : {"standard", "modified"}
    gravity : array_like, shape (3,)
        Gravity acceleration in the base frame [m/s^2].

    Returns
    -------
    LagrangeModel
    """
    if convention not in ("standard", "modified"):
        raise ValueError(f"convention: expected 'standard' or 'modified', got {convention!r}")
    if isinstance(dh_table, (str, bytes)) or not isinstance(dh_table, Sequence) or not 1 <= len(dh_table) <= _MAX_JOINTS:
        raise ValueError(f"dh_table: expected 1 to {_MAX_JOINTS} DH rows, got {dh_table!r}")
    rows = [_as_link(r, k) for k, r in enumerate(dh_table)]
    g0 = sp.Matrix([_exact(v) for v in check_vector(gravity, "gravity", 3)])
    n = len(rows)
    q = sp.symbols(f"q1:{n + 1}", real=True)
    qd = sp.symbols(f"qd1:{n + 1}", real=True)
    alg = _TrigAlgebra()

    def rot_z(s: sp.Expr, c: sp.Expr) -> sp.Matrix:
        return sp.Matrix([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])

    def rot_x(s: sp.Expr, c: sp.Expr) -> sp.Matrix:
        return sp.Matrix([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])

    T = sp.eye(4)
    D = sp.zeros(n, n)
    P = sp.Integer(0)
    axes: list[sp.Matrix | None] = []
    for i, row in enumerate(rows):
        revolute = row.joint == "revolute"
        if revolute:
            st, ct = alg.angle(q[i] + _exact(row.offset, True), f"t{i + 1}")
            alg.derivative[q[i]] = (st, ct)
            d = _exact(row.d)
        else:
            st, ct = alg.angle(_exact(row.offset, True), f"t{i + 1}")
            d = _exact(row.d) + q[i]
        sa, ca = alg.angle(_exact(row.alpha, True), f"a{i + 1}")
        a = _exact(row.a)
        if convention == "standard":
            axis = T[:3, 2]
            T = T * rot_z(st, ct) * _trans(z=d) * _trans(x=a) * rot_x(sa, ca)
        else:
            T = T * rot_x(sa, ca) * _trans(x=a) * rot_z(st, ct) * _trans(z=d)
            axis = T[:3, 2]
        T = T.applyfunc(alg.reduce)
        axes.append(axis if revolute else None)
        if row.mass == 0 and not np.any(row.inertia):
            continue
        com = sp.Matrix([_exact(c) for c in row.com])
        R = T[:3, :3]
        p = (R * com + T[:3, 3]).applyfunc(alg.reduce)
        Jv = sp.Matrix(3, n, lambda r, j: alg.diff(p[r], q[j]))
        Jw = sp.zeros(3, n)
        for j in range(i + 1):
            if axes[j] is not None:
                Jw[:, j] = axes[j]
        inertia = sp.Matrix(3, 3, [_exact(v) for v in np.asarray(row.inertia).ravel()])
        m = _exact(row.mass)
        D += m * Jv.T * Jv + Jw.T * (R * inertia * R.T) * Jw
        P += -m * (g0.T * p)[0]
    D = D.applyfunc(alg.reduce)
    P = alg.reduce(P)
    gvec = [alg.diff(P, qi) for qi in q]
    c = [[[alg.reduce((alg.diff(D[i, j], q[k]) + alg.diff(D[i, k], q[j]) - alg.diff(D[j, k], q[i])) / 2)
           for k in range(n)] for j in range(n)] for i in range(n)]
    cf = [[[alg.finish(c[i][j][k]) for k in range(n)] for j in range(n)] for i in range(n)]
    Df = D.applyfunc(alg.finish)
    C = sp.Matrix(n, n, lambda i, j: sum(cf[i][j][k] * qd[k] for k in range(n)))
    return LagrangeModel(q, qd, Df, sp.Array(cf), C, sp.Matrix([alg.finish(e) for e in gvec]), alg.finish(P), tuple(g0))
