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
A model is the tuple ``(parent, jtype, axis, rot, trans, inertia, armature,
a0, damping, coulomb)`` built by ``torquelab.sim._fast.model_arrays``:

- ``parent`` (n,) int64: the parent joint's index, -1 for the base;
- ``jtype`` (n,) int64: 0 revolute, 1 prismatic, about/along the unit ``axis`` (n, 3);
- ``rot`` (n, 3, 3), ``trans`` (n, 3): the joint placements at q = 0;
- ``inertia`` (n, 6, 6): each body's spatial inertia in its joint frame;
- ``armature`` (n,): rotor inertia added to M's diagonal;
- ``a0`` (6,): the base acceleration (-g, 0);
- ``damping``, ``coulomb`` (n,): B's diagonal and F_c.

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

__all__ = ["workspace", "rnea", "aba", "sampled_loop", "batch_loop"]

# law codes, reference codes and anti-windup codes of sampled_loop
LAW_CONSTANT, LAW_PD, LAW_PD_GRAVITY, LAW_PID, LAW_COMPUTED_TORQUE = 0, 1, 2, 3, 4
REF_SETPOINT, REF_PIECEWISE, REF_SINUSOID = 0, 1, 2
AW_BACK_CALCULATION, AW_CLAMPING, AW_NONE = 0, 1, 2
# sampled_loop's status codes (as Result.status)
OK, BLOW_UP, LAW_NONFINITE = 0, 1, 2
# the rigid-body kernels may fuse a multiply and an add (FMA: one rounding instead of two); no other
# fast-math licence (no-NaN or no-inf assumptions would void the loop's finiteness checks)
_DYNAMICS = {"cache": True, "nogil": True, "fastmath": {"contract"}}


@njit(cache=True, nogil=True)
def workspace(n):
    """Scratch arrays for :func:`rnea` and :func:`aba` on a model of ``n`` joints."""
    return (np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6)),
            np.empty((n, 6, 6)), np.empty((n, 6)), np.empty((n, 6)), np.empty(n), np.empty(n),
            np.empty((6, 6)), np.empty(6), np.empty(6))


@njit(**_DYNAMICS)
def _placement(model, ws, q):
    """liMi of every joint at q into ws[0] (R) and ws[1] (p)."""
    parent, jtype, axis, rot, trans = model[0], model[1], model[2], model[3], model[4]
    R, p = ws[0], ws[1]
    n = parent.shape[0]
    for i in range(n):
        ux, uy, uz = axis[i, 0], axis[i, 1], axis[i, 2]
        P = rot[i]
        if jtype[i] == 0:
            # Rodrigues: R_j = c I + (1 - c) u u^T + s [u]x
            s, c = math.sin(q[i]), math.cos(q[i])
            t = 1.0 - c
            j00, j01, j02 = c + t * ux * ux, t * ux * uy - s * uz, t * ux * uz + s * uy
            j10, j11, j12 = t * ux * uy + s * uz, c + t * uy * uy, t * uy * uz - s * ux
            j20, j21, j22 = t * ux * uz - s * uy, t * uy * uz + s * ux, c + t * uz * uz
            for r in range(3):
                a0, a1, a2 = P[r, 0], P[r, 1], P[r, 2]
                R[i, r, 0] = a0 * j00 + a1 * j10 + a2 * j20
                R[i, r, 1] = a0 * j01 + a1 * j11 + a2 * j21
                R[i, r, 2] = a0 * j02 + a1 * j12 + a2 * j22
                p[i, r] = trans[i, r]
        else:
            d = q[i]
            for r in range(3):
                R[i, r, 0], R[i, r, 1], R[i, r, 2] = P[r, 0], P[r, 1], P[r, 2]
                p[i, r] = trans[i, r] + d * (P[r, 0] * ux + P[r, 1] * uy + P[r, 2] * uz)


@njit(**_DYNAMICS)
def _act_inv(R, p, i, m, out):
    """out = liMi^-1 m for a motion vector m (6,) in the parent's frame: (R^T (v - p x w), R^T w)."""
    vx = m[0] - (p[i, 1] * m[5] - p[i, 2] * m[4])
    vy = m[1] - (p[i, 2] * m[3] - p[i, 0] * m[5])
    vz = m[2] - (p[i, 0] * m[4] - p[i, 1] * m[3])
    for r in range(3):
        out[r] = R[i, 0, r] * vx + R[i, 1, r] * vy + R[i, 2, r] * vz
        out[3 + r] = R[i, 0, r] * m[3] + R[i, 1, r] * m[4] + R[i, 2, r] * m[5]


@njit(**_DYNAMICS)
def _act_force(R, p, i, f, out):
    """out += liMi f for a force f (6,) in joint i's frame: (R f, R n + p x R f)."""
    fx = R[i, 0, 0] * f[0] + R[i, 0, 1] * f[1] + R[i, 0, 2] * f[2]
    fy = R[i, 1, 0] * f[0] + R[i, 1, 1] * f[1] + R[i, 1, 2] * f[2]
    fz = R[i, 2, 0] * f[0] + R[i, 2, 1] * f[1] + R[i, 2, 2] * f[2]
    nx = R[i, 0, 0] * f[3] + R[i, 0, 1] * f[4] + R[i, 0, 2] * f[5]
    ny = R[i, 1, 0] * f[3] + R[i, 1, 1] * f[4] + R[i, 1, 2] * f[5]
    nz = R[i, 2, 0] * f[3] + R[i, 2, 1] * f[4] + R[i, 2, 2] * f[5]
    out[0] += fx
    out[1] += fy
    out[2] += fz
    out[3] += nx + (p[i, 1] * fz - p[i, 2] * fy)
    out[4] += ny + (p[i, 2] * fx - p[i, 0] * fz)
    out[5] += nz + (p[i, 0] * fy - p[i, 1] * fx)


@njit(**_DYNAMICS)
def _cross_motion(v, jtype, ux, uy, uz, qd, out):
    """out += v x (S qd): the bias acceleration of a 1-dof joint (S = (0, u) revolute, (u, 0) prismatic)."""
    sx, sy, sz = ux * qd, uy * qd, uz * qd
    if jtype == 0:  # (v, w) x (0, s) = (v x s, w x s)
        out[0] += v[1] * sz - v[2] * sy
        out[1] += v[2] * sx - v[0] * sz
        out[2] += v[0] * sy - v[1] * sx
        out[3] += v[4] * sz - v[5] * sy
        out[4] += v[5] * sx - v[3] * sz
        out[5] += v[3] * sy - v[4] * sx
    else:  # (v, w) x (s, 0) = (w x s, 0)
        out[0] += v[4] * sz - v[5] * sy
        out[1] += v[5] * sx - v[3] * sz
        out[2] += v[3] * sy - v[4] * sx


@njit(**_DYNAMICS)
def _inertia_bias(I, v, h, out):
    """out = v x* (I v) (h: scratch (6,)): (w x f, w x n + v x f) with (f, n) = I v."""
    for r in range(6):
        acc = 0.0
        for c in range(6):
            acc += I[r, c] * v[c]
        h[r] = acc
    out[0] = v[4] * h[2] - v[5] * h[1]
    out[1] = v[5] * h[0] - v[3] * h[2]
    out[2] = v[3] * h[1] - v[4] * h[0]
    out[3] = v[4] * h[5] - v[5] * h[4] + (v[1] * h[2] - v[2] * h[1])
    out[4] = v[5] * h[3] - v[3] * h[5] + (v[2] * h[0] - v[0] * h[2])
    out[5] = v[3] * h[4] - v[4] * h[3] + (v[0] * h[1] - v[1] * h[0])


@njit(**_DYNAMICS)
def _sandwich(R, i, M, r0, c0, out, o0, o1):
    """out[o0:o0+3, o1:o1+3] = R M[r0:r0+3, c0:c0+3] R^T (as R (M R^T): 54 multiply-adds)."""
    for a in range(3):
        m0, m1, m2 = M[r0 + a, c0], M[r0 + a, c0 + 1], M[r0 + a, c0 + 2]
        for c in range(3):  # (M R^T)[a, c]
            out[o0 + a, o1 + c] = m0 * R[i, c, 0] + m1 * R[i, c, 1] + m2 * R[i, c, 2]
    for c in range(3):
        t0, t1, t2 = out[o0, o1 + c], out[o0 + 1, o1 + c], out[o0 + 2, o1 + c]
        for r in range(3):
            out[o0 + r, o1 + c] = R[i, r, 0] * t0 + R[i, r, 1] * t1 + R[i, r, 2] * t2


@njit(**_DYNAMICS)
def _inertia_to_parent(R, p, i, Ia, Y, out):
    """out += X^T Ia X with X = [[R^T, -R^T P], [0, R^T]] (liMi.actInv as a matrix, P = [p]x).

    With Ia = [[A, B], [B^T, C]] and A' = R A R^T, B' = R B R^T, C' = R C R^T
    (Y holds them), X^T Ia X = [[A', B' - A' P], [P A' + B'^T, C' + P B' - B'^T P - P A' P]];
    A' is symmetric, so A' P = -(P A')^T, and with Q = P A', W = P B':
    the upper right block is B' + Q^T, the lower right C' + W + W^T + P Q^T.
    """
    _sandwich(R, i, Ia, 0, 0, Y, 0, 0)  # A'
    _sandwich(R, i, Ia, 0, 3, Y, 0, 3)  # B'
    _sandwich(R, i, Ia, 3, 3, Y, 3, 3)  # C'
    px, py, pz = p[i, 0], p[i, 1], p[i, 2]
    for c in range(3):  # Q = P A' into Y[3:6, 0:3], W = P B' stays in registers below
        x, y, z = Y[0, c], Y[1, c], Y[2, c]
        Y[3, c], Y[4, c], Y[5, c] = py * z - pz * y, pz * x - px * z, px * y - py * x
    for r in range(3):
        for c in range(3):
            out[r, c] += Y[r, c]
            top = Y[r, 3 + c] + Y[3 + c, r]  # B' + Q^T
            out[r, 3 + c] += top
            out[3 + c, r] += top
    for c in range(3):  # W = P B' (columns p x B'[:, c]) and S = P Q^T (columns p x Q[c, :])
        x, y, z = Y[0, 3 + c], Y[1, 3 + c], Y[2, 3 + c]
        w0, w1, w2 = py * z - pz * y, pz * x - px * z, px * y - py * x
        x, y, z = Y[3 + c, 0], Y[3 + c, 1], Y[3 + c, 2]
        s0, s1, s2 = py * z - pz * y, pz * x - px * z, px * y - py * x
        out[3, 3 + c] += w0 + s0
        out[4, 3 + c] += w1 + s1
        out[5, 3 + c] += w2 + s2
        out[3 + c, 3] += w0
        out[3 + c, 4] += w1
        out[3 + c, 5] += w2
    for r in range(3):
        for c in range(3):
            out[3 + r, 3 + c] += Y[3 + r, 3 + c]


@njit(**_DYNAMICS)
def rnea(model, ws, q, qd, qdd, out):
    """out = M(q) qdd + C(q, qd) qd + g(q) (rigid bodies and armature; no B, no Coulomb)."""
    parent, jtype, axis, inertia, armature, a0 = model[0], model[1], model[2], model[5], model[6], model[7]
    R, p, V, A, F, h = ws[0], ws[1], ws[2], ws[3], ws[4], ws[11]
    n = parent.shape[0]
    _placement(model, ws, q)
    zero = ws[12]
    for r in range(6):
        zero[r] = 0.0
    for i in range(n):
        k = parent[i]
        v, a = V[i], A[i]
        if k < 0:
            _act_inv(R, p, i, zero, v)
            _act_inv(R, p, i, a0, a)
        else:
            _act_inv(R, p, i, V[k], v)
            _act_inv(R, p, i, A[k], a)
        ux, uy, uz = axis[i, 0], axis[i, 1], axis[i, 2]
        off = 3 if jtype[i] == 0 else 0
        v[off] += ux * qd[i]
        v[off + 1] += uy * qd[i]
        v[off + 2] += uz * qd[i]
        a[off] += ux * qdd[i]
        a[off + 1] += uy * qdd[i]
        a[off + 2] += uz * qdd[i]
        _cross_motion(v, jtype[i], ux, uy, uz, qd[i], a)
        f = F[i]
        _inertia_bias(inertia[i], v, h, f)
        I = inertia[i]
        for r in range(6):
            acc = 0.0
            for c in range(6):
                acc += I[r, c] * a[c]
            f[r] += acc
    for i in range(n - 1, -1, -1):
        f = F[i]
        off = 3 if jtype[i] == 0 else 0
        out[i] = axis[i, 0] * f[off] + axis[i, 1] * f[off + 1] + axis[i, 2] * f[off + 2] + armature[i] * qdd[i]
        k = parent[i]
        if k >= 0:
            _act_force(R, p, i, f, F[k])


@njit(**_DYNAMICS)
def aba(model, ws, q, qd, tau, out):
    """out = M(q)^-1 (tau - C(q, qd) qd - g(q)) (rigid bodies and armature; no B, no Coulomb)."""
    parent, jtype, axis, inertia, armature, a0 = model[0], model[1], model[2], model[5], model[6], model[7]
    R, p, V, A, PA, IA, Cb, U = ws[0], ws[1], ws[2], ws[3], ws[4], ws[5], ws[6], ws[7]
    D, uu, Y, h, tmp = ws[8], ws[9], ws[10], ws[11], ws[12]
    n = parent.shape[0]
    _placement(model, ws, q)
    for r in range(6):
        tmp[r] = 0.0
    for i in range(n):
        k = parent[i]
        v = V[i]
        if k < 0:
            _act_inv(R, p, i, tmp, v)
        else:
            _act_inv(R, p, i, V[k], v)
        ux, uy, uz = axis[i, 0], axis[i, 1], axis[i, 2]
        off = 3 if jtype[i] == 0 else 0
        v[off] += ux * qd[i]
        v[off + 1] += uy * qd[i]
        v[off + 2] += uz * qd[i]
        c = Cb[i]
        for r in range(6):
            c[r] = 0.0
        _cross_motion(v, jtype[i], ux, uy, uz, qd[i], c)
        for r in range(6):  # explicit loops: a slice assignment costs seconds of compile time
            for s in range(6):
                IA[i, r, s] = inertia[i, r, s]
        _inertia_bias(inertia[i], v, h, PA[i])
    for i in range(n - 1, -1, -1):
        ux, uy, uz = axis[i, 0], axis[i, 1], axis[i, 2]
        off = 3 if jtype[i] == 0 else 0
        Ia, pa, Ui = IA[i], PA[i], U[i]
        for r in range(6):
            Ui[r] = Ia[r, off] * ux + Ia[r, off + 1] * uy + Ia[r, off + 2] * uz
        Di = ux * Ui[off] + uy * Ui[off + 1] + uz * Ui[off + 2] + armature[i]
        ui = tau[i] - (ux * pa[off] + uy * pa[off + 1] + uz * pa[off + 2])
        D[i], uu[i] = Di, ui
        k = parent[i]
        if k < 0:
            continue
        # Ia <- IA - U U^T / D; pa <- pA + Ia c + U u / D (both in joint i's frame)
        inv = 1.0 / Di
        for r in range(6):
            for s in range(6):
                Ia[r, s] -= Ui[r] * Ui[s] * inv
        c = Cb[i]
        for r in range(6):
            acc = 0.0
            for s in range(6):
                acc += Ia[r, s] * c[s]
            tmp[r] = pa[r] + acc + Ui[r] * (ui * inv)
        _act_force(R, p, i, tmp, PA[k])
        _inertia_to_parent(R, p, i, Ia, Y, IA[k])
    for i in range(n):
        k = parent[i]
        a = A[i]
        if k < 0:
            _act_inv(R, p, i, a0, a)
        else:
            _act_inv(R, p, i, A[k], a)
        c, Ui = Cb[i], U[i]
        acc = 0.0
        for r in range(6):
            a[r] += c[r]
            acc += Ui[r] * a[r]
        qdd = (uu[i] - acc) / D[i]
        out[i] = qdd
        off = 3 if jtype[i] == 0 else 0
        a[off] += axis[i, 0] * qdd
        a[off + 1] += axis[i, 1] * qdd
        a[off + 2] += axis[i, 2] * qdd


@njit(cache=True, nogil=True)
def _friction(model, qd, i):
    """B_ii qd_i + F_c,i sign(qd_i) (np.sign: 0 at rest)."""
    b, fc = model[8], model[9]
    v = qd[i]
    sign = 1.0 if v > 0 else (-1.0 if v < 0 else (0.0 if v == 0 else v))
    return b[i] * v + fc[i] * sign


@njit(cache=True, nogil=True)
def inverse(model, ws, q, qd, qdd, out):
    """out = M qdd + C qd + B qd + F_c sign(qd) + g (the Kernel's ``inverse``)."""
    rnea(model, ws, q, qd, qdd, out)
    for i in range(q.shape[0]):
        out[i] = out[i] + _friction(model, qd, i)


@njit(cache=True, nogil=True)
def forward(model, ws, q, qd, u, tau, out):
    """out = M^-1 (u - B qd - F_c sign(qd) - C qd - g) (the Kernel's ``forward``; tau: scratch (n,))."""
    for i in range(q.shape[0]):
        tau[i] = u[i] - _friction(model, qd, i)
    aba(model, ws, q, qd, tau, out)


@njit(cache=True, nogil=True)
def _reference(kind, t, ref_q, breaks, stacked, hold, sine, out):
    """The reference at t into out (3, n): rows q, qd, qdd (as the trajectory classes evaluate it)."""
    n = out.shape[1]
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
def _law(code, t, q, v, z, ref, gains, aw, limited, lmodel, lws, u, zdot, scratch):
    """The built-in law's (u, z_dot) into u (n,) and zdot (n_z,), in the operation order of its Python code.

    gains rows: kp, kd, ki, u_max, back-calculation gain 1 / (Ki T_t), u0, 1 / drive gain.
    """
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
def sampled_loop(plant, law_model, code, gains, aw, pid_limited, drive, volt_gain,
                 ref_kind, ref_q, breaks, stacked, hold, sine,
                 lo, hi, limited, K, T, substeps, max_speed, q0, qd0, z0,
                 t_log, q_log, qd_log, u_log, uc_log, z_log, rq_log, rqd_log, rqdd_log,
                 q_out, v_out, z_out, law_u, law_z):
    """The sampled-data run of torquelab.sim's general loop, for a built-in law and reference.

    Fills the logs and returns ``(status, last, steps)``: status OK, BLOW_UP or
    LAW_NONFINITE, ``last`` the last logged sample, ``steps`` the plant steps
    taken. The final state is left in q_out, v_out, z_out; at LAW_NONFINITE
    the law's output (before the drive's voltage map to torque) in law_u, law_z.
    """
    n = q0.shape[0]
    n_z = z0.shape[0]
    pws, lws = workspace(n), workspace(n)
    q, v, z = q0.copy(), qd0.copy(), z0.copy()
    ref = np.empty((3, n))
    u_cmd, u, zdot = np.empty(n), np.empty(n), np.empty(n_z)
    scratch = np.empty((2, n))
    a1, a2, a3, a4 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    q2, v2, q3, v3, q4, v4, tau = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n), \
        np.empty(n), np.empty(n)
    h = T / substeps
    h2, h6 = 0.5 * h, h / 6.0
    speed2 = max_speed * max_speed
    inv_drive = gains[6]
    status, last, steps = OK, K - 1, 0
    for k in range(K):
        t = k * T
        _reference(ref_kind, t, ref_q, breaks, stacked, hold, sine, ref)
        _law(code, t, q, v, z, ref, gains, aw, pid_limited, law_model, lws, u_cmd, zdot, scratch)
        if drive:
            for j in range(n):
                u_cmd[j] = inv_drive[j] * u_cmd[j]
        finite = True
        for j in range(n):
            finite = finite and math.isfinite(u_cmd[j])
        for j in range(n_z):
            finite = finite and math.isfinite(zdot[j])
        t_log[k] = t
        for j in range(n):
            q_log[k, j], qd_log[k, j] = q[j], v[j]
            rq_log[k, j], rqd_log[k, j], rqdd_log[k, j] = ref[0, j], ref[1, j], ref[2, j]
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
               codes, gains, aws, pid_limited, drive, volt_gain, lo, hi, limited, vel_lim,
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
    law's (``codes, gains, aws, pid_limited, drive, z0``) by ``law_of``, the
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
            plant, lmodel, codes[law], gains[law], aws[law], pid_limited[law], drive[law], volt_gain[p],
            ref_kind[r], ref_q[r], breaks[r, :nb], stacked[r, :nb - 1], hold[r], sine[r],
            lo[p], hi[p], limited[p], K, T, substeps, max_speed, q0[i], qd0[i], z0[law],
            t_log, ql, qdl, ul, ucl, zl, rql, rqdl, rqddl,
            q_end[i], v_end[i], z_end[i], law_u[i], law_z[i])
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
