"""Compiled kinematics and the passivity-based laws' regressor products (numba), on ``robot.compiled``'s model tuple.

``frame_kinematics``: a frame's pose, world-aligned geometric Jacobian and
classical Jdot qd. ``passivity_kinematics/_transpose/_torque``: Y(q, qd, v, a)
theta and Y' r without forming Y (three RNEA motions share one backward pass;
``r' tau = sum_i rho_i' f_i`` per body with ``u' I w = c(u, w) . pi`` for
Pinocchio's dynamic parameters). Conventions: ``_compiled_dynamics``.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import jit
from ._compiled_dynamics import _CONTRACT, _act_force, _act_inv, _bias_force, _bias_tuple, _motion_inv, _placement, _sym_times, rnea
from ._compiled_dynamics import sign as _sign

__all__ = ["frame_kinematics", "passivity_kinematics", "passivity_transpose", "passivity_torque"]


@jit(fastmath=_CONTRACT)
def _cross6(a0, a1, a2, a3, a4, a5, b0, b1, b2, b3, b4, b5):
    """The motion cross product a x b = (a_w x b_v + a_v x b_w, a_w x b_w) of two spatial motions."""
    return (a4 * b2 - a5 * b1 + (a1 * b5 - a2 * b4),
            a5 * b0 - a3 * b2 + (a2 * b3 - a0 * b5),
            a3 * b1 - a4 * b0 + (a0 * b4 - a1 * b3),
            a4 * b5 - a5 * b4, a5 * b3 - a3 * b5, a3 * b4 - a4 * b3)


@jit(fastmath=_CONTRACT)
def _turn_back(Q, i, m0, m1, m2, m3, m4, m5):
    """A motion in joint i's turned frame, expressed in its URDF/Pinocchio frame: (Q v, Q w)."""
    q00, q01, q02 = Q[i, 0, 0], Q[i, 0, 1], Q[i, 0, 2]
    q10, q11, q12 = Q[i, 1, 0], Q[i, 1, 1], Q[i, 1, 2]
    q20, q21, q22 = Q[i, 2, 0], Q[i, 2, 1], Q[i, 2, 2]
    return (q00 * m0 + q01 * m1 + q02 * m2, q10 * m0 + q11 * m1 + q12 * m2, q20 * m0 + q21 * m1 + q22 * m2,
            q00 * m3 + q01 * m4 + q02 * m5, q10 * m3 + q11 * m4 + q12 * m5, q20 * m3 + q21 * m4 + q22 * m5)


@jit(fastmath=_CONTRACT)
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


@jit(fastmath=_CONTRACT)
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


@jit(fastmath=_CONTRACT)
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


@jit(fastmath=_CONTRACT)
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


@jit(fastmath=_CONTRACT)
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


@jit(fastmath=_CONTRACT)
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


