"""Compiled (numba) kernels of the fast path: rigid-body dynamics, the built-in laws and references, the loop.

Everything jitted lives in this one file on purpose: numba's on-disk cache
(``cache=True``) is invalidated by a change of the file that defines a
function, not by a change of the functions it calls from other files, so a
loop and the dynamics it inlines must share a file to stay consistent.

Conventions are Pinocchio's (the one source of dynamics truth, which the tests
compare these kernels with on every built-in robot): spatial vectors are
``(linear, angular)``, each body's quantities are expressed in its own joint
frame, ``liMi = jointPlacement * joint_motion(q)`` maps joint ``i``'s frame into
its parent's, and gravity enters as the base acceleration ``a_0 = (-g, 0)``.
A model is the tuple ``(parent, jtype, frame, rot, trans, inertia, armature,
a0, damping, coulomb)`` built by ``torquelab.sim._fast.model_arrays``, in which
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
from numba import njit

__all__ = ["workspace", "task_workspace", "rnea", "aba", "sampled_loop", "batch_loop"]

# law codes, reference codes and anti-windup codes of sampled_loop
LAW_CONSTANT, LAW_PD, LAW_PD_GRAVITY, LAW_PID, LAW_COMPUTED_TORQUE = 0, 1, 2, 3, 4
LAW_ROBUST, LAW_PASSIVITY_ROBUST, LAW_SLOTINE_LI = 5, 6, 7
LAW_TASK_INVERSE_DYNAMICS, LAW_OPERATIONAL_SPACE, LAW_ADAPTIVE = 8, 9, 10
REF_SETPOINT, REF_PIECEWISE, REF_SINUSOID, REF_CIRCLE, REF_SEGMENTS = 0, 1, 2, 3, 4
AW_BACK_CALCULATION, AW_CLAMPING, AW_NONE = 0, 1, 2
# sampled_loop's status codes (as Result.status)
OK, BLOW_UP, LAW_NONFINITE = 0, 1, 2
# the rigid-body kernels may fuse a multiply and an add (FMA: one rounding instead of two); no other
# fast-math licence (no-NaN or no-inf assumptions would void the loop's finiteness checks)
_DYNAMICS = {"cache": True, "nogil": True, "fastmath": {"contract"}}


@njit(cache=True, nogil=True)
def workspace(n):
    """Scratch arrays for :func:`rnea` and :func:`aba` on a model of ``n`` joints.

    ``(R, p, V, A, F, IA, Cb, U, D, uu)``: the joint poses, velocities,
    accelerations, forces (RNEA) or bias forces (ABA), packed articulated
    inertias (n, 21), bias accelerations, ``U = IA S``, ``D`` and ``u``.
    """
    return (np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6)),
            np.empty((n, 21)), np.empty((n, 6)), np.empty((n, 6)), np.empty(n), np.empty(n))


@njit(cache=True, nogil=True)
def task_workspace(n):
    """Scratch of the task-space laws (``_task_law``) for n joints: ``(oR, op, pose, J, jdq, M)``.

    The joints' world rotations (n, 3, 3) and positions (n, 3), the frame's
    pose (4, 4), its Jacobian (6, n) and Jdot qd (6,), and the mass matrix (n, n).
    """
    return (np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((4, 4)), np.empty((6, n)), np.empty(6), np.empty((n, n)))


@njit(**_DYNAMICS, inline="always")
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


@njit(**_DYNAMICS)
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


@njit(**_DYNAMICS)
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


@njit(**_DYNAMICS)
def _sym_mul(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20,
             v0, v1, v2, v3, v4, v5):
    """m v for a packed symmetric 6 x 6 matrix given as its 21 entries (the map of tools/gen_inertia_transform.py)."""
    return (m0 * v0 + m1 * v1 + m2 * v2 + m3 * v3 + m4 * v4 + m5 * v5,
            m1 * v0 + m6 * v1 + m7 * v2 + m8 * v3 + m9 * v4 + m10 * v5,
            m2 * v0 + m7 * v1 + m11 * v2 + m12 * v3 + m13 * v4 + m14 * v5,
            m3 * v0 + m8 * v1 + m12 * v2 + m15 * v3 + m16 * v4 + m17 * v5,
            m4 * v0 + m9 * v1 + m13 * v2 + m16 * v3 + m18 * v4 + m19 * v5,
            m5 * v0 + m10 * v1 + m14 * v2 + m17 * v3 + m19 * v4 + m20 * v5)


@njit(**_DYNAMICS)
def _sym_times(I, v0, v1, v2, v3, v4, v5):
    """I v for a packed symmetric 6 x 6 row I (21,)."""
    return _sym_mul(I[0], I[1], I[2], I[3], I[4], I[5], I[6], I[7], I[8], I[9], I[10], I[11], I[12], I[13], I[14],
                    I[15], I[16], I[17], I[18], I[19], I[20], v0, v1, v2, v3, v4, v5)


@njit(**_DYNAMICS)
def _bias_tuple(I, v0, v1, v2, v3, v4, v5):
    """v x* (I v): (w x f, w x n + v x f) with (f, n) = I v (I packed (21,))."""
    h0, h1, h2, h3, h4, h5 = _sym_times(I, v0, v1, v2, v3, v4, v5)
    return (v4 * h2 - v5 * h1, v5 * h0 - v3 * h2, v3 * h1 - v4 * h0,
            v4 * h5 - v5 * h4 + (v1 * h2 - v2 * h1), v5 * h3 - v3 * h5 + (v2 * h0 - v0 * h2),
            v3 * h4 - v4 * h3 + (v0 * h1 - v1 * h0))


@njit(**_DYNAMICS)
def _bias_force(I, v, out):
    """out = v x* (I v)."""
    out[0], out[1], out[2], out[3], out[4], out[5] = _bias_tuple(I, v[0], v[1], v[2], v[3], v[4], v[5])


@njit(**_DYNAMICS)
def _inertia_to_parent(R, p, i, m, out, k):
    """out[k] += X^T Ia X, Ia the packed (21,) m, X = liMi.actInv as a matrix (tools/gen_inertia_transform.py)."""
    _inertia_to_parent_s(R, p, i, m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8], m[9], m[10], m[11], m[12],
                         m[13], m[14], m[15], m[16], m[17], m[18], m[19], m[20], out, k)


@njit(**_DYNAMICS)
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


@njit(**_DYNAMICS)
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


@njit(**_DYNAMICS)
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


@njit(**_DYNAMICS)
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


@njit(**_DYNAMICS)
def _cross6(a0, a1, a2, a3, a4, a5, b0, b1, b2, b3, b4, b5):
    """The motion cross product a x b = (a_w x b_v + a_v x b_w, a_w x b_w) of two spatial motions."""
    return (a4 * b2 - a5 * b1 + (a1 * b5 - a2 * b4),
            a5 * b0 - a3 * b2 + (a2 * b3 - a0 * b5),
            a3 * b1 - a4 * b0 + (a0 * b4 - a1 * b3),
            a4 * b5 - a5 * b4, a5 * b3 - a3 * b5, a3 * b4 - a4 * b3)


@njit(**_DYNAMICS)
def _turn_back(Q, i, m0, m1, m2, m3, m4, m5):
    """A motion in joint i's turned frame, expressed in its URDF/Pinocchio frame: (Q v, Q w)."""
    q00, q01, q02 = Q[i, 0, 0], Q[i, 0, 1], Q[i, 0, 2]
    q10, q11, q12 = Q[i, 1, 0], Q[i, 1, 1], Q[i, 1, 2]
    q20, q21, q22 = Q[i, 2, 0], Q[i, 2, 1], Q[i, 2, 2]
    return (q00 * m0 + q01 * m1 + q02 * m2, q10 * m0 + q11 * m1 + q12 * m2, q20 * m0 + q21 * m1 + q22 * m2,
            q00 * m3 + q01 * m4 + q02 * m5, q10 * m3 + q11 * m4 + q12 * m5, q20 * m3 + q21 * m4 + q22 * m5)


@njit(**_DYNAMICS)
def _coefficients(s, u, w, out, o):
    """out[o:o+10] += s c(u, w), where u' I w = c(u, w) . pi for Pinocchio's dynamic parameters pi.

    pi = (m, h = m c, I_O: xx, xy, yy, xz, yz, zz) and I = [[m E, -[h]x], [[h]x, I_O]] give
    u' I w = m u_v.w_v + h.(w_v x u_w + u_v x w_w) + u_w' I_O w_w.
    """
    ul0, ul1, ul2, ua0, ua1, ua2 = u
    wl0, wl1, wl2, wa0, wa1, wa2 = w
    out[o] += s * (ul0 * wl0 + ul1 * wl1 + ul2 * wl2)
    out[o + 1] += s * (wl1 * ua2 - wl2 * ua1 + (ul1 * wa2 - ul2 * wa1))
    out[o + 2] += s * (wl2 * ua0 - wl0 * ua2 + (ul2 * wa0 - ul0 * wa2))
    out[o + 3] += s * (wl0 * ua1 - wl1 * ua0 + (ul0 * wa1 - ul1 * wa0))
    out[o + 4] += s * (ua0 * wa0)
    out[o + 5] += s * (ua0 * wa1 + ua1 * wa0)
    out[o + 6] += s * (ua1 * wa1)
    out[o + 7] += s * (ua0 * wa2 + ua2 * wa0)
    out[o + 8] += s * (ua1 * wa2 + ua2 * wa1)
    out[o + 9] += s * (ua2 * wa2)


@njit(**_DYNAMICS)
def _inertia_from_parameters(Q, i, th, o, out):
    """out (21,) = body i's packed spatial inertia in its turned frame from its 10 dynamic parameters th[o:o+10].

    h' = Q^T h, I_O' = Q^T I_O Q; packed [[m E, -[h']x], [[h']x, I_O']].
    """
    q00, q01, q02 = Q[i, 0, 0], Q[i, 0, 1], Q[i, 0, 2]
    q10, q11, q12 = Q[i, 1, 0], Q[i, 1, 1], Q[i, 1, 2]
    q20, q21, q22 = Q[i, 2, 0], Q[i, 2, 1], Q[i, 2, 2]
    m, hx, hy, hz = th[o], th[o + 1], th[o + 2], th[o + 3]
    ixx, ixy, iyy, ixz, iyz, izz = th[o + 4], th[o + 5], th[o + 6], th[o + 7], th[o + 8], th[o + 9]
    gx = q00 * hx + q10 * hy + q20 * hz
    gy = q01 * hx + q11 * hy + q21 * hz
    gz = q02 * hx + q12 * hy + q22 * hz
    # T = I_O Q, then I_O' = Q^T T (upper triangle)
    t00 = ixx * q00 + ixy * q10 + ixz * q20
    t01 = ixx * q01 + ixy * q11 + ixz * q21
    t02 = ixx * q02 + ixy * q12 + ixz * q22
    t10 = ixy * q00 + iyy * q10 + iyz * q20
    t11 = ixy * q01 + iyy * q11 + iyz * q21
    t12 = ixy * q02 + iyy * q12 + iyz * q22
    t20 = ixz * q00 + iyz * q10 + izz * q20
    t21 = ixz * q01 + iyz * q11 + izz * q21
    t22 = ixz * q02 + iyz * q12 + izz * q22
    out[0], out[1], out[2], out[3], out[4], out[5] = m, 0.0, 0.0, 0.0, gz, -gy
    out[6], out[7], out[8], out[9], out[10] = m, 0.0, -gz, 0.0, gx
    out[11], out[12], out[13], out[14] = m, gy, -gx, 0.0
    out[15] = q00 * t00 + q10 * t10 + q20 * t20
    out[16] = q00 * t01 + q10 * t11 + q20 * t21
    out[17] = q00 * t02 + q10 * t12 + q20 * t22
    out[18] = q01 * t01 + q11 * t11 + q21 * t21
    out[19] = q01 * t02 + q11 * t12 + q21 * t22
    out[20] = q02 * t02 + q12 * t12 + q22 * t22


@njit(**_DYNAMICS)
def _sign(x):
    """np.sign: 0 at 0, NaN for NaN."""
    return 1.0 if x > 0 else (-1.0 if x < 0 else (0.0 if x == 0 else x))


@njit(**_DYNAMICS)
def passivity_kinematics(model, ws, q, qd, v, a, r):
    """The body motions behind Y(q, qd, v, a) (Kernel.reference_regressor) and Y' r.

    Y theta = R(s, a) - R(d, 0) + R(0, 0) with s = (qd + v) / 2, d = (qd - v) / 2
    and R(x, alpha) theta = rnea(q, x, alpha) (the polarisation in
    Kernel.reference_regressor). Into the workspace: the body velocities x1
    of s (ws[2]) and x2 of d (ws[6]), the combined acceleration
    ``abar = alpha_1 - alpha_2 + alpha_3`` of the three RNEA passes (ws[3];
    it obeys the acceleration recursion with bias ``x1 x S s - x2 x S d``,
    joint rate a and base acceleration a_0), and the velocity rho of the
    joint rates r (ws[7]).
    """
    parent, jtype, a0 = model[0], model[1], model[7]
    R, p, X1, A, X2, RHO = ws[0], ws[1], ws[2], ws[3], ws[6], ws[7]
    n = parent.shape[0]
    _placement(model, ws, q)
    for i in range(n):
        k = parent[i]
        x1, x2, al, rh = X1[i], X2[i], A[i], RHO[i]
        if k < 0:
            for c in range(6):
                x1[c], x2[c], rh[c] = 0.0, 0.0, 0.0
            _act_inv(R, p, i, a0, al)
        else:
            _act_inv(R, p, i, X1[k], x1)
            _act_inv(R, p, i, X2[k], x2)
            _act_inv(R, p, i, A[k], al)
            _act_inv(R, p, i, RHO[k], rh)
        s, d = 0.5 * (qd[i] + v[i]), 0.5 * (qd[i] - v[i])
        if jtype[i] == 0:
            al[0] += x1[1] * s - x2[1] * d
            al[1] += x2[0] * d - x1[0] * s
            al[3] += x1[4] * s - x2[4] * d
            al[4] += x2[3] * d - x1[3] * s
            al[5] += a[i]
            x1[5] += s
            x2[5] += d
            rh[5] += r[i]
        else:
            al[0] += x1[4] * s - x2[4] * d
            al[1] += x2[3] * d - x1[3] * s
            al[2] += a[i]
            x1[2] += s
            x2[2] += d
            rh[2] += r[i]


@njit(**_DYNAMICS)
def passivity_transpose(model, ws, qd, v, a, r, w):
    """w (13 n) = Y(q, qd, v, a)' r, after :func:`passivity_kinematics` at (q, qd, v, a, r).

    r' tau = sum_i rho_i' f_i (rho_i: body i's velocity for joint rates r), and
    rho' (I alpha + x x* I x) = rho' I alpha - (x x rho)' I x: body i's block is
    ``c(rho, abar) - c(x1 x rho, x1) + c(x2 x rho, x2)`` (:func:`_coefficients`,
    in the body's Pinocchio frame); the armature, damping and Coulomb columns
    are a, v and sign(qd), so their entries are ``r a``, ``r v``, ``r sign(qd)``.
    """
    parent, frame = model[0], model[2]
    X1, A, X2, RHO = ws[2], ws[3], ws[6], ws[7]
    n = parent.shape[0]
    for j in range(10 * n):
        w[j] = 0.0
    for i in range(n):
        x1, x2, al, rh = X1[i], X2[i], A[i], RHO[i]
        r0, r1, r2, r3, r4, r5 = rh[0], rh[1], rh[2], rh[3], rh[4], rh[5]
        y1 = _cross6(x1[0], x1[1], x1[2], x1[3], x1[4], x1[5], r0, r1, r2, r3, r4, r5)
        y2 = _cross6(x2[0], x2[1], x2[2], x2[3], x2[4], x2[5], r0, r1, r2, r3, r4, r5)
        o = 10 * i
        rho_o = _turn_back(frame, i, r0, r1, r2, r3, r4, r5)
        _coefficients(1.0, rho_o, _turn_back(frame, i, al[0], al[1], al[2], al[3], al[4], al[5]), w, o)
        _coefficients(-1.0, _turn_back(frame, i, y1[0], y1[1], y1[2], y1[3], y1[4], y1[5]),
                      _turn_back(frame, i, x1[0], x1[1], x1[2], x1[3], x1[4], x1[5]), w, o)
        _coefficients(1.0, _turn_back(frame, i, y2[0], y2[1], y2[2], y2[3], y2[4], y2[5]),
                      _turn_back(frame, i, x2[0], x2[1], x2[2], x2[3], x2[4], x2[5]), w, o)
    for j in range(n):
        w[10 * n + j] = r[j] * a[j]
        w[11 * n + j] = r[j] * v[j]
        w[12 * n + j] = r[j] * _sign(qd[j])


@njit(**_DYNAMICS)
def passivity_torque(model, ws, theta, qd, v, a, out):
    """out = Y(q, qd, v, a) theta (theta: 13 n), after :func:`passivity_kinematics` at (q, qd, v, a, .).

    The three RNEA passes share one backward pass (it is linear in the body
    forces): ``f_i = I_i abar_i + x1 x* I_i x1 - x2 x* I_i x2`` with I_i built
    from theta's 10 entries of body i; then armature, damping and Coulomb
    friction from theta's last 3 n entries.
    """
    parent, jtype, frame = model[0], model[1], model[2]
    R, p, X1, A, F, IA, X2 = ws[0], ws[1], ws[2], ws[3], ws[4], ws[5], ws[6]
    n = parent.shape[0]
    for i in range(n):
        I, f = IA[i], F[i]
        _inertia_from_parameters(frame, i, theta, 10 * i, I)
        _bias_force(I, X1[i], f)
        x2, al = X2[i], A[i]
        b0, b1, b2, b3, b4, b5 = _bias_tuple(I, x2[0], x2[1], x2[2], x2[3], x2[4], x2[5])
        h0, h1, h2, h3, h4, h5 = _sym_times(I, al[0], al[1], al[2], al[3], al[4], al[5])
        f[0] += h0 - b0
        f[1] += h1 - b1
        f[2] += h2 - b2
        f[3] += h3 - b3
        f[4] += h4 - b4
        f[5] += h5 - b5
    for i in range(n - 1, -1, -1):
        f = F[i]
        out[i] = (f[5] if jtype[i] == 0 else f[2]) + (theta[10 * n + i] * a[i] + theta[11 * n + i] * v[i]
                                                       + theta[12 * n + i] * _sign(qd[i]))
        k = parent[i]
        if k >= 0:
            _act_force(R, p, i, f[0], f[1], f[2], f[3], f[4], f[5], F[k])


@njit(cache=True, nogil=True, inline="always")
def inverse(model, ws, q, qd, qdd, out):
    """out = M qdd + C qd + B qd + F_c sign(qd) + g (the Kernel's ``inverse``)."""
    rnea(model, ws, q, qd, qdd, out)
    b, fc = model[8], model[9]  # read once: a call taking the model tuple copies it
    for i in range(q.shape[0]):
        v = qd[i]
        out[i] = out[i] + (b[i] * v + fc[i] * _sign(v))


@njit(cache=True, nogil=True, inline="always")
def forward(model, ws, q, qd, u, tau, out):
    """out = M^-1 (u - B qd - F_c sign(qd) - C qd - g) (the Kernel's ``forward``; tau: scratch (n,))."""
    b, fc = model[8], model[9]
    for i in range(q.shape[0]):
        v = qd[i]
        tau[i] = u[i] - (b[i] * v + fc[i] * _sign(v))
    aba(model, ws, q, qd, tau, out)


@njit(**_DYNAMICS)
def crba(model, ws, q, M):
    """M (n, n) = the joint-space inertia matrix (rigid bodies and armature) by the composite-rigid-body algorithm.

    Composite inertias ``IC_i = I_i + sum_children X^T IC_c X`` (the ABA's
    inertia transform); ``F = IC_i S_i`` walks up the tree as a force:
    ``M_ji = S_j^T F`` for joint j on the path to the base.
    """
    _crba(model, ws, q, M, model[5], model[6])


@njit(**_DYNAMICS)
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


@njit(**_DYNAMICS)
def frame_kinematics(model, ws, q, qd, joint, Rf, pf, oR, op, pose, J, jdq):
    """Pose, world-aligned geometric Jacobian and classical Jdot qd of a frame on ``joint`` (Kernel.kinematics).

    ``Rf`` (3, 3), ``pf`` (3,): the frame's placement in the joint's turned
    frame; oR (n, 3, 3), op (n, 3): scratch for the joints' world poses.
    Out: ``pose`` (4, 4), ``J`` (6, n) (``"local_world_aligned"``: the frame
    origin's velocity and the angular velocity in world axes), ``jdq`` (6,):
    the classical acceleration at qdd = 0, ``R_f (a_v + w x v, a_w)`` from
    the body motion at qdd = 0 without gravity.
    """
    parent, jtype = model[0], model[1]
    R, p, V, A = ws[0], ws[1], ws[2], ws[3]
    n = parent.shape[0]
    _placement(model, ws, q)
    for i in range(n):
        k = parent[i]
        v, a = V[i], A[i]
        if k < 0:
            for r in range(6):
                v[r], a[r] = 0.0, 0.0
            for r in range(3):
                op[i, r] = p[i, r]
                for c in range(3):
                    oR[i, r, c] = R[i, r, c]
        else:
            _act_inv(R, p, i, V[k], v)
            _act_inv(R, p, i, A[k], a)
            for r in range(3):
                op[i, r] = op[k, r] + oR[k, r, 0] * p[i, 0] + oR[k, r, 1] * p[i, 1] + oR[k, r, 2] * p[i, 2]
                for c in range(3):
                    oR[i, r, c] = oR[k, r, 0] * R[i, 0, c] + oR[k, r, 1] * R[i, 1, c] + oR[k, r, 2] * R[i, 2, c]
        w = qd[i]
        if jtype[i] == 0:
            a[0] += v[1] * w
            a[1] -= v[0] * w
            a[3] += v[4] * w
            a[4] -= v[3] * w
            v[5] += w
        else:
            a[0] += v[4] * w
            a[1] -= v[3] * w
            v[2] += w
    # the frame: oMf = oMj (Rf, pf); its motion (Rf, pf)^-1 (v_j, a_j) in its own axes
    for r in range(3):
        pose[r, 3] = op[joint, r] + oR[joint, r, 0] * pf[0] + oR[joint, r, 1] * pf[1] + oR[joint, r, 2] * pf[2]
        for c in range(3):
            pose[r, c] = oR[joint, r, 0] * Rf[0, c] + oR[joint, r, 1] * Rf[1, c] + oR[joint, r, 2] * Rf[2, c]
        pose[3, r] = 0.0
    pose[3, 3] = 1.0
    vj, aj = V[joint], A[joint]
    wv = vj[3], vj[4], vj[5]
    lv0 = vj[0] - (pf[1] * wv[2] - pf[2] * wv[1])
    lv1 = vj[1] - (pf[2] * wv[0] - pf[0] * wv[2])
    lv2 = vj[2] - (pf[0] * wv[1] - pf[1] * wv[0])
    la0 = aj[0] - (pf[1] * aj[5] - pf[2] * aj[4])
    la1 = aj[1] - (pf[2] * aj[3] - pf[0] * aj[5])
    la2 = aj[2] - (pf[0] * aj[4] - pf[1] * aj[3])
    # in the joint's axes: classical linear acceleration a_v + w x v, angular a_w; then to world axes
    c0 = la0 + (wv[1] * lv2 - wv[2] * lv1)
    c1 = la1 + (wv[2] * lv0 - wv[0] * lv2)
    c2 = la2 + (wv[0] * lv1 - wv[1] * lv0)
    for r in range(3):
        jdq[r] = oR[joint, r, 0] * c0 + oR[joint, r, 1] * c1 + oR[joint, r, 2] * c2
        jdq[3 + r] = oR[joint, r, 0] * aj[3] + oR[joint, r, 1] * aj[4] + oR[joint, r, 2] * aj[5]
    for r in range(6):
        for c in range(n):
            J[r, c] = 0.0
    k = joint
    while k >= 0:  # the joints that move the frame: its joint and the joint's ancestors
        ax, ay, az = oR[k, 0, 2], oR[k, 1, 2], oR[k, 2, 2]
        if jtype[k] == 0:
            dx, dy, dz = pose[0, 3] - op[k, 0], pose[1, 3] - op[k, 1], pose[2, 3] - op[k, 2]
            J[0, k], J[1, k], J[2, k] = ay * dz - az * dy, az * dx - ax * dz, ax * dy - ay * dx
            J[3, k], J[4, k], J[5, k] = ax, ay, az
        else:
            J[0, k], J[1, k], J[2, k] = ax, ay, az
        k = parent[k]


@njit(cache=True, nogil=True)
def _smallest_singular_value(J, rows, G):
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


@njit(cache=True, nogil=True)
def task_log(model, q_log, K, joint, Rf, pf, rows, poses, sigma):
    """The logged tool of a task run (sim._task.TaskRun.log): poses (K, 4, 4) and sigma_min (K,) of q_log[:K].

    sigma_min is the smallest singular value of the task rows of the world-aligned
    Jacobian (0 when the arm has fewer joints than rows); NaN rows for non-finite samples.
    """
    n = q_log.shape[1]
    ws = workspace(n)
    oR, op, _, J, jdq, _ = task_workspace(n)
    G = np.empty((n, 6))
    zero = np.zeros(n)
    for k in range(K):
        q = q_log[k]
        finite = True
        for j in range(n):
            finite = finite and math.isfinite(q[j])
        if not finite:
            for r in range(4):
                for c in range(4):
                    poses[k, r, c] = np.nan
            sigma[k] = np.nan
            continue
        frame_kinematics(model, ws, q, zero, joint, Rf, pf, oR, op, poses[k], J, jdq)
        sigma[k] = _smallest_singular_value(J, rows, G) if n >= rows else 0.0


_SERIES = 0.05  # rad: control/_task.py's switch to the Taylor series of the SO(3) Jacobian coefficients


@njit(cache=True, nogil=True)
def _so3_coefficients(theta):
    """control._task._coefficients: a = (1 - cos)/th^2, b = (th - sin)/th^3, a'(th)/th, b'(th)/th."""
    if theta < _SERIES:
        t2 = theta * theta
        return (0.5 - t2 / 24.0 + t2 * t2 / 720.0, 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0,
                -1.0 / 12.0 + t2 / 180.0 - t2 * t2 / 6720.0, -1.0 / 60.0 + t2 / 1260.0 - t2 * t2 / 60480.0)
    s, c = math.sin(theta), math.cos(theta)
    t2 = theta * theta
    return ((1.0 - c) / t2, (theta - s) / (t2 * theta), s / (t2 * theta) - 2.0 * (1.0 - c) / (t2 * t2),
            (1.0 - c) / (t2 * t2) - 3.0 * (theta - s) / (t2 * t2 * theta))


@njit(cache=True, nogil=True)
def _skew_into(x, y, z, S):
    S[0, 0], S[0, 1], S[0, 2] = 0.0, -z, y
    S[1, 0], S[1, 1], S[1, 2] = z, 0.0, -x
    S[2, 0], S[2, 1], S[2, 2] = -y, x, 0.0


@njit(cache=True, nogil=True)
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


@njit(cache=True, nogil=True)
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


@njit(cache=True, nogil=True)
def _task_reference(kind, t, times, task, out):
    """A task reference at t into out (3, >= 16): row 0 the pose (4 x 4, row-major), rows 1 and 2 the twist and
    its rate (6), as trajectory.Circle and the Line / PoseWaypoints segments evaluate them.

    task rows: circle ``center (3), radius, u (3), v (3), rate, start angle, R (9)``; segment k
    ``p0 (3), dp (3), R0 (9), phi (3), w (3), t0, T, cubic``.
    """
    for r in range(3):
        for c in range(out.shape[1]):
            out[r, c] = 0.0
    out[0, 15] = 1.0
    if kind == REF_CIRCLE:
        row = task[0]
        r = row[3]
        a = row[11] + row[10] * t
        ca, sa = math.cos(a), math.sin(a)
        w = row[10]
        for i in range(3):
            u, v = row[4 + i], row[7 + i]
            out[1, i] = r * w * (-sa * u + ca * v)
            out[2, i] = -r * w * w * (ca * u + sa * v)
            out[0, 4 * i + 3] = row[i] + r * (ca * u + sa * v)
            for c in range(3):
                out[0, 4 * i + c] = row[12 + 3 * i + c]
        return
    K = task.shape[0]
    k = np.searchsorted(times, t, side="right") - 1
    k = 0 if k < 0 else (K - 1 if k > K - 1 else k)
    row = task[k]
    T = row[22]
    tau = (t - row[21]) / T
    if tau <= 0.0:
        s, ds, dds = 0.0, 0.0, 0.0
    elif tau >= 1.0:
        s, ds, dds = 1.0, 0.0, 0.0
    elif row[23] == 0.0:
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
        ds = 30.0 * tau * tau * (1.0 - tau) ** 2 / T
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (T * T)
    else:
        s = tau * tau * (3.0 - 2.0 * tau)
        ds = 6.0 * tau * (1.0 - tau) / T
        dds = 6.0 * (1.0 - 2.0 * tau) / (T * T)
    E = np.empty((3, 3))
    exp3(s * row[15], s * row[16], s * row[17], E)
    for i in range(3):
        out[0, 4 * i + 3] = row[i] + s * row[3 + i]
        for c in range(3):
            out[0, 4 * i + c] = row[6 + 3 * i] * E[0, c] + row[7 + 3 * i] * E[1, c] + row[8 + 3 * i] * E[2, c]
        out[1, i], out[1, 3 + i] = ds * row[3 + i], ds * row[18 + i]
        out[2, i], out[2, 3 + i] = dds * row[3 + i], dds * row[18 + i]


_CONDITION = 1e-6  # _filtered_pinv's Cholesky branch needs lambda_min(J J') > this times trace(J J')


@njit(cache=True, nogil=True)
def _cholesky(A, shift, L):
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


@njit(cache=True, nogil=True)
def _filtered_pinv(J, damping):
    """control._task._filtered_pinv: V diag(s / max(s^2, damping^2)) U' (0 for a zero singular value).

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
    if trace > 0.0 and _cholesky(A, shift, L) and _cholesky(A, 0.0, L):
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


@njit(cache=True, nogil=True)
def _mv(A, x):
    """A @ x for a 2-D array of any layout (numba's @ wants contiguous operands)."""
    out = np.empty(A.shape[0])
    for r in range(A.shape[0]):
        acc = 0.0
        for c in range(A.shape[1]):
            acc += A[r, c] * x[c]
        out[r] = acc
    return out


@njit(cache=True, nogil=True)
def _task_law(code, q, v, ref, extra, lmodel, lws, tws, u):
    """TaskSpaceInverseDynamics / OperationalSpace, geometric Jacobian, into u: control/_task.py's operations.

    extra: ``joint, d, damping, has posture, Rf (9), pf (3), K0 (6 x 6), K1 (6 x 6), posture (n),
    k_posture (n), kd_posture (n)``; tws: (oR (n, 3, 3), op (n, 3), pose (4, 4), J (6, n), jdq (6,), M (n, n)).
    """
    n = q.shape[0]
    oR, op, pose, J6, jdq, M = tws
    joint, d, damping = int(extra[0]), int(extra[1]), extra[2]
    Rf = extra[4:13].copy().reshape((3, 3))
    pf = extra[13:16]
    frame_kinematics(lmodel, lws, q, v, joint, Rf, pf, oR, op, pose, J6, jdq)
    tw = _mv(J6, v)  # [v; omega] of the tool, world axes
    e = np.empty(6)
    ed = np.empty(6)
    for i in range(3):
        e[i] = pose[i, 3] - ref[0, 4 * i + 3]
        ed[i] = tw[i] - ref[1, i]
    a = np.empty(d)
    if d == 3:
        for i in range(3):
            acc = 0.0
            for c in range(3):
                acc += extra[16 + 6 * i + c] * e[c] + extra[52 + 6 * i + c] * ed[c]
            a[i] = ref[2, i] - acc - jdq[i]
    else:
        Re = np.empty((3, 3))
        for r in range(3):
            for c in range(3):
                Re[r, c] = pose[r, 0] * ref[0, 4 * c] + pose[r, 1] * ref[0, 4 * c + 1] + pose[r, 2] * ref[0, 4 * c + 2]
        phi = np.empty(3)
        log3(Re, phi)
        wd = np.empty(3)
        we = np.empty(3)
        for r in range(3):
            wd[r] = Re[r, 0] * ref[1, 3] + Re[r, 1] * ref[1, 4] + Re[r, 2] * ref[1, 5]
            we[r] = tw[3 + r] - wd[r]
        theta = math.sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2])
        ca, cb, cda, cdb = _so3_coefficients(theta)
        S, S2, Jl = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
        _skew_into(phi[0], phi[1], phi[2], S)
        for r in range(3):
            for c in range(3):
                S2[r, c] = S[r, 0] * S[0, c] + S[r, 1] * S[1, c] + S[r, 2] * S[2, c]
        for r in range(3):
            for c in range(3):
                Jl[r, c] = (1.0 if r == c else 0.0) + ca * S[r, c] + cb * S2[r, c]
        edo = np.linalg.solve(Jl, we)
        for i in range(3):
            e[3 + i], ed[3 + i] = phi[i], edo[i]
        edd = np.empty(6)
        for i in range(6):
            acc = 0.0
            for c in range(6):
                acc += extra[16 + 6 * i + c] * e[c] + extra[52 + 6 * i + c] * ed[c]
            edd[i] = -acc
        rate = phi[0] * edo[0] + phi[1] * edo[1] + phi[2] * edo[2]
        Sd, Jld = np.empty((3, 3)), np.empty((3, 3))
        _skew_into(edo[0], edo[1], edo[2], Sd)
        for r in range(3):
            for c in range(3):
                SdS = Sd[r, 0] * S[0, c] + Sd[r, 1] * S[1, c] + Sd[r, 2] * S[2, c]
                SSd = S[r, 0] * Sd[0, c] + S[r, 1] * Sd[1, c] + S[r, 2] * Sd[2, c]
                Jld[r, c] = (cda * rate) * S[r, c] + ca * Sd[r, c] + (cdb * rate) * S2[r, c] + cb * (SdS + SSd)
        cx = we[1] * wd[2] - we[2] * wd[1], we[2] * wd[0] - we[0] * wd[2], we[0] * wd[1] - we[1] * wd[0]
        for i in range(3):
            a[i] = ref[2, i] + edd[i] - jdq[i]
            a[3 + i] = (Jl[i, 0] * edd[3] + Jl[i, 1] * edd[4] + Jl[i, 2] * edd[5]
                        + (Jld[i, 0] * edo[0] + Jld[i, 1] * edo[1] + Jld[i, 2] * edo[2]) + cx[i]
                        + (Re[i, 0] * ref[2, 3] + Re[i, 1] * ref[2, 4] + Re[i, 2] * ref[2, 5])) - jdq[3 + i]
    J = np.ascontiguousarray(J6[:d])
    a0 = np.empty(n)
    o = 88
    for j in range(n):
        a0[j] = -extra[o + 2 * n + j] * v[j]
        if extra[3] != 0.0:
            a0[j] = a0[j] + extra[o + n + j] * (extra[o + j] - q[j])
    if code == LAW_TASK_INVERSE_DYNAMICS:
        Jp = _filtered_pinv(J, damping)
    else:
        crba(lmodel, lws, q, M)
        L = np.empty((n, n))
        if not _cholesky(M, 0.0, L):  # M is positive definite for every physical model
            for j in range(n):
                u[j] = np.nan
            return
        Jw = np.empty((d, n))  # J L^-T: row r solves L x = J[r]'
        for r in range(d):
            for c in range(n):
                acc = J[r, c]
                for k in range(c):
                    acc -= L[c, k] * Jw[r, k]
                Jw[r, c] = acc / L[c, c]
        Jp = _filtered_pinv(Jw, damping)  # then L^-T (J L^-T)#: L' x = each column
        for c in range(d):
            for r in range(n - 1, -1, -1):
                acc = Jp[r, c]
                for k in range(r + 1, n):
                    acc -= L[k, r] * Jp[k, c]
                Jp[r, c] = acc / L[r, r]
    Ja0 = _mv(J, a0)
    Jpa, Jpj = _mv(Jp, a), _mv(Jp, Ja0)
    aq = np.empty(n)
    for j in range(n):
        aq[j] = Jpa[j] + a0[j] - Jpj[j]
    inverse(lmodel, lws, q, v, aq, u)


@njit(cache=True, nogil=True)
def _reference(kind, t, ref_q, breaks, stacked, hold, sine, task, out):
    """The reference at t into out (3, >= n): rows q, qd, qdd (as the trajectory classes evaluate it).

    A task reference (REF_CIRCLE, REF_SEGMENTS: ``breaks`` the segment times) fills the rows of
    :func:`_task_reference`.
    """
    if kind >= REF_CIRCLE:
        _task_reference(kind, t, breaks, task, out)
        return
    n = hold.shape[1]
    if kind == REF_SETPOINT:
        for j in range(n):
            out[0, j], out[1, j], out[2, j] = ref_q[j], 0.0, 0.0
    elif kind == REF_PIECEWISE:
        K = breaks.shape[0] - 1
        if t < breaks[0] or t > breaks[K]:
            row = 0 if t < breaks[0] else 1
            for j in range(n):
                out[0, j], out[1, j], out[2, j] = hold[row, j], 0.0, 0.0
            return
        k = np.searchsorted(breaks, t, side="right") - 1
        if k >= K:
            k = K - 1
        tau = t - breaks[k]
        d1 = stacked.shape[2]
        seg = stacked[k]
        for r in range(3):
            for j in range(n):
                acc = 0.0
                for i in range(d1):
                    acc += seg[r * n + j, i] * tau ** float(i)
                out[r, j] = acc
    else:  # sinusoid: gain * sin(omega t + phase) + bias, rows q, qd, qdd
        for r in range(3):
            for j in range(n):
                out[r, j] = sine[0, r, j] * math.sin(sine[1, r, j] * t + sine[2, r, j]) + sine[3, r, j]


@njit(cache=True, nogil=True)
def _matvec(M, o, rows, cols, x, out):
    """out = M[o : o + rows cols] (a row-major rows x cols matrix) @ x."""
    for j in range(rows):
        acc = 0.0
        b = o + j * cols
        for c in range(cols):
            acc += M[b + c] * x[c]
        out[j] = acc


@njit(cache=True, nogil=True)
def _gamma_apply(extra, o, m, w, out):
    """out = Gamma^-1 w from extra[o:]: a flag, then Gamma^-1's diagonal (m,) (flag 1) or the whole matrix (m x m).

    A diagonal Gamma (a scalar or vector gain, the usual case) costs m products
    instead of m^2 (91^2 on the panda: ~4 us a step); the off-diagonal zeros
    add nothing but signed zeros.
    """
    if extra[o] == 1.0:
        for j in range(m):
            out[j] = extra[o + 1 + j] * w[j]
    else:
        _matvec(extra, o + 1, m, m, w, out)


@njit(cache=True, nogil=True)
def _switch_scale(w, rho, epsilon):
    """The factor of w in control.robust._switch: -rho / |w| outside the boundary layer, -rho / epsilon inside."""
    acc = 0.0
    for j in range(w.shape[0]):
        acc += w[j] * w[j]
    norm = math.sqrt(acc)
    if norm > epsilon:
        return -rho / norm
    if epsilon > 0:
        return -rho / epsilon
    return 0.0


@njit(cache=True, nogil=True)
def _passivity_errors(n, q, v, ref, lam, e, ed, vr, vdot, r, tmp):
    """e, edot, v_ref = qd_des - Lambda e, vdot = qdd_des - Lambda edot, r = edot + Lambda e (Lambda: extra[:n n])."""
    for j in range(n):
        e[j], ed[j] = q[j] - ref[0, j], v[j] - ref[1, j]
    _matvec(lam, 0, n, n, e, tmp)
    for j in range(n):
        vr[j] = ref[1, j] - tmp[j]
        r[j] = ed[j] + tmp[j]
    _matvec(lam, 0, n, n, ed, tmp)
    for j in range(n):
        vdot[j] = ref[2, j] - tmp[j]


@njit(cache=True, nogil=True)
def _lu_solve(A, b, x):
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


@njit(cache=True, nogil=True)
def _adaptive_law(q, v, z, ref, extra, lmodel, lws, u, zdot, scratch, wbuf, M):
    """AdaptiveInverseDynamics into u, zdot (control/adaptive.py's operations).

    extra: ``kp, kd (n n), B'P (n x 2 n), tau, Gamma^-1`` (see :func:`_gamma_apply`); z = [theta_hat (13 n); w (n)].
    u = Y(q, qd, qd, a) theta_hat; s = M_hat^-1 B'P x with M_hat = M(q; theta_hat) (CRBA on the estimate);
    theta_hat' = -Gamma^-1 Y(q, qd, qd, qdd_f)' s, w' = qdd_f = (qd - w) / tau.
    """
    n = q.shape[0]
    nn, m = n * n, 13 * n
    e, ed, a, tmp, tmp2, bpx, sol = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4], scratch[5], scratch[6]
    for j in range(n):
        e[j], ed[j] = q[j] - ref[0, j], v[j] - ref[1, j]
    _matvec(extra, 0, n, n, e, tmp)
    _matvec(extra, nn, n, n, ed, tmp2)
    for j in range(n):
        a[j] = ref[2, j] - tmp[j] - tmp2[j]
    passivity_kinematics(lmodel, lws, q, v, v, a, a)
    passivity_torque(lmodel, lws, z, v, v, a, u)
    tau = extra[4 * nn]
    qddf = scratch[7]
    for j in range(n):
        qddf[j] = (v[j] - z[m + j]) / tau
    # M_hat: the composite-rigid-body algorithm on the estimate's inertias and armature
    frame = lmodel[2]
    est = np.empty((n, 21))
    for i in range(n):
        _inertia_from_parameters(frame, i, z, 10 * i, est[i])
    _crba(lmodel, lws, q, M, est, z[10 * n: 11 * n])
    for j in range(n):  # B'P [e; edot]
        acc = 0.0
        b = 2 * nn + 2 * n * j
        for c in range(n):
            acc += extra[b + c] * e[c] + extra[b + n + c] * ed[c]
        bpx[j] = acc
    if not _lu_solve(M, bpx, sol):
        for j in range(n):
            sol[j] = np.nan  # M_hat singular: the run stops, naming the states
    w = wbuf[0]
    passivity_kinematics(lmodel, lws, q, v, v, qddf, sol)
    passivity_transpose(lmodel, lws, v, v, qddf, sol, w)
    _gamma_apply(extra, 4 * nn + 1, m, w, zdot)
    for j in range(m):
        zdot[j] = -zdot[j]
    for j in range(n):
        zdot[m + j] = qddf[j]


@njit(cache=True, nogil=True)
def _law(code, t, q, v, z, ref, gains, extra, aw, limited, lmodel, lws, u, zdot, scratch, wbuf, tws):
    """The built-in law's (u, z_dot) into u (n,) and zdot (n_z,), in the operation order of its Python code.

    gains rows: kp, kd, ki, u_max, back-calculation gain 1 / (Ki T_t), u0, 1 / drive gain.
    extra (flat, row-major matrices): RobustInverseDynamics ``kp, kd (n n), B'P (n x 2 n), rho, epsilon``;
    PassivityBasedRobust ``Lambda, K (n n), theta_0 (13 n), rho, epsilon``; SlotineLi ``Lambda, K (n n),
    Gamma^-1`` (:func:`_gamma_apply`); the task-space laws that of :func:`_task_law`. scratch: (8, n), wbuf: (2, 13 n),
    tws: the task laws' workspace.
    """
    if code == LAW_ADAPTIVE:
        _adaptive_law(q, v, z, ref, extra, lmodel, lws, u, zdot, scratch, wbuf, tws[5])
        return
    if code >= LAW_TASK_INVERSE_DYNAMICS:
        _task_law(code, q, v, ref, extra, lmodel, lws, tws, u)
        return
    n = q.shape[0]
    kp, kd, ki, u_max, back, u0 = gains[0], gains[1], gains[2], gains[3], gains[4], gains[5]
    if code == LAW_CONSTANT:
        for j in range(n):
            u[j] = u0[j]
    elif code == LAW_PD or code == LAW_PD_GRAVITY:
        for j in range(n):
            u[j] = -kp[j] * (q[j] - ref[0, j]) - kd[j] * (v[j] - ref[1, j])
        if code == LAW_PD_GRAVITY:
            for j in range(n):
                scratch[0, j] = 0.0
            rnea(lmodel, lws, q, scratch[0], scratch[0], scratch[1])
            for j in range(n):
                u[j] = u[j] + scratch[1, j]
    elif code == LAW_COMPUTED_TORQUE:
        for j in range(n):
            scratch[0, j] = ref[2, j] - kp[j] * (q[j] - ref[0, j]) - kd[j] * (v[j] - ref[1, j])
        inverse(lmodel, lws, q, v, scratch[0], u)
    elif code == LAW_ROBUST:
        nn = n * n
        e, ed, w, tmp = scratch[2], scratch[3], scratch[4], scratch[5]
        for j in range(n):
            e[j], ed[j] = q[j] - ref[0, j], v[j] - ref[1, j]
        for j in range(n):  # w = B'P [e; edot]
            acc = 0.0
            b = 2 * nn + 2 * n * j
            for c in range(n):
                acc += extra[b + c] * e[c] + extra[b + n + c] * ed[c]
            w[j] = acc
        scale = _switch_scale(w, extra[4 * nn], extra[4 * nn + 1])
        acc_v = scratch[6]
        _matvec(extra, 0, n, n, e, tmp)
        _matvec(extra, nn, n, n, ed, acc_v)
        for j in range(n):
            scratch[0, j] = ref[2, j] - tmp[j] - acc_v[j] + scale * w[j]
        inverse(lmodel, lws, q, v, scratch[0], u)
    elif code == LAW_PASSIVITY_ROBUST or code == LAW_SLOTINE_LI:
        nn = n * n
        e, ed, vr, vdot, r, tmp = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4], scratch[5]
        _passivity_errors(n, q, v, ref, extra, e, ed, vr, vdot, r, tmp)
        w, theta = wbuf[0], wbuf[1]
        passivity_kinematics(lmodel, lws, q, v, vr, vdot, r)
        passivity_transpose(lmodel, lws, v, vr, vdot, r, w)
        m = 13 * n
        if code == LAW_PASSIVITY_ROBUST:
            scale = _switch_scale(w, extra[2 * nn + m], extra[2 * nn + m + 1])
            for j in range(m):
                theta[j] = extra[2 * nn + j] + scale * w[j]
            passivity_torque(lmodel, lws, theta, v, vr, vdot, u)
        else:
            passivity_torque(lmodel, lws, z, v, vr, vdot, u)
            _gamma_apply(extra, 2 * nn, m, w, zdot)
            for j in range(m):
                zdot[j] = -zdot[j]
        _matvec(extra, nn, n, n, r, tmp)
        for j in range(n):
            u[j] = u[j] - tmp[j]
    else:  # PID
        for j in range(n):
            e = q[j] - ref[0, j]
            raw = -kp[j] * e - ki[j] * z[j] - kd[j] * (v[j] - ref[1, j])
            if not limited:
                u[j], zdot[j] = raw, e
                continue
            lo, hi = -u_max[j], u_max[j]
            clipped = lo if raw < lo else (hi if raw > hi else raw)
            u[j] = clipped
            if aw == AW_BACK_CALCULATION:
                zdot[j] = e + back[j] * (raw - clipped)
            elif aw == AW_CLAMPING:
                zdot[j] = 0.0 if (clipped != raw and raw * e < 0.0) else e
            else:
                zdot[j] = e


@njit(cache=True, nogil=True)
def sampled_loop(plant, law_model, code, gains, extra, aw, pid_limited, drive, volt_gain,
                 ref_kind, ref_q, breaks, stacked, hold, sine, task_ref, dist, dscale, noise_q, noise_qd, enc,
                 lo, hi, limited, K, T, substeps, max_speed, q0, qd0, z0,
                 t_log, q_log, qd_log, u_log, uc_log, z_log, rq_log, rqd_log, rqdd_log,
                 q_out, v_out, z_out, law_u, law_z, k_start, k_end, stop_first):
    """The sampled-data run of torquelab.sim's general loop, for a built-in law and reference.

    Samples ``k_start .. k_end - 1`` of a run of ``K`` (t = k T) from the state
    (q0, qd0, z0) at sample ``k_start``: a run in pieces is the run in one
    (the state is all it carries). With ``stop_first`` the law's output at
    ``k_start`` is replaced by NaN, as a stopped run's monitor answers
    (experiment._wrappers.Monitor). Fills the logs and returns
    ``(status, last, steps)``: status OK, BLOW_UP or LAW_NONFINITE, ``last``
    the last logged sample, ``steps`` the plant steps taken. The final state
    is left in q_out, v_out, z_out; at LAW_NONFINITE the law's output (before
    the drive's voltage map to torque) in law_u, law_z.

    An experiment's wrappers (experiment._wrappers) are compiled too: the law
    sees ``q + noise_q[k]``, ``qd + noise_qd[k]`` (rounded to multiples of
    ``enc[0]``, ``enc[1]`` when those are > 0; no rows: exact measurements), and
    its output gets ``dscale * d(t)`` added, d the sum of the terms ``dist``
    (m, 4, n): rows kind (0 constant, 1 step, 2 sinusoid), torque or
    amplitude, start or frequency, end (inf: none) or phase.
    """
    n = q0.shape[0]
    n_z = z0.shape[0]
    pws, lws = workspace(n), workspace(n)
    q, v, z = q0.copy(), qd0.copy(), z0.copy()
    ref = np.empty((3, max(n, 16)))  # a joint reference's q, qd, qdd, or a task reference's pose, twist, rate
    tws = task_workspace(n)
    u_cmd, u, zdot = np.empty(n), np.empty(n), np.empty(n_z)
    scratch = np.empty((8, n))
    wbuf = np.empty((2, 13 * n))
    a1, a2, a3, a4 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    q2, v2, q3, v3, q4, v4, tau = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n), \
        np.empty(n), np.empty(n)
    h = T / substeps
    h2, h6 = 0.5 * h, h / 6.0
    speed2 = max_speed * max_speed
    inv_drive = gains[6]
    status, last, steps = OK, k_end - 1, 0
    qm, vm, dist_t = np.empty(n), np.empty(n), np.empty(n)
    noisy, last_noise = noise_q.shape[0] > 0, noise_q.shape[0] - 1
    for k in range(k_start, k_end):
        t = k * T
        _reference(ref_kind, t, ref_q, breaks, stacked, hold, sine, task_ref, ref)
        if noisy:  # experiment._wrappers.Measured.measure
            kk = min(max(int(np.rint(t / T)), 0), last_noise)
            for j in range(n):
                qm[j], vm[j] = q[j] + noise_q[kk, j], v[j] + noise_qd[kk, j]
                if enc[0] > 0:
                    qm[j] = enc[0] * np.rint(qm[j] / enc[0])
                    vm[j] = enc[1] * np.rint(vm[j] / enc[1])
            _law(code, t, qm, vm, z, ref, gains, extra, aw, pid_limited, law_model, lws, u_cmd, zdot, scratch, wbuf,
                 tws)
        else:
            _law(code, t, q, v, z, ref, gains, extra, aw, pid_limited, law_model, lws, u_cmd, zdot, scratch, wbuf,
                 tws)
        if stop_first and k == k_start:
            for j in range(n):
                u_cmd[j] = np.nan
        if drive:
            for j in range(n):
                u_cmd[j] = inv_drive[j] * u_cmd[j]
        if dist.shape[0] > 0:  # experiment._wrappers.Disturbance, then Disturbed's u + scale d
            for j in range(n):
                dist_t[j] = 0.0
            for m in range(dist.shape[0]):
                kind = dist[m, 0, 0]
                if kind == 0.0:
                    for j in range(n):
                        dist_t[j] += dist[m, 1, j]
                elif kind == 1.0:
                    if t >= dist[m, 2, 0] and t < dist[m, 3, 0]:
                        for j in range(n):
                            dist_t[j] += dist[m, 1, j]
                else:
                    for j in range(n):
                        dist_t[j] += dist[m, 1, j] * math.sin(2 * math.pi * dist[m, 2, j] * t + dist[m, 3, j])
            for j in range(n):
                u_cmd[j] = u_cmd[j] + dscale[j] * dist_t[j]
        finite = True
        for j in range(n):
            finite = finite and math.isfinite(u_cmd[j])
        for j in range(n_z):
            finite = finite and math.isfinite(zdot[j])
        t_log[k] = t
        for j in range(n):
            q_log[k, j], qd_log[k, j] = q[j], v[j]
        for j in range(rq_log.shape[1]):
            rq_log[k, j] = ref[0, j]
        for j in range(rqd_log.shape[1]):
            rqd_log[k, j], rqdd_log[k, j] = ref[1, j], ref[2, j]
        for j in range(n_z):
            z_log[k, j] = z[j]
        if not finite:
            for j in range(n):
                law_u[j] = u_cmd[j]
            for j in range(n_z):
                law_z[j] = zdot[j]
            for j in range(n):
                u_log[k, j] = uc_log[k, j] = np.nan
            status, last = LAW_NONFINITE, k
            break
        if drive:
            for j in range(n):
                u_cmd[j] = volt_gain[j] * u_cmd[j]
        for j in range(n):
            x = u_cmd[j]
            if limited:
                x = max(x, lo[j])  # minimum(maximum(u_cmd, lo), hi), as the general loop clips
                x = min(x, hi[j])
            u[j] = x
            uc_log[k, j], u_log[k, j] = u_cmd[j], x
        if k == K - 1:
            break
        for _ in range(substeps):  # rk4_hold, operation for operation
            forward(plant, pws, q, v, u, tau, a1)
            for j in range(n):
                q2[j] = q[j] + h2 * v[j]
                v2[j] = v[j] + h2 * a1[j]
            forward(plant, pws, q2, v2, u, tau, a2)
            for j in range(n):
                q3[j] = q[j] + h2 * v2[j]
                v3[j] = v[j] + h2 * a2[j]
            forward(plant, pws, q3, v3, u, tau, a3)
            for j in range(n):
                q4[j] = q[j] + h * v3[j]
                v4[j] = v[j] + h * a3[j]
            forward(plant, pws, q4, v4, u, tau, a4)
            for j in range(n):
                q[j] = q[j] + h6 * (v[j] + 2.0 * (v2[j] + v3[j]) + v4[j])
                v[j] = v[j] + h6 * (a1[j] + 2.0 * (a2[j] + a3[j]) + a4[j])
        steps += 1
        for j in range(n_z):
            z[j] = z[j] + T * zdot[j]
        vv = 0.0
        for j in range(n):
            vv += v[j] * v[j]
        zz = 0.0
        for j in range(n_z):
            zz += z[j] * z[j]
        if vv <= speed2 and (n_z == 0 or math.isfinite(zz)):
            continue
        # blow_up(): a speed past max_speed (or NaN), or a non-finite q or z
        bad = False
        for j in range(n):
            if not (abs(v[j]) <= max_speed) or not math.isfinite(q[j]):
                bad = True
        for j in range(n_z):
            if not math.isfinite(z[j]):
                bad = True
        if bad:
            status, last = BLOW_UP, k
            break
    for j in range(n):
        q_out[j], v_out[j] = q[j], v[j]
    for j in range(n_z):
        z_out[j] = z[j]
    return status, last, steps


@njit(cache=True, nogil=True)
def batch_loop(models, plant_of, law_model_of, law_of, ref_of,
               codes, gains, extras, aws, pid_limited, drive, volt_gain, lo, hi, limited, vel_lim,
               ref_kind, ref_q, breaks, n_breaks, stacked, hold, sine,
               K, T, substeps, max_speed, q0, qd0, z0, keep_all, dec,
               t_log, q_log, qd_log, u_log, uc_log, z_log, rq_log, rqd_log, rqdd_log,
               status, last, steps, q_end, v_end, z_end, law_u, law_z,
               rms, max_err, sat, vel_first):
    """N sampled runs of :func:`sampled_loop`, one rollout after another, and their metrics.

    Rollout ``i`` runs the plant ``models[*][plant_of[i]]`` under law
    ``law_of[i]`` (its own model ``models[*][law_model_of[i]]``) on reference
    ``ref_of[i]``, from ``q0[i], qd0[i]``: the very call ``simulate``'s fast
    path makes, so its samples are those of ``simulate``. The plant-side arrays
    (``volt_gain, lo, hi, limited, vel_lim``) are indexed by ``plant_of``, the
    law's (``codes, gains, extras, aws, pid_limited, drive, z0``) by ``law_of``, the
    reference's by ``ref_of`` (``breaks[r, :n_breaks[r]]``, ``stacked[r, :n_breaks[r] - 1]``:
    a polynomial's zero-padded higher coefficients add exact zeros).

    With ``keep_all`` the samples go straight into the (N, K, n) logs; else
    into the (K, n) scratch logs ``[0]`` of each log tuple, and every
    ``dec``-th sample (0, dec, 2 dec, ...) is copied into the (N, ceil(K / dec), n)
    logs ``[1]``; ``dec = 0``: only metrics are kept (the logs ``[1]`` are dummies).
    Rows after a rollout's last sample are left as the caller filled them.

    Rollouts are the outer loop (measured faster than lock-step, time outer:
    one rollout's workspace stays in the first-level cache; benchmarks/batch.py).
    Per rollout, over its samples 0..last: ``rms`` and ``max_err`` of
    ``e = q - q_des`` per joint, ``sat`` the fraction of samples where the
    limits changed the command (and it was finite), ``vel_first`` the first
    sample where |qd_j| passed the plant's velocity limit (-1: never).
    """
    N = plant_of.shape[0]
    no_task = np.zeros((1, 24))  # the batch runs joint references only, without an experiment's wrappers
    n_all = q0.shape[1]
    no_dist, no_noise, no_enc, ones = np.zeros((0, 4, n_all)), np.zeros((0, n_all)), np.zeros(2), np.ones(n_all)
    for i in range(N):
        p, m, law, r = plant_of[i], law_model_of[i], law_of[i], ref_of[i]
        plant = (models[0][p], models[1][p], models[2][p], models[3][p], models[4][p], models[5][p],
                 models[6][p], models[7][p], models[8][p], models[9][p])
        lmodel = (models[0][m], models[1][m], models[2][m], models[3][m], models[4][m], models[5][m],
                  models[6][m], models[7][m], models[8][m], models[9][m])
        if keep_all:
            ql, qdl, ul, ucl, zl = q_log[1][i], qd_log[1][i], u_log[1][i], uc_log[1][i], z_log[1][i]
            rql, rqdl, rqddl = rq_log[1][i], rqd_log[1][i], rqdd_log[1][i]
        else:
            ql, qdl, ul, ucl, zl = q_log[0], qd_log[0], u_log[0], uc_log[0], z_log[0]
            rql, rqdl, rqddl = rq_log[0], rqd_log[0], rqdd_log[0]
        nb = n_breaks[r]
        st, la, sp = sampled_loop(
            plant, lmodel, codes[law], gains[law], extras[law], aws[law], pid_limited[law], drive[law], volt_gain[p],
            ref_kind[r], ref_q[r], breaks[r, :nb], stacked[r, :nb - 1], hold[r], sine[r], no_task,
            no_dist, ones, no_noise, no_noise, no_enc,
            lo[p], hi[p], limited[p], K, T, substeps, max_speed, q0[i], qd0[i], z0[law],
            t_log, ql, qdl, ul, ucl, zl, rql, rqdl, rqddl,
            q_end[i], v_end[i], z_end[i], law_u[i], law_z[i], 0, K, False)
        status[i], last[i], steps[i] = st, la, sp
        cnt = la + 1
        n = ql.shape[1]
        for j in range(n):
            s2, mx, ns, first = 0.0, 0.0, 0, -1
            for k in range(cnt):
                e = ql[k, j] - rql[k, j]
                s2 += e * e
                ae = abs(e)
                if ae > mx or ae != ae:
                    mx = ae
                x = ul[k, j]
                if x != ucl[k, j] and math.isfinite(x):
                    ns += 1
                if first < 0 and abs(qdl[k, j]) > vel_lim[p, j]:
                    first = k
            rms[i, j] = math.sqrt(s2 / cnt)
            max_err[i, j] = mx
            sat[i, j] = ns / cnt
            vel_first[i, j] = first
        if keep_all or dec == 0:  # everything is in place, or only metrics are kept
            continue
        n_z = zl.shape[1]
        row = 0
        for k in range(0, cnt, dec):
            for j in range(n):
                q_log[1][i, row, j], qd_log[1][i, row, j] = ql[k, j], qdl[k, j]
                u_log[1][i, row, j], uc_log[1][i, row, j] = ul[k, j], ucl[k, j]
                rq_log[1][i, row, j], rqd_log[1][i, row, j], rqdd_log[1][i, row, j] = rql[k, j], rqdl[k, j], rqddl[k, j]
            for j in range(n_z):
                z_log[1][i, row, j] = zl[k, j]
            row += 1
