"""The sampled-data control period, written once: compiled for the fast path, run by Python for the general one.

:func:`_sampled_loop` is the period: the reference, the log of the sample,
the law, the finiteness check and the plant's voltage map and clipping
(:func:`apply_command`), RK4 with the command held, the controller state's
Euler step (or the next state of a discrete law) and the speed and
finiteness checks (:func:`advance_state`). numba compiles it with the law's
step and the reference's evaluator as first-class function arguments, once
per layout of the law's parameters (:func:`loop_for`), each law and
reference once by itself; our ABA steps the plant (:func:`rk4_hold`).
:func:`general_loop` is the same function run by Python with Pinocchio's
plant step and the Python law and reference (``_loop.ControlPeriod.python_step``),
calling the same compiled log, check and state step.
"""

from __future__ import annotations

import functools
import math
import types as pytypes

import numpy as np

from .._jit import jit
from ..robot._compiled_dynamics import forward, workspace
from ..robot._compiled_kinematics import frame_kinematics
from ..robot._compiled_dynamics import task_workspace
from ..robot.compiled import make_kernel
from .._compiled_linalg import smallest_singular_value
from ._loop import rk4_hold as python_rk4_hold

__all__ = ["loop_for", "general_loop", "task_log", "rollout_metrics", "OK", "BLOW_UP", "LAW_NONFINITE", "LAW_RAISED"]

# sampled_loop's status codes (as Result.status)
OK, BLOW_UP, LAW_NONFINITE, LAW_RAISED = 0, 1, 2, 6


@jit
def rk4_hold(plant, pws, q, v, u, h, substeps, rk):
    """``substeps`` RK4 steps of size h of the plant with u held, in place (``_loop.rk4_hold``, operation for
    operation); rk: (11, n) scratch. Compiled once for every law (the loop calls it)."""
    n = q.shape[0]
    a1, a2, a3, a4, q2, v2, q3, v3, q4, v4, tau = rk[0], rk[1], rk[2], rk[3], rk[4], rk[5], rk[6], rk[7], rk[8], \
        rk[9], rk[10]
    h2, h6 = 0.5 * h, h / 6.0
    for _ in range(substeps):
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


@jit
def log_sample(k, t, q, v, z, ref, t_log, q_log, qd_log, z_log, rq_log, rqd_log, rqdd_log, u_cmd, zdot):
    """Log sample k's time, state and reference (before the law runs: a law that raises leaves them logged), and
    set the law's outputs to NaN (what a step does not write is NaN: the run stops there, naming it)."""
    n, n_z = q.shape[0], z.shape[0]
    t_log[k] = t
    for j in range(n):
        q_log[k, j], qd_log[k, j] = q[j], v[j]
    for j in range(rq_log.shape[1]):
        rq_log[k, j] = ref[0, j]
    for j in range(rqd_log.shape[1]):
        rqd_log[k, j], rqdd_log[k, j] = ref[1, j], ref[2, j]
    for j in range(n_z):
        z_log[k, j] = z[j]
    for j in range(n):
        u_cmd[j] = np.nan
    for j in range(n_z):
        zdot[j] = np.nan


@jit
def apply_command(k, stop, u_cmd, zdot, volt_gain, lo, hi, limited, u, uc_log, u_log, law_u, law_z):
    """The law's output at sample k, checked and applied: False (and the output kept in law_u, law_z, NaN logged)
    when it is not finite (``stop``: a stopped run's NaN in place of it); else the torque ``volt_gain * u_cmd``
    logged as commanded, clipped to [lo, hi] when ``limited`` into u, logged as applied."""
    n, n_z = u_cmd.shape[0], zdot.shape[0]
    if stop:
        for j in range(n):
            u_cmd[j] = np.nan
    finite = True
    for j in range(n):
        finite = finite and math.isfinite(u_cmd[j])
    for j in range(n_z):
        finite = finite and math.isfinite(zdot[j])
    if not finite:
        for j in range(n):
            law_u[j] = u_cmd[j]
            u_log[k, j] = uc_log[k, j] = np.nan
        for j in range(n_z):
            law_z[j] = zdot[j]
        return False
    for j in range(n):
        x = volt_gain[j] * u_cmd[j]
        uc_log[k, j] = x
        if limited:
            x = max(x, lo[j])  # minimum(maximum(u_cmd, lo), hi)
            x = min(x, hi[j])
        u[j] = x
        u_log[k, j] = x
    return True


@jit
def advance_state(q, v, z, zdot, T, discrete, max_speed):
    """The controller state's step after the plant's (Euler ``z + T zdot``, or the next state of a discrete law),
    then the state's check: False at a blow-up (a speed past max_speed or NaN, or a non-finite q or z)."""
    n, n_z = q.shape[0], z.shape[0]
    if discrete:
        for j in range(n_z):
            z[j] = zdot[j]
    else:
        for j in range(n_z):
            z[j] = z[j] + T * zdot[j]
    vv = 0.0
    for j in range(n):
        vv += v[j] * v[j]
    zz = 0.0
    for j in range(n_z):
        zz += z[j] * z[j]
    if vv <= max_speed * max_speed and (n_z == 0 or math.isfinite(zz)):
        return True  # |v|_2 <= max_speed bounds every |v_i| (and v finite, hence q: RK4 adds finite multiples)
    for j in range(n):
        if not (abs(v[j]) <= max_speed) or not math.isfinite(q[j]):
            return False
    for j in range(n_z):
        if not math.isfinite(z[j]):
            return False
    return True


def _sampled_loop(law, p, law_model, discrete, ref_fn, rdata, plant, volt_gain, lo, hi, limited, K, T, substeps,
                  max_speed, q0, qd0, z0, t_log, q_log, qd_log, u_log, uc_log, z_log, rq_log, rqd_log, rqdd_log,
                  q_out, v_out, z_out, law_u, law_z, k_start, k_end, stop_first, at):
    """Samples ``k_start .. k_end - 1`` of a run of ``K`` (t = k T) from the state (q0, qd0, z0) at ``k_start``.

    The control period, written once: numba compiles this function for the
    compiled loop (:func:`loop_for`), and Python runs the very same function
    for the general loop (:func:`general_loop`, with Pinocchio's plant step in
    place of :func:`rk4_hold` and a Python law and reference as ``law`` and
    ``ref_fn``), so both perform the same operations in the same order.

    A run in pieces is the run in one (the state is all it carries). With
    ``stop_first`` the law's output at ``k_start`` is replaced by NaN (a stopped
    run). Fills the logs and returns ``(status, last, steps)``: status OK,
    BLOW_UP or LAW_NONFINITE, ``last`` the last logged sample, ``steps`` the
    plant steps taken. The final state is left in q_out, v_out, z_out; at
    LAW_NONFINITE the law's output in law_u, law_z. ``at[0]`` is the sample
    being run (where a law that raised stopped the run). ``volt_gain`` maps the
    law's output to torque (ones for a torque law).
    """
    n = q0.shape[0]
    n_z = z0.shape[0]
    pws = workspace(n)
    lk = make_kernel(law_model)
    q, v, z = q0.copy(), qd0.copy(), z0.copy()
    ref = np.zeros((3, max(n, 16)))
    u_cmd, u, zdot = np.empty(n), np.empty(n), np.empty(n_z)
    rk = np.empty((11, n))
    h = T / substeps
    status, last, steps = OK, k_end - 1, 0
    for k in range(k_start, k_end):
        at[0] = k
        t = k * T
        ref_fn(t, rdata, ref)
        log_sample(k, t, q, v, z, ref, t_log, q_log, qd_log, z_log, rq_log, rqd_log, rqdd_log, u_cmd, zdot)
        law(t, q, v, ref, z, p, lk, u_cmd, zdot)
        if not apply_command(k, stop_first and k == k_start, u_cmd, zdot, volt_gain, lo, hi, limited, u, uc_log,
                             u_log, law_u, law_z):
            status, last = LAW_NONFINITE, k
            break
        if k == K - 1:
            break
        rk4_hold(plant, pws, q, v, u, h, substeps, rk)
        steps += 1
        if not advance_state(q, v, z, zdot, T, discrete, max_speed):
            status, last = BLOW_UP, k
            break
    q_out[:] = q
    v_out[:] = v
    z_out[:] = z
    return status, last, steps


def _pinocchio_step(forward, pws, q, v, u, h, substeps, rk):
    """The general loop's plant step (``_loop.rk4_hold`` over Pinocchio's ABA ``forward``), in place."""
    q[:], v[:] = python_rk4_hold(forward, q, v, u, h, substeps)


def _no_kernel(_):
    return None


@functools.cache
def general_loop():
    """The general loop: :func:`_sampled_loop` itself, run by Python, with Pinocchio's plant step.

    Its ``plant`` argument is the plant's Python ``forward(q, v, u)``; ``law`` and
    ``ref_fn`` are Python callables of the compiled step's and evaluator's
    signatures (``_loop.ControlPeriod.python_law`` / ``python_reference``), and
    ``p``, ``law_model``, ``rdata`` are not read. The log, the command's check
    and the state's step are the compiled functions the compiled loop calls.
    """
    space = dict(globals(), rk4_hold=_pinocchio_step, workspace=_no_kernel, make_kernel=_no_kernel)
    return pytypes.FunctionType(_sampled_loop.__code__, space, "_sampled_loop")


_LOOPS: dict = {}  # signature -> the loop compiled for it (numba's own registry, keyed by what it was given)


def loop_for(law_sig, args: tuple):
    """The compiled loop for a law of signature ``law_sig`` and the other arguments' types (made once).

    Parameters
    ----------
    law_sig : numba signature
        The law's step signature (``torquelab.control.law_signature``).
    args : tuple
        The loop's arguments after ``law`` (their numba types are read).

    Returns
    -------
    numba dispatcher
    """
    from numba import typeof, types

    arg_types = [types.FunctionType(law_sig)]
    for i, a in enumerate(args):
        if i == 0:  # the law's parameters, typed as its step sees them (a law's step inside: a first-class function)
            arg_types.append(law_sig.args[5])
        elif i == 3:  # ref_fn: the reference's evaluator, a first-class function of (t, data, out)
            arg_types.append(types.FunctionType(types.void(types.float64, typeof(args[4]), types.float64[:, ::1])))
        else:
            arg_types.append(typeof(a))
    sig = types.UniTuple(types.int64, 3)(*arg_types)
    loop = _LOOPS.get(sig)
    if loop is None:
        loop = jit(sig)(_sampled_loop)
        _LOOPS[sig] = loop
    return loop


@jit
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
        sigma[k] = smallest_singular_value(J, rows, G) if n >= rows else 0.0


@jit
def rollout_metrics(cnt, ql, rql, qdl, ul, ucl, vel_lim, rms, max_err, sat, vel_first):
    """Per joint over samples 0..cnt-1: RMS and max |q - q_des|, the fraction of samples clipped, the first
    sample past the velocity limit (-1: never)."""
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
            if first < 0 and abs(qdl[k, j]) > vel_lim[j]:
                first = k
        rms[j] = math.sqrt(s2 / cnt)
        max_err[j] = mx
        sat[j] = ns / cnt
        vel_first[j] = first
