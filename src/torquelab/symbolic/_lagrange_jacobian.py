"""Euler-Lagrange equations of larger DH arms from link Jacobians, without expansion.

The exact path of :func:`torquelab.symbolic.lagrange` expands every entry
into a canonical polynomial in sines and cosines; beyond three joints those
polynomials have tens of thousands of terms. Here the same quantities are
built as a straight-line program: every intermediate quantity (an entry of a
link transform, of a Jacobian column, of a cross product) is named by a
new symbol ``w_k`` defined by a short expression in q and earlier ``w``, so
nothing is expanded and nothing is computed twice:

* ``Jv_i`` column j: ``z_j x (p_ci - o_j)`` for a revolute joint, ``z_j``
  for a prismatic one; ``Jw_i`` column j: ``z_j`` (revolute, j <= i);
* ``D = sum_i m_i Jv_i^T Jv_i + Jw_i^T (R_i I_i R_i^T) Jw_i``;
* ``dD/dq_k`` from the derivatives of the geometry, not from ``sympy.diff``:
  a direction v carried by joint k turns as ``dv/dq_k = z_k x v`` and a
  point p as ``dp/dq_k = z_k x (p - o_k)`` (revolute; prismatic:
  ``dv/dq_k = 0``, ``dp/dq_k = z_k``), and ``d(R I R^T)/dq_k = S W - W S``
  with ``S = [z_k]x``;
* Christoffel symbols ``c_ijk = (dD_ij/dq_k + dD_ik/dq_j - dD_jk/dq_i) / 2``,
  ``g_j = -sum_i m_i g0 . Jv_i[:, j]`` (``= dP/dq_j``), ``P = -sum_i m_i g0 . p_ci``.

Joint k moves the axis (and the axis point) of joint j only for k < j
(both conventions: a joint's own motion leaves its axis in place), and the
centre of mass and orientation of link i for k <= i. The definitions are
what :meth:`LagrangeModel.lambdify` evaluates, in order, before the entries.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

__all__ = ["jacobian_terms", "Tape"]


class Tape:
    """Definitions ``w_k = expression`` of a straight-line program (one per call, never shared)."""

    def __init__(self) -> None:
        self.definitions: list = []

    def __call__(self, expr):
        expr = sp.sympify(expr)
        if expr.is_Atom or (expr.is_Mul and len(expr.args) == 2 and expr.args[0].is_Number and expr.args[1].is_Atom):
            return expr  # a number, a symbol or c * symbol: nothing to save
        w = sp.Symbol(f"w_{len(self.definitions) + 1}", real=True)
        self.definitions.append((w, expr))
        return w

    def vec(self, v: list) -> list:
        return [self(e) for e in v]


def _cross(a: list, b: list) -> list:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _sub(a: list, b: list) -> list:
    return [x - y for x, y in zip(a, b)]


def _dot(a: list, b: list) -> sp.Expr:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _matvec(A: list, v: list) -> list:
    return [_dot(row, v) for row in A]


def _mat(A: list, B: list) -> list:
    return [[sum((A[i][k] * B[k][j] for k in range(3)), sp.Integer(0)) for j in range(3)] for i in range(3)]


def _skew(z: list) -> list:
    zero = sp.Integer(0)
    return [[zero, -z[2], z[1]], [z[2], zero, -z[0]], [-z[1], z[0], zero]]


def _rz(s, c):
    return [[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]


def _rx(s, c):
    return [[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]]


def _tr(x=0, z=0):
    return [[1, 0, 0, x], [0, 1, 0, 0], [0, 0, 1, z], [0, 0, 0, 1]]


def _matmul4(A: list, B: list) -> list:
    return [[sum((A[i][k] * B[k][j] for k in range(4)), sp.Integer(0)) for j in range(4)] for i in range(4)]


def jacobian_terms(rows: list, q: tuple, convention: str, exact, g0: list, tape: Tape) -> tuple:
    """D, dD/dq, g and P of a DH arm as unexpanded expression trees.

    Parameters
    ----------
    rows : list of DHLink, length n
    q : tuple of sympy.Symbol, length n
    convention : {"standard", "modified"}
    exact : callable
        ``exact(x, angle=False)``: a float as an exact SymPy number.
    g0 : list of sympy.Expr, length 3
        Gravity in the base frame [m/s^2].
    tape : Tape
        Receives the definitions of the intermediate symbols.

    Returns
    -------
    All in q and the tape's symbols.

    D : list of list of sympy.Expr, shape (n, n)
    dD : list, shape (n, n, n)
        ``dD[i][j][k] = dD_ij / dq_k``.
    g : list of sympy.Expr, length n
    P : sympy.Expr
    """
    n = len(rows)
    zero = sp.Integer(0)
    T = [[sp.Integer(int(i == j)) for j in range(4)] for i in range(4)]
    axes, points, revolute = [], [], []
    links = []  # (mass, com point, W = R I R^T, last joint index)
    for i, row in enumerate(rows):
        rev = row.joint == "revolute"
        revolute.append(rev)
        theta = q[i] + exact(row.offset, True) if rev else exact(row.offset, True)
        d = exact(row.d) + (0 if rev else q[i])
        st, ct = sp.sin(theta), sp.cos(theta)
        sa, ca = sp.sin(exact(row.alpha, True)), sp.cos(exact(row.alpha, True))
        a = exact(row.a)
        if convention == "standard":
            axes.append([T[r][2] for r in range(3)])
            points.append([T[r][3] for r in range(3)])
            steps = (_rz(st, ct), _tr(z=d), _tr(x=a), _rx(sa, ca))
        else:
            for step in (_rx(sa, ca), _tr(x=a)):
                T = [tape.vec(r) for r in _matmul4(T, step)]
            axes.append([T[r][2] for r in range(3)])
            points.append([T[r][3] for r in range(3)])
            steps = (_rz(st, ct), _tr(z=d))
        for step in steps:
            T = [tape.vec(r) for r in _matmul4(T, step)]
        if row.mass == 0 and not np.any(row.inertia):
            continue
        R = [T[r][:3] for r in range(3)]
        com = [exact(c) for c in row.com]
        p = tape.vec([_dot(R[r], com) + T[r][3] for r in range(3)])
        inertia = [[exact(v) for v in line] for line in np.asarray(row.inertia)]
        W = [tape.vec(r) for r in _mat([tape.vec(r) for r in _mat(R, inertia)], [list(col) for col in zip(*R)])]
        links.append((exact(row.mass), p, W, i))

    def turn(v: list, k: int) -> list:  # d v / d q_k for a direction carried by joint k
        return tape.vec(_cross(axes[k], v)) if revolute[k] else [zero, zero, zero]

    def move(p: list, k: int) -> list:  # d p / d q_k for a point carried by joint k
        return tape.vec(_cross(axes[k], tape.vec(_sub(p, points[k])))) if revolute[k] else list(axes[k])

    D = [[zero] * n for _ in range(n)]
    dD = [[[zero] * n for _ in range(n)] for _ in range(n)]
    gvec = [zero] * n
    P = zero
    for m, p, W, i in links:
        arms = [tape.vec(_sub(p, points[j])) if j <= i else None for j in range(n)]
        Jv = [(tape.vec(_cross(axes[j], arms[j])) if revolute[j] else list(axes[j])) if j <= i else None
              for j in range(n)]
        Jw = [list(axes[j]) if (j <= i and revolute[j]) else None for j in range(n)]
        WJw = [tape.vec(_matvec(W, w)) if w is not None else None for w in Jw]
        for r in range(n):
            for c in range(r, n):
                if Jv[r] is None or Jv[c] is None:
                    continue
                D[r][c] += m * tape(_dot(Jv[r], Jv[c])) + (_dot(Jw[r], WJw[c]) if Jw[r] and Jw[c] else zero)
        for k in range(i + 1):  # joints beyond i do not move link i
            dp = move(p, k)
            dJv, dJw = [], []
            for j in range(n):
                if j > i:
                    dJv.append(None)
                    dJw.append(None)
                    continue
                dz = turn(axes[j], k) if k < j else [zero, zero, zero]
                if revolute[j]:
                    do = move(points[j], k) if k < j else [zero, zero, zero]
                    darm = tape.vec(_sub(dp, do))
                    dJv.append(tape.vec([x + y for x, y in zip(_cross(dz, arms[j]), _cross(axes[j], darm))]))
                    dJw.append(dz)
                else:
                    dJv.append(dz)
                    dJw.append(None)
            if revolute[k]:
                S = _skew(axes[k])
                SW, WS = _mat(S, W), _mat(W, S)
                dW = [tape.vec([SW[r][c] - WS[r][c] for c in range(3)]) for r in range(3)]
            else:
                dW = None
            for r in range(n):
                for c in range(r, n):
                    if Jv[r] is None or Jv[c] is None:
                        continue
                    term = m * (_dot(dJv[r], Jv[c]) + _dot(Jv[r], dJv[c]))
                    if Jw[r] is not None and Jw[c] is not None:
                        term += _dot(dJw[r], WJw[c]) + _dot(WJw[r], dJw[c])
                        if dW is not None:
                            term += _dot(Jw[r], _matvec(dW, Jw[c]))
                    dD[r][c][k] += tape(term)
        for j in range(i + 1):
            gvec[j] -= m * _dot(g0, Jv[j])
        P -= m * _dot(g0, p)
    for r in range(n):
        for c in range(r):
            D[r][c] = D[c][r]
            for k in range(n):
                dD[r][c][k] = dD[c][r][k]
    return D, dD, gvec, P
