"""Compiled rigid-body dynamics: RNEA, ABA, CRBA (numba), on the model tuple of ``robot.compiled``.

The compiled laws (torquelab.control) and the compiled loop (torquelab.sim) call
these; ``torquelab.robot.compiled`` is their public face. A change here
recompiles every cached function that uses them (``torquelab._jit``).

Conventions are Pinocchio's (the one source of dynamics truth, which the tests
compare these kernels with on every built-in robot): spatial vectors are
``(linear, angular)``, each body's quantities are expressed in its own joint
frame, ``liMi = jointPlacement * joint_motion(q)`` maps joint ``i``'s frame into
its parent's, and gravity enters as the base acceleration ``a_0 = (-g, 0)``.
A model is the tuple ``(parent, jtype, frame, rot, trans, inertia, armature,
a0, damping, coulomb)`` built by ``torquelab.robot.compiled.model_arrays``, in which
every joint frame is turned (by the constant rotation ``frame``, Q e_z = axis)
so that the joint moves about or along its own z axis: ``S = e_5`` (revolute)
or ``e_2`` (prismatic), so ``U = IA S`` is a column of ``IA`` and ``S^T f`` an
entry of ``f``; the joint-space quantities are those of Pinocchio's model:

- ``parent`` (n,) int64: the parent joint's index, -1 for the base;
- ``jtype`` (n,) int64: 0 revolute about z, 1 prismatic along z;
- ``frame`` (n, 3, 3): Q of each joint (not read by the kernels);
- ``rot`` (n, 3, 3), ``trans`` (n, 3): the turned joint placements at q = 0,
  ``Q_parent^T P Q`` and ``Q_parent^T t``;
- ``inertia`` (n, 21): each body's spatial inertia in its turned joint frame,
  packed (the upper triangle row by row, see ``_sym_times``);
- ``armature`` (n,): rotor inertia added to M's diagonal;
- ``a0`` (6,): the base acceleration (-g, 0);
- ``damping``, ``coulomb`` (n,): B's diagonal and F_c.

Every 6-vector and packed inertia is read into scalars and written back once:
numba cannot prove that arrays do not alias, so array-and-loop code reloads
its operands after every store (measured 2x slower on panda's ABA).

The derivations are Featherstone's (Rigid Body Dynamics Algorithms, ch. 5 and
7) in Pinocchio's local-frame form:

RNEA: ``v_i = X_i v_p + S_i qd_i``, ``a_i = X_i a_p + S_i qdd_i + v_i x S_i qd_i``,
``f_i = I_i a_i + v_i x* I_i v_i``; backwards ``tau_i = S_i^T f_i + armature_i qdd_i``
and ``f_p += X_i^T f_i``, where ``X_i`` is the motion transform from the parent's
frame to joint i's (``liMi.actInv``).

ABA: articulated inertias ``IA_i`` and bias forces ``pA_i`` from the leaves,
``U = IA S``, ``D = S^T U + armature``, ``u = tau - S^T pA``; the parent gets
``X^T (IA - U U^T / D) X`` and ``X^T (pA + Ia c + U u / D)``; forwards
``qdd_i = (u_i - U_i^T (X_i a_p + c_i)) / D_i`` with ``c_i = v_i x S_i qd_i``.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import jit

__all__ = ["workspace", "task_workspace", "rnea", "aba", "inverse", "forward", "crba", "sign"]

# the rigid-body kernels may fuse a multiply and an add (FMA: one rounding instead of two); no other
# fast-math licence (no-NaN or no-inf assumptions would void the loop's finiteness checks)
_CONTRACT = {"contract"}


@jit
def workspace(n):
    """Scratch arrays for :func:`rnea` and :func:`aba` on a model of ``n`` joints.

    ``(R, p, V, A, F, IA, Cb, U, D, uu)``: the joint poses, velocities,
    accelerations, forces (RNEA) or bias forces (ABA), packed articulated
    inertias (n, 21), bias accelerations, ``U = IA S``, ``D`` and ``u``.
    """
    return (np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6)),
            np.empty((n, 21)), np.empty((n, 6)), np.empty((n, 6)), np.empty(n), np.empty(n))


@jit
def task_workspace(n):
    """Scratch of the task-space laws (``_task_law``) for n joints: ``(oR, op, pose, J, jdq, M)``.

    The joints' world rotations (n, 3, 3) and positions (n, 3), the frame's
    pose (4, 4), its Jacobian (6, n) and Jdot qd (6,), and the mass matrix (n, n).
    """
    return (np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((4, 4)), np.empty((6, n)), np.empty(6), np.empty((n, n)))


@jit(fastmath=_CONTRACT, inline="always")
def _placement(model, ws, q):
    """liMi of every joint at q into ws[0] (R) and ws[1] (p): R = P Rz(q), p = t (revolute), p = t + q P e_z."""
    jtype, rot, trans = model[1], model[3], model[4]
    R, p = ws[0], ws[1]
    n = jtype.shape[0]
    for i in range(n):
        P = rot[i]
        if jtype[i] == 0:
            s, c = math.sin(q[i]), math.cos(q[i])
            for r in range(3):
                a, b = P[r, 0], P[r, 1]
                R[i, r, 0] = c * a + s * b
                R[i, r, 1] = c * b - s * a
                R[i, r, 2] = P[r, 2]
                p[i, r] = trans[i, r]
        else:
            d = q[i]
            for r in range(3):
                R[i, r, 0], R[i, r, 1], R[i, r, 2] = P[r, 0], P[r, 1], P[r, 2]
                p[i, r] = trans[i, r] + d * P[r, 2]


@jit(fastmath=_CONTRACT)
def _act_inv(R, p, i, m, out):
    """out = liMi^-1 m for a motion vector m (6,) in the parent's frame: (R^T (v - p x w), R^T w)."""
    m0, m1, m2, m3, m4, m5 = m[0], m[1], m[2], m[3], m[4], m[5]
    p0, p1, p2 = p[i, 0], p[i, 1], p[i, 2]
    vx = m0 - (p1 * m5 - p2 * m4)
    vy = m1 - (p2 * m3 - p0 * m5)
    vz = m2 - (p0 * m4 - p1 * m3)
    r00, r01, r02 = R[i, 0, 0], R[i, 0, 1], R[i, 0, 2]
    r10, r11, r12 = R[i, 1, 0], R[i, 1, 1], R[i, 1, 2]
    r20, r21, r22 = R[i, 2, 0], R[i, 2, 1], R[i, 2, 2]
    out[0] = r00 * vx + r10 * vy + r20 * vz
    out[1] = r01 * vx + r11 * vy + r21 * vz
    out[2] = r02 * vx + r12 * vy + r22 * vz
    out[3] = r00 * m3 + r10 * m4 + r20 * m5
    out[4] = r01 * m3 + r11 * m4 + r21 * m5
    out[5] = r02 * m3 + r12 * m4 + r22 * m5


@jit(fastmath=_CONTRACT)
def _act_force(R, p, i, f0, f1, f2, n0, n1, n2, out):
    """out += liMi f for a force f = (f, n) in joint i's frame: (R f, R n + p x R f)."""
    r00, r01, r02 = R[i, 0, 0], R[i, 0, 1], R[i, 0, 2]
    r10, r11, r12 = R[i, 1, 0], R[i, 1, 1], R[i, 1, 2]
    r20, r21, r22 = R[i, 2, 0], R[i, 2, 1], R[i, 2, 2]
    p0, p1, p2 = p[i, 0], p[i, 1], p[i, 2]
    fx = r00 * f0 + r01 * f1 + r02 * f2
    fy = r10 * f0 + r11 * f1 + r12 * f2
    fz = r20 * f0 + r21 * f1 + r22 * f2
    out[0] += fx
    out[1] += fy
    out[2] += fz
    out[3] += r00 * n0 + r01 * n1 + r02 * n2 + (p1 * fz - p2 * fy)
    out[4] += r10 * n0 + r11 * n1 + r12 * n2 + (p2 * fx - p0 * fz)
    out[5] += r20 * n0 + r21 * n1 + r22 * n2 + (p0 * fy - p1 * fx)


@jit(fastmath=_CONTRACT)
def _sym_mul(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20,
             v0, v1, v2, v3, v4, v5):
    """m v for a packed symmetric 6 x 6 matrix given as its 21 entries (the map of tools/gen_inertia_transform.py)."""
    return (m0 * v0 + m1 * v1 + m2 * v2 + m3 * v3 + m4 * v4 + m5 * v5,
            m1 * v0 + m6 * v1 + m7 * v2 + m8 * v3 + m9 * v4 + m10 * v5,
            m2 * v0 + m7 * v1 + m11 * v2 + m12 * v3 + m13 * v4 + m14 * v5,
            m3 * v0 + m8 * v1 + m12 * v2 + m15 * v3 + m16 * v4 + m17 * v5,
            m4 * v0 + m9 * v1 + m13 * v2 + m16 * v3 + m18 * v4 + m19 * v5,
            m5 * v0 + m10 * v1 + m14 * v2 + m17 * v3 + m19 * v4 + m20 * v5)


@jit(fastmath=_CONTRACT)
def _sym_times(I, v0, v1, v2, v3, v4, v5):
    """I v for a packed symmetric 6 x 6 row I (21,)."""
    return _sym_mul(I[0], I[1], I[2], I[3], I[4], I[5], I[6], I[7], I[8], I[9], I[10], I[11], I[12], I[13], I[14],
                    I[15], I[16], I[17], I[18], I[19], I[20], v0, v1, v2, v3, v4, v5)


@jit(fastmath=_CONTRACT)
def _bias_tuple(I, v0, v1, v2, v3, v4, v5):
    """v x* (I v): (w x f, w x n + v x f) with (f, n) = I v (I packed (21,))."""
    h0, h1, h2, h3, h4, h5 = _sym_times(I, v0, v1, v2, v3, v4, v5)
    return (v4 * h2 - v5 * h1, v5 * h0 - v3 * h2, v3 * h1 - v4 * h0,
            v4 * h5 - v5 * h4 + (v1 * h2 - v2 * h1), v5 * h3 - v3 * h5 + (v2 * h0 - v0 * h2),
            v3 * h4 - v4 * h3 + (v0 * h1 - v1 * h0))


@jit(fastmath=_CONTRACT)
def _bias_force(I, v, out):
    """out = v x* (I v)."""
    out[0], out[1], out[2], out[3], out[4], out[5] = _bias_tuple(I, v[0], v[1], v[2], v[3], v[4], v[5])


@jit(fastmath=_CONTRACT)
def _inertia_to_parent(R, p, i, m, out, k):
    """out[k] += X^T Ia X, Ia the packed (21,) m, X = liMi.actInv as a matrix (tools/gen_inertia_transform.py)."""
    _inertia_to_parent_s(R, p, i, m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8], m[9], m[10], m[11], m[12],
                         m[13], m[14], m[15], m[16], m[17], m[18], m[19], m[20], out, k)


@jit(fastmath=_CONTRACT)
def _inertia_to_parent_s(R, p, i, m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17,
                         m18, m19, m20, out, k):
    """:func:`_inertia_to_parent` of an inertia given as its 21 packed entries."""
    r0, r1, r2 = R[i, 0, 0], R[i, 0, 1], R[i, 0, 2]
    r3, r4, r5 = R[i, 1, 0], R[i, 1, 1], R[i, 1, 2]
    r6, r7, r8 = R[i, 2, 0], R[i, 2, 1], R[i, 2, 2]
    p0, p1, p2 = p[i, 0], p[i, 1], p[i, 2]
    # --- generated by tools/gen_inertia_transform.py ---
    x0 = m0*r0 + m1*r1 + m2*r2
    x1 = m1*r0 + m6*r1 + m7*r2
    x2 = m11*r2 + m2*r0 + m7*r1
    x3 = r0*x0 + r1*x1 + r2*x2
    x4 = r3*x0 + r4*x1 + r5*x2
    x5 = r6*x0 + r7*x1 + r8*x2
    x6 = m0*r6 + m1*r7 + m2*r8
    x7 = m1*r6 + m6*r7 + m7*r8
    x8 = m11*r8 + m2*r6 + m7*r7
    x9 = r0*x6 + r1*x7 + r2*x8
    x10 = m0*r3 + m1*r4 + m2*r5
    x11 = m1*r3 + m6*r4 + m7*r5
    x12 = m11*r5 + m2*r3 + m7*r4
    x13 = r0*x10 + r1*x11 + r2*x12
    x14 = m12*r2 + m3*r0 + m8*r1
    x15 = m13*r2 + m4*r0 + m9*r1
    x16 = m10*r1 + m14*r2 + m5*r0
    x17 = r0*x14 + r1*x15 + r2*x16
    x18 = p2*x3
    x19 = p0*x9
    x20 = r3*x14 + r4*x15 + r5*x16
    x21 = p0*x13 - p1*x3
    x22 = r6*x14 + r7*x15 + r8*x16
    x23 = r3*x10 + r4*x11 + r5*x12
    x24 = r6*x10 + r7*x11 + r8*x12
    x25 = r3*x6 + r4*x7 + r5*x8
    x26 = p1*x25 - p2*x23
    x27 = m12*r5 + m3*r3 + m8*r4
    x28 = m13*r5 + m4*r3 + m9*r4
    x29 = m10*r4 + m14*r5 + m5*r3
    x30 = r0*x27 + r1*x28 + r2*x29
    x31 = p2*x4
    x32 = p0*x25
    x33 = r3*x27 + r4*x28 + r5*x29
    x34 = p0*x23 - p1*x4
    x35 = r6*x27 + r7*x28 + r8*x29
    x36 = r6*x6 + r7*x7 + r8*x8
    x37 = p1*x36 - p2*x24
    x38 = m12*r8 + m3*r6 + m8*r7
    x39 = m13*r8 + m4*r6 + m9*r7
    x40 = m10*r7 + m14*r8 + m5*r6
    x41 = r0*x38 + r1*x39 + r2*x40
    x42 = p2*x5
    x43 = p0*x36
    x44 = r3*x38 + r4*x39 + r5*x40
    x45 = p0*x24 - p1*x5
    x46 = r6*x38 + r7*x39 + r8*x40
    x47 = m15*r0 + m16*r1 + m17*r2
    x48 = m16*r0 + m18*r1 + m19*r2
    x49 = m17*r0 + m19*r1 + m20*r2
    x50 = 2*p1
    x51 = 2*p2
    x52 = -x42 + x43
    x53 = m15*r3 + m16*r4 + m17*r5
    x54 = m16*r3 + m18*r4 + m19*r5
    x55 = m17*r3 + m19*r4 + m20*r5
    x56 = 2*p0
    out[k, 0] += x3
    out[k, 1] += x4
    out[k, 2] += x5
    out[k, 3] += p1*x9 - p2*x13 + x17
    out[k, 4] += x18 - x19 + x20
    out[k, 5] += x21 + x22
    out[k, 6] += x23
    out[k, 7] += x24
    out[k, 8] += x26 + x30
    out[k, 9] += x31 - x32 + x33
    out[k, 10] += x34 + x35
    out[k, 11] += x36
    out[k, 12] += x37 + x41
    out[k, 13] += x42 - x43 + x44
    out[k, 14] += x45 + x46
    out[k, 15] += p1*x37 - p2*x26 + r0*x47 + r1*x48 + r2*x49 - x30*x51 + x41*x50
    out[k, 16] += -p0*x41 + p1*x44 - p1*x52 + p2*x17 - p2*x33 + p2*(-x31 + x32) + r3*x47 + r4*x48 + r5*x49
    out[k, 17] += p0*x30 - p1*x17 + p1*x45 + p1*x46 - p2*x34 - p2*x35 + r6*x47 + r7*x48 + r8*x49
    out[k, 18] += p0*x52 - p2*(-x18 + x19) + r3*x53 + r4*x54 + r5*x55 + x20*x51 - x44*x56
    out[k, 19] += p0*x33 - p0*x45 - p0*x46 - p1*x20 + p2*x21 + p2*x22 + r6*x53 + r7*x54 + r8*x55
    out[k, 20] += p0*x34 - p1*x21 + r6*(m15*r6 + m16*r7 + m17*r8) + r7*(m16*r6 + m18*r7 + m19*r8) + r8*(m17*r6 + m19*r7 + m20*r8) - x22*x50 + x35*x56
    # --- end of generated code ---


@jit(fastmath=_CONTRACT)
def _motion_inv(R, p, i, m0, m1, m2, m3, m4, m5):
    """liMi^-1 m for a motion m in the parent's frame, as 6 scalars (see :func:`_act_inv`)."""
    p0, p1, p2 = p[i, 0], p[i, 1], p[i, 2]
    vx = m0 - (p1 * m5 - p2 * m4)
    vy = m1 - (p2 * m3 - p0 * m5)
    vz = m2 - (p0 * m4 - p1 * m3)
    r00, r01, r02 = R[i, 0, 0], R[i, 0, 1], R[i, 0, 2]
    r10, r11, r12 = R[i, 1, 0], R[i, 1, 1], R[i, 1, 2]
    r20, r21, r22 = R[i, 2, 0], R[i, 2, 1], R[i, 2, 2]
    return (r00 * vx + r10 * vy + r20 * vz, r01 * vx + r11 * vy + r21 * vz, r02 * vx + r12 * vy + r22 * vz,
            r00 * m3 + r10 * m4 + r20 * m5, r01 * m3 + r11 * m4 + r21 * m5, r02 * m3 + r12 * m4 + r22 * m5)


@jit(fastmath=_CONTRACT)
def rnea(model, ws, q, qd, qdd, out):
    """out = M(q) qdd + C(q, qd) qd + g(q) (rigid bodies and armature; no B, no Coulomb).

    The forward pass keeps each body's motion in scalars (one store per
    entry, for the children), as the module docstring says why.
    """
    parent, jtype, inertia, armature, a0 = model[0], model[1], model[5], model[6], model[7]
    R, p, V, A, F = ws[0], ws[1], ws[2], ws[3], ws[4]
    n = parent.shape[0]
    _placement(model, ws, q)
    for i in range(n):
        k = parent[i]
        if k < 0:
            v0, v1, v2, v3, v4, v5 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
            c0, c1, c2, c3, c4, c5 = _motion_inv(R, p, i, a0[0], a0[1], a0[2], a0[3], a0[4], a0[5])
        else:
            v0, v1, v2, v3, v4, v5 = _motion_inv(R, p, i, V[k, 0], V[k, 1], V[k, 2], V[k, 3], V[k, 4], V[k, 5])
            c0, c1, c2, c3, c4, c5 = _motion_inv(R, p, i, A[k, 0], A[k, 1], A[k, 2], A[k, 3], A[k, 4], A[k, 5])
        w = qd[i]
        # a += v x (S qd) + S qdd with S = e_5 (revolute about z) or e_2 (prismatic along z)
        if jtype[i] == 0:
            c0 += v1 * w
            c1 -= v0 * w
            c3 += v4 * w
            c4 -= v3 * w
            c5 += qdd[i]
            v5 += w
        else:
            c0 += v4 * w
            c1 -= v3 * w
            c2 += qdd[i]
            v2 += w
        V[i, 0], V[i, 1], V[i, 2], V[i, 3], V[i, 4], V[i, 5] = v0, v1, v2, v3, v4, v5
        A[i, 0], A[i, 1], A[i, 2], A[i, 3], A[i, 4], A[i, 5] = c0, c1, c2, c3, c4, c5
        I = inertia[i]
        b0, b1, b2, b3, b4, b5 = _bias_tuple(I, v0, v1, v2, v3, v4, v5)
        h0, h1, h2, h3, h4, h5 = _sym_times(I, c0, c1, c2, c3, c4, c5)
        F[i, 0], F[i, 1], F[i, 2], F[i, 3], F[i, 4], F[i, 5] = b0 + h0, b1 + h1, b2 + h2, b3 + h3, b4 + h4, b5 + h5
    for i in range(n - 1, -1, -1):
        f = F[i]
        out[i] = (f[5] if jtype[i] == 0 else f[2]) + armature[i] * qdd[i]
        k = parent[i]
        if k >= 0:
            _act_force(R, p, i, f[0], f[1], f[2], f[3], f[4], f[5], F[k])


@jit(fastmath=_CONTRACT)
def aba(model, ws, q, qd, tau, out):
    """out = M(q)^-1 (tau - C(q, qd) qd - g(q)) (rigid bodies and armature; no B, no Coulomb)."""
    parent, jtype, inertia, armature, a0 = model[0], model[1], model[5], model[6], model[7]
    R, p, V, A, PA, IA, Cb, U, D, uu = ws[0], ws[1], ws[2], ws[3], ws[4], ws[5], ws[6], ws[7], ws[8], ws[9]
    n = parent.shape[0]
    _placement(model, ws, q)
    for i in range(n):
        k = parent[i]
        if k < 0:
            v0, v1, v2, v3, v4, v5 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        else:
            v0, v1, v2, v3, v4, v5 = _motion_inv(R, p, i, V[k, 0], V[k, 1], V[k, 2], V[k, 3], V[k, 4], V[k, 5])
        w = qd[i]
        # c = v x (S qd) (computed with v before the joint's own S qd, which it is parallel to)
        if jtype[i] == 0:
            Cb[i, 0], Cb[i, 1], Cb[i, 2], Cb[i, 3], Cb[i, 4], Cb[i, 5] = v1 * w, -v0 * w, 0.0, v4 * w, -v3 * w, 0.0
            v5 += w
        else:
            Cb[i, 0], Cb[i, 1], Cb[i, 2], Cb[i, 3], Cb[i, 4], Cb[i, 5] = v4 * w, -v3 * w, 0.0, 0.0, 0.0, 0.0
            v2 += w
        V[i, 0], V[i, 1], V[i, 2], V[i, 3], V[i, 4], V[i, 5] = v0, v1, v2, v3, v4, v5
        I = inertia[i]
        for r in range(21):
            IA[i, r] = I[r]
        PA[i, 0], PA[i, 1], PA[i, 2], PA[i, 3], PA[i, 4], PA[i, 5] = _bias_tuple(I, v0, v1, v2, v3, v4, v5)
    for i in range(n - 1, -1, -1):
        m = IA[i]  # read once; the updated inertia goes to the parent from registers
        m0, m1, m2, m3, m4, m5, m6 = m[0], m[1], m[2], m[3], m[4], m[5], m[6]
        m7, m8, m9, m10, m11, m12, m13 = m[7], m[8], m[9], m[10], m[11], m[12], m[13]
        m14, m15, m16, m17, m18, m19, m20 = m[14], m[15], m[16], m[17], m[18], m[19], m[20]
        if jtype[i] == 0:  # U = IA e_5: the packed column 5
            u0, u1, u2, u3, u4, u5 = m5, m10, m14, m17, m19, m20
            Di, ui = u5 + armature[i], tau[i] - PA[i, 5]
        else:  # U = IA e_2
            u0, u1, u2, u3, u4, u5 = m2, m7, m11, m12, m13, m14
            Di, ui = u2 + armature[i], tau[i] - PA[i, 2]
        U[i, 0], U[i, 1], U[i, 2], U[i, 3], U[i, 4], U[i, 5] = u0, u1, u2, u3, u4, u5
        D[i], uu[i] = Di, ui
        k = parent[i]
        if k < 0:
            continue
        # Ia <- IA - U U^T / D; pa <- pA + Ia c + U u / D (both in joint i's frame)
        inv = 1.0 / Di
        g0, g1, g2, g3, g4, g5 = u0 * inv, u1 * inv, u2 * inv, u3 * inv, u4 * inv, u5 * inv
        m0 -= g0 * u0
        m1 -= g0 * u1
        m2 -= g0 * u2
        m3 -= g0 * u3
        m4 -= g0 * u4
        m5 -= g0 * u5
        m6 -= g1 * u1
        m7 -= g1 * u2
        m8 -= g1 * u3
        m9 -= g1 * u4
        m10 -= g1 * u5
        m11 -= g2 * u2
        m12 -= g2 * u3
        m13 -= g2 * u4
        m14 -= g2 * u5
        m15 -= g3 * u3
        m16 -= g3 * u4
        m17 -= g3 * u5
        m18 -= g4 * u4
        m19 -= g4 * u5
        m20 -= g5 * u5
        h0, h1, h2, h3, h4, h5 = _sym_mul(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16,
                                          m17, m18, m19, m20, Cb[i, 0], Cb[i, 1], Cb[i, 2], Cb[i, 3], Cb[i, 4],
                                          Cb[i, 5])
        s = ui * inv
        _act_force(R, p, i, PA[i, 0] + h0 + u0 * s, PA[i, 1] + h1 + u1 * s, PA[i, 2] + h2 + u2 * s,
                   PA[i, 3] + h3 + u3 * s, PA[i, 4] + h4 + u4 * s, PA[i, 5] + h5 + u5 * s, PA[k])
        _inertia_to_parent_s(R, p, i, m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17,
                             m18, m19, m20, IA, k)
    for i in range(n):
        k = parent[i]
        if k < 0:
            c0, c1, c2, c3, c4, c5 = _motion_inv(R, p, i, a0[0], a0[1], a0[2], a0[3], a0[4], a0[5])
        else:
            c0, c1, c2, c3, c4, c5 = _motion_inv(R, p, i, A[k, 0], A[k, 1], A[k, 2], A[k, 3], A[k, 4], A[k, 5])
        c0 += Cb[i, 0]
        c1 += Cb[i, 1]
        c2 += Cb[i, 2]
        c3 += Cb[i, 3]
        c4 += Cb[i, 4]
        c5 += Cb[i, 5]
        acc = U[i, 0] * c0 + U[i, 1] * c1 + U[i, 2] * c2 + U[i, 3] * c3 + U[i, 4] * c4 + U[i, 5] * c5
        qdd = (uu[i] - acc) / D[i]
        out[i] = qdd
        if jtype[i] == 0:
            c5 += qdd
        else:
            c2 += qdd
        A[i, 0], A[i, 1], A[i, 2], A[i, 3], A[i, 4], A[i, 5] = c0, c1, c2, c3, c4, c5



@jit(fastmath=_CONTRACT)
def sign(x):
    """np.sign: 0 at 0, NaN for NaN."""
    return 1.0 if x > 0 else (-1.0 if x < 0 else (0.0 if x == 0 else x))


@jit(inline="always")
def inverse(model, ws, q, qd, qdd, out):
    """out = M qdd + C qd + B qd + F_c sign(qd) + g (the Kernel's ``inverse``)."""
    rnea(model, ws, q, qd, qdd, out)
    b, fc = model[8], model[9]  # read once: a call taking the model tuple copies it
    for i in range(q.shape[0]):
        v = qd[i]
        out[i] = out[i] + (b[i] * v + fc[i] * sign(v))


@jit(inline="always")
def forward(model, ws, q, qd, u, tau, out):
    """out = M^-1 (u - B qd - F_c sign(qd) - C qd - g) (the Kernel's ``forward``; tau: scratch (n,))."""
    b, fc = model[8], model[9]
    for i in range(q.shape[0]):
        v = qd[i]
        tau[i] = u[i] - (b[i] * v + fc[i] * sign(v))
    aba(model, ws, q, qd, tau, out)


@jit(fastmath=_CONTRACT)
def crba(model, ws, q, M):
    """M (n, n) = the joint-space inertia matrix (rigid bodies and armature) by the composite-rigid-body algorithm.

    Composite inertias ``IC_i = I_i + sum_children X^T IC_c X`` (the ABA's
    inertia transform); ``F = IC_i S_i`` walks up the tree as a force:
    ``M_ji = S_j^T F`` for joint j on the path to the base.
    """
    _crba(model, ws, q, M, model[5], model[6])


@jit(fastmath=_CONTRACT)
def _crba(model, ws, q, M, inertia, armature):
    """:func:`crba` with the bodies' packed inertias (n, 21) and the armature (n,) given (IC: ws[5])."""
    parent, jtype = model[0], model[1]
    R, p, IC, F = ws[0], ws[1], ws[5], ws[4]
    n = parent.shape[0]
    _placement(model, ws, q)
    for i in range(n):
        for r in range(21):
            IC[i, r] = inertia[i, r]
    for i in range(n - 1, -1, -1):
        k = parent[i]
        if k >= 0:
            _inertia_to_parent(R, p, i, IC[i], IC, k)
    for i in range(n):
        for j in range(n):
            M[i, j] = 0.0
    for i in range(n):
        m = IC[i]
        f = F[i]
        if jtype[i] == 0:
            f[0], f[1], f[2], f[3], f[4], f[5] = m[5], m[10], m[14], m[17], m[19], m[20]
        else:
            f[0], f[1], f[2], f[3], f[4], f[5] = m[2], m[7], m[11], m[12], m[13], m[14]
        M[i, i] = (f[5] if jtype[i] == 0 else f[2]) + armature[i]
        j = i
        while parent[j] >= 0:
            k = parent[j]
            g = F[k]  # scratch: F[k] is rebuilt when the loop reaches joint k
            for r in range(6):
                g[r] = 0.0
            _act_force(R, p, j, f[0], f[1], f[2], f[3], f[4], f[5], g)
            value = g[5] if jtype[k] == 0 else g[2]
            M[k, i] = value
            M[i, k] = value
            for r in range(6):
                f[r] = g[r]
            j = k


