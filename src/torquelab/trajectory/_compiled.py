"""Compiled evaluators of the built-in references (numba), one per kind, and the arrays each reads.

Each reference class that the compiled loop can evaluate declares it with a
``compiled(n, t_final)`` method returning ``(evaluate, data)`` (or None): an
evaluator ``evaluate(t, data, out)`` of this module and its data, always the
triple ``(a (m,), b (r, c), c (K, r, c))`` of float64 arrays, so the loop is
compiled once for every reference kind and each evaluator once by itself.
``out`` is (3, >= n): rows q, qd, qdd of a joint reference, or for a task
reference row 0 the pose (4 x 4, row-major) and rows 1 and 2 the twist and its
rate (6), world axes. Each is also its class's Python ``evaluate`` (called from
Python through numba's dispatcher), so a reference's formula exists once.
"""

from __future__ import annotations

import math

import numpy as np

from .._compiled_linalg import exp3
from .._jit import jit

__all__ = ["setpoint", "piecewise", "sinusoid", "circle", "segments", "data", "exact"]

_NONE1, _NONE2, _NONE3 = np.zeros(1), np.zeros((1, 1)), np.zeros((1, 1, 1))


def data(a=None, b=None, c=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (1-D, 2-D, 3-D) float64 triple of an evaluator (unused ones a dummy)."""
    return tuple(np.ascontiguousarray(x, dtype=float) if x is not None else dummy.copy()
                 for x, dummy in ((a, _NONE1), (b, _NONE2), (c, _NONE3)))


def exact(reference, cls) -> bool:
    """Is ``reference`` exactly of class ``cls``, with no method replaced on the instance (else not compiled)?"""
    return type(reference) is cls and not any(name in vars(reference) for name in ("evaluate", "__call__"))


@jit
def setpoint(t, data, out):
    """q = q_des (data[0]), qd = qdd = 0."""
    q_des = data[0]
    for j in range(q_des.shape[0]):
        out[0, j], out[1, j], out[2, j] = q_des[j], 0.0, 0.0


@jit
def piecewise(t, data, out):
    """A PiecewisePolynomial: data = (breaks (K + 1,), hold (2, n): q before and after, stacked (K, 3 n, d + 1))."""
    breaks, hold, stacked = data
    n = hold.shape[1]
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


@jit
def sinusoid(t, data, out):
    """A Sinusoid: data[2] = sine (6, 3, n): gain, omega, phase, bias, period of rows q, qd, qdd, and (in every
    entry) the |t| beyond which t is first reduced modulo each period (there omega t could overflow)."""
    sine = data[2]
    n = sine.shape[2]
    wrap = abs(t) > sine[5, 0, 0]
    for r in range(3):
        for j in range(n):
            tt = np.fmod(t, sine[4, r, j]) if wrap else t
            out[r, j] = sine[0, r, j] * math.sin(sine[1, r, j] * tt + sine[2, r, j]) + sine[3, r, j]


@jit
def _clear_task(out):
    for r in range(3):
        for c in range(out.shape[1]):
            out[r, c] = 0.0
    out[0, 15] = 1.0


@jit
def circle(t, data, out):
    """A Circle: data[0] = center (3), radius, u (3), v (3), angular rate, start angle, R (9)."""
    _clear_task(out)
    row = data[0]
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


@jit
def segments(t, data, out):
    """Line / PoseWaypoints: data = (times searched, segment rows (K, 24): p0, dp, R0, phi, w, t0, T, cubic, -)."""
    _clear_task(out)
    times, task = data[0], data[1]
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


def flat(*parts) -> np.ndarray:
    """The parts (numbers and arrays) raveled into one float64 row."""
    return np.ascontiguousarray(np.concatenate([np.ravel(np.asarray(p, dtype=float)) for p in parts]))


def piecewise_data(coefficients, breaks, q_start, q_end):
    """``piecewise``'s data from a polynomial's coefficients (K, d + 1, n)."""
    c = np.asarray(coefficients, dtype=float)
    K, d1, n = c.shape
    deriv = np.zeros((3, K, d1, n))
    deriv[0] = c
    for r in (1, 2):  # the r-th derivative's coefficients: perm(i, r) c_i at power i - r
        for i in range(r, d1):
            deriv[r, :, i - r] = float(np.prod(np.arange(i - r + 1, i + 1))) * c[:, i]
    stacked = deriv.transpose(1, 0, 3, 2).reshape(K, 3 * n, d1)
    return data(breaks, np.array([q_start, q_end], dtype=float), stacked)


def segments_data(segs, times=None):
    """``segments``' data from Line / PoseWaypoints segments (times: the breaks searched, default the segments')."""
    rows = np.stack([flat(s.p0, s.dp, s.R0, s.phi, s.w, [s.t0, s.T, s.profile == "cubic"]) for s in segs])
    if times is None:
        times = [s.t0 for s in segs] + [segs[-1].t0 + segs[-1].T]
    return data(np.asarray(times, dtype=float), rows)
