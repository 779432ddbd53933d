"""Closed-loop simulation of z = [q; qd]: sampled-data (default) or continuous-time.

Sampled-data: at t_k = k T the law is evaluated once, its torque is held
(zero-order hold) over [t_k, t_k+1) while the plant is integrated with
``substeps`` fixed RK4 steps, and the controller state moves by
``z_k+1 = z_k + T z_dot_k`` (its derivative is held too, so this is the exact
integral of what the digital controller computed), or to the law's ``z_next``
when it declares ``state_update = "discrete"``. The logged samples are the
control instants.

Continuous-time (``control_period=None``): the law sits inside the derivative
and ``scipy.integrate.solve_ivp`` integrates [q; qd; z] to ``rtol``/``atol``.

The sampled-data mode runs the one control period of
``_compiled_loop._sampled_loop``: compiled where every part of the run has a
compiled form (``_fast.plan``), else the same function run by Python over
Pinocchio (``_fast.general``). The continuous mode's derivative calls
``_loop.ControlPeriod.command`` (reference, law, voltage map, saturation,
checks), and its messages come from ``_messages`` as the sampled loop's do.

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

from .._budget import RUN_BYTES
from .._validation import check_finite_scalar, check_int, check_vector, strict_kwargs
from ..robot import Robot
from ._fast import MAX_SUBSTEPS, general, plan
from ._messages import (gave_up_message, law_failure_text_message, plant_nonfinite_message, solved_message,
                        solver_failed_message, speed_message)
from ._flexible import FlexibleRun, MotorSide, law_view
from ._loop import ControlPeriod, LawFailure, LawRaised, Setup
from ._result import Result
from ._spec import run_spec

__all__ = ["simulate"]

_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
_CHUNKS = 20  # output segments integrated one after another, so a failure keeps what came before
_MAX_LOG_BYTES = RUN_BYTES  # a run's log may take at most this much memory (4 GiB, torquelab._budget)
_CONTINUOUS_ONLY = ("method", "rtol", "atol", "output_period", "max_evaluations")
# A continuous run whose solver, after _PACE_AFTER evaluations, has advanced so little that it would need more
# than _PACE_FACTOR times max_evaluations to reach t_final (checked every _PACE_EVERY evaluations) gives up
# then, with the projection, instead of spending the whole budget (minutes) first: stiff dynamics (links of
# 1e-12 kg) or a law that chatters. A factor of 10 leaves room for a slow start (a transient at t = 0).
_PACE_AFTER, _PACE_EVERY, _PACE_FACTOR = 20_000, 1_000, 10.0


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
    substeps: int | None = None,
    method: str | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    output_period: float | None = None,
    max_speed: float = 1e3,
    max_evaluations: int | None = None,
    q0_motor: Any = None,
    qd0_motor: Any = None,
) -> Result:
    """Simulate ``plant`` under ``controller`` tracking ``reference``.

    Parameters
    ----------
    plant : Robot or FlexibleRobot
        The robot being controlled (the controller may hold another model).
        A flexible-joint arm (:meth:`Robot.with_elasticity`) runs on the
        general loop (sampled) or the ODE solver (continuous); its law is
        given the measured side
        (``plant.measured``) or, when it declares ``measures = "state"``, the
        full state; ``q0``, ``qd0`` and the Result's ``q``, ``qd`` are the
        links', ``q_motor``, ``qd_motor`` the motors'.
    controller : Controller
        Anything with ``n_states``, ``initial_state()`` and
        ``controller(t, q, qd, ref, z) -> (u, z_dot)``; see
        :mod:`torquelab.control` for ``output``, ``reference_kind`` and
        ``state_update``. If it has ``output = "voltage"``, u is the motor
        voltages [V] and the plant's actuators turn them into torque.
    reference : callable
        ``reference(t)`` returns a reference of the kind the controller takes
        (a joint reference has ``.q, .qd, .qdd``, each (n,)).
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
    substeps : int, optional
        Sampled-data mode only: RK4 steps per control period, 1 ... 10,000 (default 1).
    method : str, optional
        Continuous-time mode only: the ``solve_ivp`` method (default "RK45").
    rtol, atol : float, optional
        Continuous-time mode only: ``solve_ivp`` tolerances (default 1e-8, 1e-10).
    output_period : float, optional
        Continuous-time mode only: spacing of logged samples [s]; default
        ``t_final / 1000``.
    max_speed : float
        A joint speed above this [rad/s or m/s] counts as a blow-up.
    max_evaluations : int, optional
        Continuous-time mode only: give up (``success=False``, samples kept)
        after this many derivative evaluations (default 2e6), instead of
        grinding on dynamics the adaptive solver cannot step over (Coulomb
        friction near rest).
    q0_motor, qd0_motor : array_like, shape (n,), optional
        Flexible plants only: the motor positions and velocities at t = 0;
        default the motor angle whose spring holds the links at rest at
        ``q0`` (``plant.resting_motor_position(q0)``) and ``qd0``.

    Returns
    -------
    Result
        With ``success=False``, a ``status`` and a message saying when and
        what if the run blew up (non-finite state, speed past
        ``max_speed``), the controller returned a non-finite output, the
        reference a non-finite value, or the solver failed; the samples up to
        there are kept.

    Raises
    ------
    ValueError
        For bad arguments, an option of the other mode, a reference of
        another kind than the controller takes, or a run whose log would not
        fit in memory.
    """
    setup = Setup(plant, controller, reference)
    n = setup.n
    t_final = check_finite_scalar(t_final, "t_final", positive=True)
    setup.check_task(t_final)
    q0 = check_vector(q0, "q0", n)
    qd0 = np.zeros(n) if qd0 is None else check_vector(qd0, "qd0", n)
    max_speed = check_finite_scalar(max_speed, "max_speed", positive=True)
    options: dict[str, Any] = {"t_final": t_final, "q0": q0, "qd0": qd0, "control_period": control_period,
                               "max_speed": max_speed}
    motor0 = None
    logged_z = setup.n_z + (2 * setup.n if setup.flexible else 0)  # a flexible run logs q2, q2d too
    if setup.flexible:
        q2 = setup.plant.resting_motor_position(q0) if q0_motor is None else check_vector(q0_motor, "q0_motor", n)
        qd2 = qd0.copy() if qd0_motor is None else check_vector(qd0_motor, "qd0_motor", n)
        motor0 = (q2, qd2)
        options.update(q0_motor=q2, qd0_motor=qd2)
    else:
        for name, value in (("q0_motor", q0_motor), ("qd0_motor", qd0_motor)):
            if value is not None:
                raise ValueError(f"{name}: only for flexible-joint plants (Robot.with_elasticity); "
                                 f"the plant {setup.plant.name!r} is rigid")
    given = {"method": method, "rtol": rtol, "atol": atol, "output_period": output_period,
             "max_evaluations": max_evaluations}
    if control_period is None:
        if substeps is not None:
            raise ValueError("substeps: only for the sampled-data mode (control_period > 0); "
                             "continuous-time runs set their accuracy with rtol and atol")
        if setup.update == "discrete":
            raise ValueError(f"controller: {type(setup.controller).__name__} updates its state at samples "
                             "(state_update='discrete'); give a control_period")
        rtol = 1e-8 if rtol is None else check_finite_scalar(rtol, "rtol", positive=True)
        atol = 1e-10 if atol is None else check_finite_scalar(atol, "atol", positive=True)
        dt_out = t_final / 1000 if output_period is None else check_finite_scalar(output_period, "output_period", positive=True)
        method = "RK45" if method is None else method
        if method not in _METHODS:
            raise ValueError(f"method: expected one of {list(_METHODS)}, got {method!r}")
        budget = 2_000_000 if max_evaluations is None else check_int(max_evaluations, "max_evaluations", minimum=1)
        K = math.floor(t_final / dt_out + 0.5) + 2
        _check_memory(K, n, logged_z, "output_period", dt_out)
        options.update(method=method, rtol=rtol, atol=atol, output_period=dt_out, max_evaluations=budget)
        spec = run_spec(setup.plant, setup.controller, reference, options)
        return _continuous(setup, t_final, q0, qd0, method, rtol, atol, dt_out, max_speed, budget, spec, motor0)
    for name, value in given.items():
        if value is not None:
            raise ValueError(f"{name}: only for the continuous-time mode (control_period=None); "
                             "sampled-data runs log every control instant and integrate with fixed RK4 steps")
    T = check_finite_scalar(control_period, "control_period", positive=True)
    law_period = getattr(setup.controller, "control_period", None)
    if law_period is not None and abs(law_period - T) > 1e-12 * T:  # a discrete law built for another period
        raise ValueError(f"control_period: {T:g} s, but {type(setup.controller).__name__} was built for "
                         f"control_period = {law_period:g} s")
    substeps = 1 if substeps is None else check_int(substeps, "substeps", minimum=1, maximum=MAX_SUBSTEPS)
    N = max(1, math.ceil(t_final / T - 1e-9))
    _check_memory(N + 1, n, logged_z, "control_period", T)
    options.update(control_period=T, substeps=substeps)
    spec = run_spec(setup.plant, setup.controller, reference, options)
    return _sampled(setup, N + 1, q0, qd0, T, substeps, max_speed, spec, motor0)


def _check_memory(K: int, n: int, n_z: int, name: str, value: float) -> None:
    need = 8.0 * K * (9 * n + n_z + 1 + 16)
    if need > _MAX_LOG_BYTES:
        raise ValueError(
            f"{name}: {value:g} s gives {K:.3g} samples, whose log would need {need / 2**30:.3g} GiB "
            f"(at most {_MAX_LOG_BYTES / 2**30:g} GiB); use a longer {name} or a shorter t_final"
        )


def _sampled(setup: Setup, K: int, q0, qd0, T: float, substeps: int, max_speed: float, spec, motor0=None) -> Result:
    period = ControlPeriod(setup, K)
    setup.check_first(0.0)
    typed: dict[str, Any] = {}
    if motor0 is not None:  # a flexible plant: the general loop, with the motor side stepped beside the links
        motor = MotorSide(setup.plant, K, *motor0)
        run = FlexibleRun(setup, motor, T, general(setup).watcher)
    else:  # the compiled loop where it covers the law, reference and robot, else the same period run by Python
        run = plan(setup, (K - 1) * T, T) or general(setup)
    last, success, status, message, steps, q, v, z = run.run(period, K, q0, qd0, T, substeps, max_speed)
    if motor0 is not None:
        typed = {"q_motor": motor.q_log[:last + 1], "qd_motor": motor.qd_log[:last + 1]}
    return period.result(last + 1, success=success, message=message, status=status, mode="sampled",
                         control_period=T, substeps=substeps, nfev=4 * substeps * steps, spec=spec, path=run.path,
                         **typed)
    # why an unstable sampled loop blew up or rang at its limits: analysis.likely_cause, asked by the caller


class _OutOfBudget(Exception):
    def __init__(self, t: float, projected: float | None = None) -> None:
        self.t = t
        self.projected = projected  # the evaluations the run would need at its pace so far (a stalled solver)


class _NonFinite(Exception):
    def __init__(self, t: float) -> None:
        self.t = t


class _LawRaised(Exception):
    """An exception from the user's law or reference: re-raised as it was, outside the solver."""

    def __init__(self, original: BaseException) -> None:
        self.original = original


def _integrate_in_chunks(rhs, event, y0, t_eval, method, rtol, atol, max_evaluations, max_speed, calls):
    """solve_ivp over [t_eval[0], t_eval[-1]] in pieces; returns (t, Y, status, message)."""
    edges = np.unique(np.linspace(0, len(t_eval) - 1, _CHUNKS + 1).round().astype(int))
    ts, ys = [t_eval[:1]], [y0[None, :]]
    y = y0
    for a, b in zip(edges[:-1], edges[1:]):
        try:
            with np.errstate(all="ignore"):
                sol = solve_ivp(rhs, (t_eval[a], t_eval[b]), y, method=method, t_eval=t_eval[a + 1 : b + 1],
                                rtol=rtol, atol=atol, events=event)
        except _OutOfBudget as stop:
            return (np.concatenate(ts), np.vstack(ys), 4,
                    gave_up_message(stop.t, max_evaluations, stop.projected))
        except (LawFailure, _NonFinite) as stop:
            # keep this chunk's samples before the failure: integrate again up to them
            before = t_eval[a + 1 : b + 1][t_eval[a + 1 : b + 1] < stop.t]
            if before.size:
                try:
                    with np.errstate(all="ignore"):
                        part = solve_ivp(rhs, (t_eval[a], before[-1]), y, method=method, t_eval=before,
                                         rtol=rtol, atol=atol)
                    if part.status == 0 and np.isfinite(part.y).all():
                        ts.append(part.t)
                        ys.append(part.y.T)
                except Exception:  # noqa: BLE001 - the first failure is the one to report
                    pass
            if isinstance(stop, LawFailure):
                return (np.concatenate(ts), np.vstack(ys), 2,
                        law_failure_text_message(stop.t, stop.text))
            return (np.concatenate(ts), np.vstack(ys), 1,
                    plant_nonfinite_message(stop.t))
        except _LawRaised as raised:
            raise raised.original from None
        except Exception as exc:  # the solver itself broke down: keep what came before
            return (np.concatenate(ts), np.vstack(ys), 4,
                    solver_failed_message(ts[-1][-1], f"{type(exc).__name__}: {exc}"))
        # solve_ivp leaves y a list when it stops before its first output time
        Y = np.asarray(sol.y, dtype=float).T if len(sol.t) else np.empty((0, y.shape[0]))
        finite = np.all(np.isfinite(Y), axis=1)
        keep = len(finite) if finite.all() else int(np.argmin(finite))
        ts.append(sol.t[:keep])
        ys.append(Y[:keep])
        if sol.status == 1:
            return (np.concatenate(ts), np.vstack(ys), 1,
                    speed_message(sol.t_events[0][0], max_speed))
        if sol.status < 0 or keep < len(finite):
            reached = ts[-1][-1] if keep else t_eval[a]
            code = 1 if keep < len(finite) else 4
            return np.concatenate(ts), np.vstack(ys), code, solver_failed_message(reached, sol.message)
        y = Y[-1]
    return np.concatenate(ts), np.vstack(ys), 0, solved_message(t_eval[-1], calls[0])


def _continuous(setup: Setup, t_final, q0, qd0, method, rtol, atol, dt_out, max_speed, max_evaluations, spec,
                motor0=None) -> Result:
    n = setup.n
    fd = setup.kernel.forward
    probe = ControlPeriod(setup, 1)
    command = probe.command
    n_z = setup.n_z
    # a flexible plant's motor side rides after z in the solver's state: y = [q1; q1d; z; q2; q2d]
    flexible = motor0 is not None
    seen = law_view(setup) if flexible else None
    m0 = np.concatenate(motor0) if flexible else np.zeros(0)
    setup.check_first(0.0)
    try:  # shape errors before the solver starts; a non-finite first output is a failed run with its sample
        with np.errstate(invalid="ignore", over="ignore"):
            if flexible:
                command(0.0, *seen(q0.copy(), qd0.copy(), m0.copy()), setup.z0.copy())
            else:
                command(0.0, q0.copy(), qd0.copy(), setup.z0.copy())
    except LawRaised as raised:  # the continuous mode raises the law's exception as it was (with its note)
        raise raised.original from None
    except LawFailure as failure:
        period = ControlPeriod(setup, 1)
        period.record_failure(0, 0.0, q0.copy(), qd0.copy(), setup.z0.copy())
        first = {"q_motor": motor0[0][None], "qd_motor": motor0[1][None]} if flexible else {}
        return period.result(1, success=False, status=2, mode="continuous", control_period=None, substeps=None,
                             nfev=0, spec=spec, message=law_failure_text_message(0.0, failure.text), **first)
    calls = [0]
    zero_n = np.zeros(n)

    def rhs(t, y):
        calls[0] += 1
        if calls[0] > max_evaluations:
            raise _OutOfBudget(t)
        if calls[0] % _PACE_EVERY == 0 and calls[0] >= _PACE_AFTER:
            # at the pace so far, would the run need far more than its budget? say so now, not after it
            projected = calls[0] * t_final / max(t, 1e-300)
            if projected > _PACE_FACTOR * max_evaluations:
                raise _OutOfBudget(t, projected)
        # copies: the law must not be able to edit the solver's state in place
        q, v, z = y[:n].copy(), y[n : 2 * n].copy(), y[2 * n : 2 * n + n_z].copy()
        try:
            if flexible:
                _, _, u, z_dot = command(t, *seen(q, v, y[2 * n + n_z :].copy()), z)
            else:
                _, _, u, z_dot = command(t, q, v, z)
        except LawFailure:
            raise
        except LawRaised as raised:
            raise _LawRaised(raised.original) from None
        except Exception as exc:
            raise _LawRaised(exc) from None
        if flexible:
            m = y[2 * n + n_z :]
            xdot = setup.plant.derivative(np.concatenate([q, m[:n], v, m[n:]]), u, fd)
            qdd, motor_dot = xdot[2 * n : 3 * n], np.concatenate([m[n:], xdot[3 * n :]])
        else:
            qdd, motor_dot = fd(q, v, u), m0
        if not qdd @ zero_n == 0.0:  # NaN or inf anywhere (x @ 0 is 0 only for finite x)
            raise _NonFinite(t)
        return np.concatenate([v, qdd, z_dot, motor_dot])

    def too_fast(t, y):
        return max_speed - np.abs(y[n : 2 * n]).max()

    too_fast.terminal = True
    too_fast.direction = -1

    t_eval = np.arange(0.0, t_final + 0.5 * dt_out, dt_out)
    t_eval[-1] = min(t_eval[-1], t_final)
    if t_eval[-1] < t_final:  # output_period need not divide t_final: always log the end
        t_eval = np.append(t_eval, t_final)
    y0 = np.concatenate([q0, qd0, setup.z0, m0])
    t_log, Y, status, message = _integrate_in_chunks(rhs, too_fast, y0, t_eval, method, rtol, atol,
                                                     max_evaluations, max_speed, calls)
    K = len(t_log)
    period = ControlPeriod(setup, K)
    with np.errstate(invalid="ignore"):  # the finiteness test flags inf as "invalid"; the Result reports it
        K, status, message = _log_continuous(period, t_log, Y, n, K, status, message, n_z, seen)
    typed = {}
    if flexible:
        typed = {"q_motor": Y[:K, 2 * n + n_z : 3 * n + n_z], "qd_motor": Y[:K, 3 * n + n_z :]}
    return period.result(K, success=status == 0, message=message, status=status, mode="continuous",
                         control_period=None, substeps=None, nfev=calls[0], spec=spec, **typed)


def _log_continuous(period, t_log, Y, n, K, status, message, n_z, seen=None):
    for k, t in enumerate(t_log):
        q, v, z = Y[k, :n].copy(), Y[k, n : 2 * n].copy(), Y[k, 2 * n : 2 * n + n_z].copy()
        try:
            if seen is not None:
                ref, u_cmd, u, _ = period.command(t, *seen(q.copy(), v.copy(), Y[k, 2 * n + n_z :].copy()), z)
            else:
                ref, u_cmd, u, _ = period.command(t, q, v, z)
        except LawRaised as raised:
            raise raised.original from None
        except LawFailure as failure:
            period.record_failure(k, t, q, v, z)
            K, status = k + 1, 2
            message = law_failure_text_message(t, failure.text)
            break
        period.record(k, t, q, v, z, ref, u_cmd, u)
    return K, status, message
