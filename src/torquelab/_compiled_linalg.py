"""Compiled linear algebra and rotations (numba) the laws and the loop share.

Small fixed-size routines where LAPACK's calls cost more than the work: the
smallest singular value by one-sided Jacobi, SO(3) log and exp, a Cholesky
factor, the filtered pseudoinverse of control/_task.py, LU solves and
matrix-vector products on row-major blocks.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import jit

__all__ = ["smallest_singular_value", "log3", "exp3", "so3_coefficients", "skew_into", "cholesky", "filtered_pinv",
           "mv", "matvec", "lu_solve"]

@jit
def smallest_singular_value(J, rows, G):
    """The smallest singular value of J[:rows] (rows x n, rows <= n) by one-sided Jacobi (G: (n, rows) scratch).

    Hestenes' method: rotate pairs of columns of G = J' until all are
    orthogonal (to 1e-15 of their norms); the singular values are then the
    column norms, each to a few ulp relative (unlike the eigenvalues of J J').
    """
    n = J.shape[1]
    for r in range(rows):
        for k in range(n):
            G[k, r] = J[r, k]
    for _ in range(60):
        rotated = False
        for p in range(rows - 1):
            for q in range(p + 1, rows):
                a, b, g = 0.0, 0.0, 0.0
                for k in range(n):
                    a += G[k, p] * G[k, p]
                    b += G[k, q] * G[k, q]
                    g += G[k, p] * G[k, q]
                if g == 0.0 or abs(g) <= 1e-15 * math.sqrt(a * b):
                    continue
                rotated = True
                zeta = (b - a) / (2.0 * g)
                t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                sn = c * t
                for k in range(n):
                    gp, gq = G[k, p], G[k, q]
                    G[k, p] = c * gp - sn * gq
                    G[k, q] = sn * gp + c * gq
        if not rotated:
            break
    low = math.inf
    for r in range(rows):
        acc = 0.0
        for k in range(n):
            acc += G[k, r] * G[k, r]
        low = min(low, math.sqrt(acc))
    return low



_SERIES = 0.05  # rad: control/_task.py's switch to the Taylor series of the SO(3) Jacobian coefficients


@jit
def so3_coefficients(theta):
    """control._task._coefficients: a = (1 - cos)/th^2, b = (th - sin)/th^3, a'(th)/th, b'(th)/th."""
    if theta < _SERIES:
        t2 = theta * theta
        return (0.5 - t2 / 24.0 + t2 * t2 / 720.0, 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0,
                -1.0 / 12.0 + t2 / 180.0 - t2 * t2 / 6720.0, -1.0 / 60.0 + t2 / 1260.0 - t2 * t2 / 60480.0)
    s, c = math.sin(theta), math.cos(theta)
    t2 = theta * theta
    return ((1.0 - c) / t2, (theta - s) / (t2 * theta), s / (t2 * theta) - 2.0 * (1.0 - c) / (t2 * t2),
            (1.0 - c) / (t2 * t2) - 3.0 * (theta - s) / (t2 * t2 * theta))


@jit
def skew_into(x, y, z, S):
    S[0, 0], S[0, 1], S[0, 2] = 0.0, -z, y
    S[1, 0], S[1, 1], S[1, 2] = z, 0.0, -x
    S[2, 0], S[2, 1], S[2, 2] = -y, x, 0.0


@jit
def log3(R, out):
    """out (3,) = the rotation vector of R (|out| <= pi), as pinocchio.log3.

    ``w = vee(R - R')`` is ``2 sin(theta) u`` and the trace ``1 + 2 cos(theta)``;
    theta from atan2 is accurate at every angle (the vector's direction from w
    loses a few digits as theta nears pi: ~1e-13 at pi - 1e-3, where the branch switches). Near a half turn, where w
    vanishes, the axis comes from the symmetric part ``B = (R + R')/2 - cos(theta) I
    = (1 - cos(theta)) u u'`` (its largest column), its sign from w.
    """
    wx, wy, wz = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    s2 = math.sqrt(wx * wx + wy * wy + wz * wz)  # 2 sin(theta)
    theta = math.atan2(0.5 * s2, c)
    if theta < 1e-4:  # theta / (2 sin theta) = 1/2 + theta^2 / 12 + O(theta^4)
        f = 0.5 + theta * theta / 12.0
        out[0], out[1], out[2] = f * wx, f * wy, f * wz
    elif theta < math.pi - 1e-3:
        f = theta / s2
        out[0], out[1], out[2] = f * wx, f * wy, f * wz
    else:
        m = 0 if (R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]) else (1 if R[1, 1] >= R[2, 2] else 2)
        ux = 0.5 * (R[0, m] + R[m, 0]) - (c if m == 0 else 0.0)
        uy = 0.5 * (R[1, m] + R[m, 1]) - (c if m == 1 else 0.0)
        uz = 0.5 * (R[2, m] + R[m, 2]) - (c if m == 2 else 0.0)
        norm = math.sqrt(ux * ux + uy * uy + uz * uz)
        if ux * wx + uy * wy + uz * wz < 0.0:
            norm = -norm
        out[0], out[1], out[2] = theta * ux / norm, theta * uy / norm, theta * uz / norm


@jit
def exp3(x, y, z, out):
    """out (3, 3) = exp([x, y, z]x) (Rodrigues; the series of its coefficients below 1e-4 rad)."""
    t2 = x * x + y * y + z * z
    theta = math.sqrt(t2)
    if theta < 1e-4:
        a, b = 1.0 - t2 / 6.0, 0.5 - t2 / 24.0
    else:
        a, b = math.sin(theta) / theta, (1.0 - math.cos(theta)) / t2
    out[0, 0] = 1.0 - b * (y * y + z * z)
    out[1, 1] = 1.0 - b * (x * x + z * z)
    out[2, 2] = 1.0 - b * (x * x + y * y)
    out[0, 1], out[1, 0] = b * x * y - a * z, b * x * y + a * z
    out[0, 2], out[2, 0] = b * x * z + a * y, b * x * z - a * y
    out[1, 2], out[2, 1] = b * y * z - a * x, b * y * z + a * x


_CONDITION = 1e-6  # filtered_pinv's Cholesky branch needs lambda_min(J J') > this times trace(J J')


@jit
def cholesky(A, shift, L):
    """L (lower) with L L' = A - shift I; False (L unfinished) when that is not positive definite."""
    d = A.shape[0]
    for j in range(d):
        acc = A[j, j] - shift
        for k in range(j):
            acc -= L[j, k] * L[j, k]
        if not acc > 0.0:
            return False
        L[j, j] = math.sqrt(acc)
        for i in range(j + 1, d):
            t = A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
        for i in range(j):
            L[i, j] = 0.0
    return True


@jit
def filtered_pinv(J, damping):
    """control._task.filtered_pinv: V diag(s / max(s^2, damping^2)) U' (0 for a zero singular value).

    Where every singular value of J (d x n, d <= n) is above ``damping`` the
    filter inverts them all, and the result is ``J' (J J')^-1``: two small
    Cholesky factorisations instead of an SVD (LAPACK's costs ~15 us for
    6 x 7, most of a task-space law's step). That product squares J's
    condition number, so it is taken only where ``J J' - shift I`` factors
    with ``shift = max(damping^2, 1e-6 trace(J J'))``: then no singular value
    is filtered and ``cond(J)^2 < 1e6 d``, a relative error below ~1e-10.
    Elsewhere (near a singularity, where the damping filters) the SVD, as the
    Python law.
    """
    d, n = J.shape
    A = np.empty((d, d))
    for r in range(d):
        for c in range(r, d):
            acc = 0.0
            for k in range(n):
                acc += J[r, k] * J[c, k]
            A[r, c] = acc
            A[c, r] = acc
    L = np.empty((d, d))
    trace = 0.0
    for r in range(d):
        trace += A[r, r]
    shift = max(damping * damping, _CONDITION * trace)
    if trace > 0.0 and cholesky(A, shift, L) and cholesky(A, 0.0, L):
        P = np.empty((n, d))
        y = np.empty(d)
        for col in range(n):  # row col of P = column col of (J J')^-1 J
            for r in range(d):  # L y = J[:, col]
                acc = J[r, col]
                for k in range(r):
                    acc -= L[r, k] * y[k]
                y[r] = acc / L[r, r]
            for r in range(d - 1, -1, -1):  # L' x = y
                acc = y[r]
                for k in range(r + 1, d):
                    acc -= L[k, r] * P[col, k]
                P[col, r] = acc / L[r, r]
        return P
    U, sv, Vt = np.linalg.svd(J, full_matrices=False)
    m = sv.shape[0]
    inv = np.empty(m)
    for i in range(m):
        if damping > 0:
            inv[i] = sv[i] / max(sv[i] * sv[i], damping * damping)
        else:
            inv[i] = 1.0 / sv[i] if sv[i] > 0 else 0.0
    P = np.empty((n, d))
    for r in range(n):
        for c in range(d):
            acc = 0.0
            for i in range(m):
                acc += Vt[i, r] * inv[i] * U[c, i]
            P[r, c] = acc
    return P


@jit
def mv(A, x):
    """A @ x for a 2-D array of any layout (numba's @ wants contiguous operands)."""
    out = np.empty(A.shape[0])
    for r in range(A.shape[0]):
        acc = 0.0
        for c in range(A.shape[1]):
            acc += A[r, c] * x[c]
        out[r] = acc
    return out


@jit
def matvec(M, o, rows, cols, x, out):
    """out = M[o : o + rows cols] (a row-major rows x cols matrix) @ x."""
    for j in range(rows):
        acc = 0.0
        b = o + j * cols
        for c in range(cols):
            acc += M[b + c] * x[c]
        out[j] = acc


@jit
def lu_solve(A, b, x):
    """x = A^-1 b by Gaussian elimination with partial pivoting (A, b are overwritten); False at a zero pivot."""
    n = b.shape[0]
    for c in range(n):
        m = c
        for r in range(c + 1, n):
            if abs(A[r, c]) > abs(A[m, c]):
                m = r
        if A[m, c] == 0.0:
            return False
        if m != c:
            for j in range(n):
                A[c, j], A[m, j] = A[m, j], A[c, j]
            b[c], b[m] = b[m], b[c]
        for r in range(c + 1, n):
            f = A[r, c] / A[c, c]
            for j in range(c, n):
                A[r, j] -= f * A[c, j]
            b[r] -= f * b[c]
    for r in range(n - 1, -1, -1):
        acc = b[r]
        for j in range(r + 1, n):
            acc -= A[r, j] * x[j]
        x[r] = acc / A[r, r]
    return True


