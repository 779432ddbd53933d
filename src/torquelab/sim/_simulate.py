"""Closed-loop simulation of z = [q; qd]: sampled-data (default) or continuous-time.

Sampled-data: at t_k = k T the law is evaluated once, its torque is held
(zero-order hold) over [t_k, t_k+1) while the plant is integrated with
``substeps`` fixed RK4 steps, and the controller state moves by
``z_k+1 = z_k + T z_dot_k`` (its derivative is held too, so this is the exact
integral of what the digital controller computed). The logged samples are the
control instants.

Continuous-time (``control_period=None``): the law sits inside the derivative
and ``scipy.integrate.solve_ivp`` integrates [q; qd; z] to ``rtol``/``atol``.

A controller whose ``output`` attribute is ``"voltage"`` (e.g.
:class:`torquelab.control.VoltageDrive`) commands motor voltages: the plant's
own actuators turn them into torque, ``u = r K_m / R V``, and the plant's
limits (``plant.torque_limits``, which include the voltage limit) clip it, so
the applied voltage never exceeds ``V_max`` whatever the law asked for.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from .._validation import check_finite_scalar, check_vector, strict_kwargs
from ..robot import Robot
from ._result import Result

__all__ = ["simulate"]


def _describe(obj: Any) -> str:
    text = repr(obj)
    return text if len(text) <= 200 else text[:197] + "..."


class _VoltageInput:
    """A voltage-commanding law seen as a torque law through the plant's own actuators."""

    def __init__(self, controller: Any, gain: np.ndarray) -> None:
        self.n_states = controller.n_states
        self.initial_state = controller.initial_state
        self._law = controller.controller
        self._gain = gain

    def controller(self, t, q, qd, ref, z):
        V, z_dot = self._law(t, q, qd, ref, z)
        return self._gain * np.asarray(V, dtype=float), z_dot


def _check_setup(plant: Any, controller: Any, reference: Any) -> None:
    if not isinstance(plant, Robot):
        raise ValueError(f"plant: expected a torquelab Robot, got {type(plant).__name__}")
    for attr in ("n_states", "initial_state", "controller"):
        if not hasattr(controller, attr):
            raise ValueError(
                f"controller: expected an object with n_states, initial_state() and "
                f"controller(t, q, qd, ref, z); {type(controller).__name__} has no {attr!r}"
            )
    n_ctrl = getattr(controller, "n", None)
    if n_ctrl is not None and n_ctrl != plant.n:
        raise ValueError(
            f"controller: built for {n_ctrl} joints, but the plant {plant.name!r} has {plant.n}"
        )
    output = getattr(controller, "output", "torque")
    if output not in ("torque", "voltage"):
        raise ValueError(f"controller: expected output 'torque' or 'voltage', got {output!r}")
    if output == "voltage" and plant.actuators is None:
        raise ValueError(f"controller: it commands motor voltages, but the plant {plant.name!r} has no actuators")
    if not callable(reference):
        raise ValueError(f"reference: expected a callable reference(t) -> Reference, got {type(reference).__name__}")
    n_ref = getattr(reference, "n", None)
    if n_ref is not None and n_ref != plant.n:
        raise ValueError(f"reference: has {n_ref} joints, but the plant {plant.name!r} has {plant.n}")


@strict_kwargs
def simulate(
    plant: Robot,
    controller: Any,
    reference: Any,
    *,
    t_final: float,
    q0: Any,
    qd0: Any = None,
    control_period: float | None = 1e-3,
    substeps: int = 1,
    method: str = "RK45",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    output_period: float | None = None,
    max_speed: float = 1e3,
    max_evaluations: int = 2_000_000,
) -> Result:
    """Simulate ``plant`` under ``controller`` tracking ``reference``.

    Parameters
    ----------
    plant : Robot
        The robot being controlled (the controller may hold another model).
    controller : Controller
        Anything with ``n_states``, ``initial_state()`` and
        ``controller(t, q, qd, ref, z) -> (u, z_dot)``. If it has
        ``output = "voltage"``, u is the motor voltages [V] and the plant's
        actuators turn them into torque (the plant must have actuators).
    reference : callable
        ``reference(t)`` returns an object with ``.q, .qd, .qdd`` (n,).
    t_final : float
        End time [s], > 0. Sampled-data runs end at the first control instant
        at or after ``t_final``.
    q0 : array_like, shape (n,)
        Initial joint positions.
    qd0 : array_like, shape (n,), optional
        Initial joint velocities; default zero.
    control_period : float or None
        Sampling period T [s] of the digital controller (default 1 ms). None
        selects the continuous-time mode.
    substeps : int
        RK4 steps per control period (sampled-data mode), >= 1.
    method : str
        ``solve_ivp`` method (continuous-time mode).
    rtol, atol : float
        ``solve_ivp`` tolerances (continuous-time mode).
    output_period : float, optional
        Spacing of logged samples in continuous-time mode [s]; default
        ``t_final / 1000``.
    max_speed : float
        A joint speed above this [rad/s or m/s] counts as a blow-up.
    max_evaluations : int
        Continuous-time mode: give up (``success=False``, samples kept) after
        this many derivative evaluations, instead of grinding on dynamics the
        adaptive solver cannot step over (Coulomb friction near rest).

    Returns
    -------
    Result
        With ``success=False`` and a message saying when and what if the run
        blew up (non-finite state, speed past ``max_speed``) or the controller
        returned a non-finite torque; the samples up to there are kept.
    """
    _check_setup(plant, controller, reference)
    n = plant.n
    t_final = check_finite_scalar(t_final, "t_final", positive=True)
    q0 = check_vector(q0, "q0", n)
    qd0 = np.zeros(n) if qd0 is None else check_vector(qd0, "qd0", n)
    max_speed = check_finite_scalar(max_speed, "max_speed", positive=True)
    n_z = controller.n_states
    if isinstance(n_z, bool) or not isinstance(n_z, (int, np.integer)) or n_z < 0:
        raise ValueError(f"controller: n_states must be an int >= 0, got {n_z!r}")
    n_z = int(n_z)
    z0 = check_vector(controller.initial_state(), "controller.initial_state()", n_z)
    meta = {
        "robot": plant.name,
        "n": n,
        "controller": _describe(controller),
        "reference": _describe(reference),
        "t_final": t_final,
        "q0": q0.tolist(),
        "qd0": qd0.tolist(),
        "max_speed": max_speed,
        "input": getattr(controller, "output", "torque"),
        # what Result.V and Result.V_commanded need: u = r K_m / R V on the plant
        "voltage_gain": None if plant._gain is None else plant._gain.tolist(),
    }
    if meta["input"] == "voltage":
        controller = _VoltageInput(controller, plant._gain)
    if control_period is None:
        rtol = check_finite_scalar(rtol, "rtol", positive=True)
        atol = check_finite_scalar(atol, "atol", positive=True)
        dt_out = t_final / 1000 if output_period is None else check_finite_scalar(output_period, "output_period", positive=True)
        if method not in _METHODS:
            raise ValueError(f"method: expected one of {list(_METHODS)}, got {method!r}")
        if isinstance(max_evaluations, bool) or not isinstance(max_evaluations, (int, np.integer)) or max_evaluations < 1:
            raise ValueError(f"max_evaluations: expected an int >= 1, got {max_evaluations!r}")
        meta.update(mode="continuous", method=method, rtol=rtol, atol=atol, output_period=dt_out)
        return _continuous(plant, controller, reference, t_final, q0, qd0, z0, method, rtol, atol, dt_out, max_speed,
                           max_evaluations, meta)
    T = check_finite_scalar(control_period, "control_period", positive=True)
    if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise ValueError(f"substeps: expected an int >= 1, got {substeps!r}")
    if output_period is not None:
        raise ValueError("output_period: only for the continuous-time mode (control_period=None); "
                         "sampled-data runs log every control instant")
    meta.update(mode="sampled", control_period=T, substeps=int(substeps))
    return _sampled(plant, controller, reference, t_final, q0, qd0, z0, T, int(substeps), max_speed, meta)


def _first_call(controller: Any, reference: Any, t: float, q: np.ndarray, qd: np.ndarray, z: np.ndarray, n: int, n_z: int):
    """Evaluate reference and law once, checking what they return."""
    ref = reference(t)
    for name in ("q", "qd", "qdd"):
        value = np.asarray(getattr(ref, name, None), dtype=float) if hasattr(ref, name) else None
        if value is None or value.shape != (n,):
            raise ValueError(f"reference: reference({t}) must return an object with .{name} of shape ({n},)")
    out = controller.controller(t, q.copy(), qd.copy(), ref, z.copy())
    if not (isinstance(out, tuple) and len(out) == 2):
        raise ValueError(f"controller: controller(...) must return a tuple (u, z_dot), got {type(out).__name__}")
    u, z_dot = np.asarray(out[0], dtype=float), np.asarray(out[1], dtype=float)
    if u.shape != (n,):
        raise ValueError(f"controller: u must have shape ({n},), got {u.shape}")
    if z_dot.shape != (n_z,):
        raise ValueError(f"controller: z_dot must have shape ({n_z},), got {z_dot.shape}")
    return ref, u, z_dot


def _sampled(plant, controller, reference, t_final, q0, qd0, z0, T, substeps, max_speed, meta) -> Result:
    n, n_z = plant.n, z0.shape[0]
    N = max(1, math.ceil(t_final / T - 1e-9))
    K = N + 1
    t_log = np.arange(K) * T
    q_log, qd_log, u_log, uc_log = (np.empty((K, n)) for _ in range(4))
    qdes_log, qddes_log, qdddes_log = (np.empty((K, n)) for _ in range(3))
    z_log = np.empty((K, n_z))
    fd = plant._forward
    u_lim = plant._u_limit
    limited = bool(np.any(np.isfinite(u_lim)))
    law = controller.controller
    h = T / substeps
    h2, h6 = 0.5 * h, h / 6.0
    speed2 = max_speed * max_speed
    q, v, z = q0.copy(), qd0.copy(), z0.copy()
    ref, u_cmd, z_dot = _first_call(controller, reference, 0.0, q, v, z, n, n_z)
    success, message, last = True, f"reached t = {t_log[-1]:g} s", K - 1
    shape_u, shape_z = (n,), (n_z,)
    for k in range(K):
        t = t_log[k]
        if k:
            # the law sees the state read-only: an in-place edit cannot corrupt the plant
            q.flags.writeable = v.flags.writeable = z.flags.writeable = False
            ref = reference(t)
            u_cmd, z_dot = law(t, q, v, ref, z)
            u_cmd, z_dot = np.asarray(u_cmd, dtype=float), np.asarray(z_dot, dtype=float)
            if u_cmd.shape != shape_u or z_dot.shape != shape_z:
                raise ValueError(
                    f"controller: at t = {t:g} s it returned u of shape {u_cmd.shape} and z_dot of shape "
                    f"{z_dot.shape}; expected {shape_u} and {shape_z}"
                )
        u = np.clip(u_cmd, -u_lim, u_lim) if limited else u_cmd
        q_log[k], qd_log[k], uc_log[k], u_log[k], z_log[k] = q, v, u_cmd, u, z
        qdes_log[k], qddes_log[k], qdddes_log[k] = ref.q, ref.qd, ref.qdd
        # one dot product per array: NaN or inf anywhere makes it non-finite
        if not math.isfinite(u_cmd @ u_cmd) or (n_z and not math.isfinite(z_dot @ z_dot)):
            success, message, last = False, f"controller returned a non-finite u or z_dot at t = {t:g} s", k
            u_log[k] = uc_log[k] = np.nan
            break
        if k == K - 1:
            break
        for _ in range(substeps):
            a1 = fd(q, v, u)
            q2, v2 = q + h2 * v, v + h2 * a1
            a2 = fd(q2, v2, u)
            q3, v3 = q + h2 * v2, v + h2 * a2
            a3 = fd(q3, v3, u)
            q4, v4 = q + h * v3, v + h * a3
            a4 = fd(q4, v4, u)
            q = q + h6 * (v + 2.0 * (v2 + v3) + v4)
            v = v + h6 * (a1 + 2.0 * (a2 + a3) + a4)
        if n_z:
            z = z + T * z_dot
        # fast path: |v|_2 <= max_speed implies every |v_i| <= max_speed (and v finite,
        # hence q finite, since RK4 only adds finite multiples of v to q)
        if v @ v <= speed2 and (not n_z or math.isfinite(z @ z)):
            continue
        speed = np.abs(v).max()
        if not (speed <= max_speed) or not np.isfinite(q).all() or not np.isfinite(z).all():
            t_next = t_log[k + 1]
            if np.isfinite(speed) and np.isfinite(q).all():
                what = f"joint speed {speed:.3g} exceeded max_speed = {max_speed:g}"
            else:
                what = "the state became non-finite"
            success, message, last = False, f"blow-up between t = {t:g} s and t = {t_next:g} s: {what}", k
            break
    s = slice(0, last + 1)
    return Result(
        t=t_log[s], q=q_log[s], qd=qd_log[s], u=u_log[s], u_commanded=uc_log[s],
        z=z_log[s], q_des=qdes_log[s], qd_des=qddes_log[s], qdd_des=qdddes_log[s],
        success=success, message=message, metadata=meta,
    )


class _OutOfBudget(Exception):
    def __init__(self, t: float) -> None:
        self.t = t


_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
_CHUNKS = 20  # output segments integrated one after another, so a failure keeps what came before


def _integrate_in_chunks(rhs, event, y0, t_eval, method, rtol, atol, max_evaluations, max_speed):
    """solve_ivp over [t_eval[0], t_eval[-1]] in pieces; returns (t, Y, success, message)."""
    edges = np.unique(np.linspace(0, len(t_eval) - 1, _CHUNKS + 1).round().astype(int))
    ts, ys = [t_eval[:1]], [y0[None, :]]
    y, nfev = y0, 0
    for a, b in zip(edges[:-1], edges[1:]):
        try:
            with np.errstate(all="ignore"):
                sol = solve_ivp(rhs, (t_eval[a], t_eval[b]), y, method=method, t_eval=t_eval[a + 1 : b + 1],
                                rtol=rtol, atol=atol, events=event)
        except _OutOfBudget as stop:
            return (np.concatenate(ts), np.vstack(ys), False,
                    f"gave up at t = {stop.t:g} s after max_evaluations = {max_evaluations} derivative evaluations "
                    "(stiff or discontinuous dynamics, e.g. Coulomb friction near rest: try the sampled-data mode)")
        nfev += sol.nfev
        Y = sol.y.T
        finite = np.all(np.isfinite(Y), axis=1)
        keep = len(finite) if finite.all() else int(np.argmin(finite))
        ts.append(sol.t[:keep])
        ys.append(Y[:keep])
        if sol.status == 1:
            return (np.concatenate(ts), np.vstack(ys), False,
                    f"blow-up at t = {sol.t_events[0][0]:g} s: joint speed exceeded max_speed = {max_speed:g}")
        if sol.status < 0 or keep < len(finite):
            reached = ts[-1][-1] if keep else t_eval[a]
            return np.concatenate(ts), np.vstack(ys), False, f"integration failed after t = {reached:g} s: {sol.message}"
        y = Y[-1]
    return np.concatenate(ts), np.vstack(ys), True, f"reached t = {t_eval[-1]:g} s ({nfev} derivative evaluations)"


def _continuous(plant, controller, reference, t_final, q0, qd0, z0, method, rtol, atol, dt_out, max_speed,
                max_evaluations, meta) -> Result:
    n, n_z = plant.n, z0.shape[0]
    fd = plant._forward
    u_lim = plant._u_limit
    law = controller.controller
    _first_call(controller, reference, 0.0, q0, qd0, z0, n, n_z)

    calls = [0]

    def rhs(t, y):
        calls[0] += 1
        if calls[0] > max_evaluations:
            raise _OutOfBudget(t)
        # copies: the law must not be able to edit the solver's state in place
        q, v, z = y[:n].copy(), y[n : 2 * n].copy(), y[2 * n :].copy()
        u_cmd, z_dot = law(t, q, v, reference(t), z)
        u = np.clip(u_cmd, -u_lim, u_lim)
        return np.concatenate([v, fd(q, v, u), np.asarray(z_dot, dtype=float)])

    def too_fast(t, y):
        return max_speed - np.abs(y[n : 2 * n]).max()

    too_fast.terminal = True
    too_fast.direction = -1

    t_eval = np.arange(0.0, t_final + 0.5 * dt_out, dt_out)
    t_eval[-1] = min(t_eval[-1], t_final)
    if t_eval[-1] < t_final:  # output_period need not divide t_final: always log the end
        t_eval = np.append(t_eval, t_final)
    y0 = np.concatenate([q0, qd0, z0])
    t_log, Y, success, message = _integrate_in_chunks(rhs, too_fast, y0, t_eval, method, rtol, atol, max_evaluations, max_speed)
    K = len(t_log)
    u_log, uc_log = np.empty((K, n)), np.empty((K, n))
    qdes, qddes, qdddes = (np.empty((K, n)) for _ in range(3))
    for k, t in enumerate(t_log):
        q, v, z = Y[k, :n].copy(), Y[k, n : 2 * n].copy(), Y[k, 2 * n :].copy()
        ref = reference(t)
        u_cmd, _ = law(t, q, v, ref, z)
        uc_log[k], u_log[k] = u_cmd, np.clip(u_cmd, -u_lim, u_lim)
        qdes[k], qddes[k], qdddes[k] = ref.q, ref.qd, ref.qdd
    return Result(
        t=t_log, q=Y[:, :n], qd=Y[:, n : 2 * n], u=u_log, u_commanded=uc_log,
        z=Y[:, 2 * n :], q_des=qdes, qd_des=qddes, qdd_des=qdddes,
        success=success, message=message, metadata=meta,
    )
