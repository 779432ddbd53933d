"""A run's checked ingredients and its log: what every driver shares.

:class:`Setup` checks the plant, law and reference of a run and reads what
they declare. :class:`ControlPeriod` holds the log of ``K`` samples and turns
it into a :class:`Result` (:meth:`ControlPeriod.result`). It also gives the
Python side of one control period: the law's call with its output checked,
the adapters through which the sampled loop (``_compiled_loop._sampled_loop``,
the one control period of both sampled loops) runs a Python law and
reference (:meth:`ControlPeriod.python_step`), and the continuous mode's
command at a state (:meth:`ControlPeriod.command`, inside the ODE's
derivative).

The per-sample checks are passive (as Gymnasium's ``passive_env_checker``):
cheap tests on every sample, and on a failure the same description of the
problem that ``torquelab.control.check_controller`` gives
(``torquelab.control.output_problems``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import check_vector
from ..control import check_protocol, output_problems, sized
from ..control._compiled import reference_rows
from ..robot import check_robot
from ..trajectory import reference_fields
from ._messages import limit_notes, nonfinite_states, reference_nonfinite_message
from ._result import Result
from ._task import TaskRun, singular_note

__all__ = ["Setup", "ControlPeriod", "LawFailure", "LawRaised", "rk4_hold"]


class LawFailure(Exception):
    """The law returned a non-finite output: the run stops with its samples (status 2)."""

    def __init__(self, t: float, text: str) -> None:
        super().__init__(text)
        self.t = t
        self.text = text


class LawRaised(Exception):
    """The law (or the run's reference, ``by_reference``) raised at the sample at ``t``: a sampled run stops there
    with its samples (status 6)."""

    def __init__(self, t: float, original: BaseException, by_reference: bool = False) -> None:
        super().__init__(str(original))
        self.t = t
        self.original = original
        self.by_reference = by_reference


def reference_raised(t: float, exc: Exception, controller: Any) -> LawRaised:
    """The run's reference raised ``exc`` at ``t``: noted on it (when, whose run), as a :class:`LawRaised`."""
    exc.add_note(f"(raised at t = {t:g} s in the run of {type(controller).__name__} by torquelab.simulate, "
                 "by its reference)")
    return LawRaised(t, exc, by_reference=True)


class Setup:
    """A run's checked ingredients: plant, law, reference and what they declare."""

    def __init__(self, plant: Any, controller: Any, reference: Any) -> None:
        from ..robot import FlexibleRobot

        self.flexible = isinstance(plant, FlexibleRobot)
        if not self.flexible:
            plant = check_robot(plant, "plant")
        n = plant.n
        controller = sized(controller, n)
        n_z, output, kind, update = check_protocol(controller)
        from ._flexible import law_measures

        if law_measures(getattr(controller, "watched_law", controller)) == "state" and not self.flexible:
            raise ValueError(f"controller: {type(controller).__name__} measures a flexible-joint arm's full state "
                             f"(measures = 'state'), but the plant {plant.name!r} is rigid; give it "
                             "robot.with_elasticity(...)")
        if self.flexible and kind == "task":
            raise ValueError(f"controller: {type(controller).__name__} takes task references; flexible-joint "
                             "plants run joint-space laws only")
        n_ctrl = getattr(controller, "n", None)
        if n_ctrl is not None and n_ctrl != n:
            raise ValueError(f"controller: built for {n_ctrl} joints, but the plant {plant.name!r} has {n}")
        if output == "voltage" and plant.voltage_gain is None:
            raise ValueError(f"controller: it commands motor voltages, but the plant {plant.name!r} has no actuators")
        if not callable(reference):
            raise ValueError(f"reference: expected a callable reference(t) -> Reference, got {type(reference).__name__}")
        ref_kind = getattr(reference, "kind", "joint")
        if ref_kind != kind:
            raise ValueError(
                f"reference: the controller {type(controller).__name__} takes {kind!r} references, "
                f"got a {ref_kind!r} reference ({type(reference).__name__})"
            )
        n_ref = getattr(reference, "n", None)
        if kind == "joint" and n_ref is not None and n_ref != n:
            raise ValueError(f"reference: has {n_ref} joints, but the plant {plant.name!r} has {n}")

        self.plant, self.controller, self.reference = plant, controller, reference
        self.kernel = plant.kernel()
        self.n, self.n_z = n, n_z
        self.output, self.kind, self.update = output, kind, update
        self.fields = reference_fields(kind, n)
        self.z0 = check_vector(controller.initial_state(), "controller.initial_state()", n_z)
        self.state_names = state_names(controller, n_z)
        self.u_lim = plant.torque_limits
        self.limited = bool(np.any(np.isfinite(self.u_lim)))
        self.gain = plant.voltage_gain if output == "voltage" else None
        self.task = TaskRun(plant, controller) if kind == "task" else None

    def check_task(self, t_final: float) -> None:
        """A task-space run: refuse a reference pose that is not rigid or out of reach in [0, t_final]."""
        if self.task is not None:
            self.task.check_start(self.reference, t_final)

    def check_first(self, t: float) -> None:
        """Call the reference once and check the fields of its kind (before any sample is logged)."""
        ref = self.reference(t)
        for name, shape in self.fields:
            value = getattr(ref, name, None)
            if value is None or np.shape(value) != shape:
                raise ValueError(
                    f"reference: reference({t:g}) must return an object with .{name} of shape {shape} "
                    f"(a {self.kind!r} reference), got {type(ref).__name__}"
                    + ("" if value is None else f" with .{name} of shape {np.shape(value)}")
                )


class ControlPeriod:
    """Reference, law, voltage map, saturation, checks and the log of one run (``K`` samples)."""

    def __init__(self, setup: Setup, K: int) -> None:
        self.s = setup
        n, n_z = setup.n, setup.n_z
        self.t = np.empty(K)
        self.q, self.qd, self.u, self.u_cmd = (np.empty((K, n)) for _ in range(4))
        self.z = np.empty((K, n_z))
        self.ref = {name: np.empty((K, *shape)) for name, shape in setup.fields}
        self._ref_logs = tuple((name, self.ref[name]) for name, _ in setup.fields)
        self._reference = setup.reference
        self._shapes = ((n,), (n_z,))
        self._zero_u, self._zero_z = np.zeros(n), np.zeros(n_z)
        self._lo, self._hi = -setup.u_lim, setup.u_lim
        self._limited = setup.limited
        self._gain = setup.gain
        # a task run's logged tool (pose (K, 4, 4), sigma_min (K,)), when a driver computed it (the fast path)
        self.task_log: tuple[np.ndarray, np.ndarray] | None = None
        self.command = self._make_command()
        self.record = self._make_record()

    def _make_call(self, controller):
        """``call(t, q, v, ref, z) -> (u_cmd, z_out)``: ``controller``'s law, its output checked (a closure over
        its constants: it runs once per sample)."""
        law = controller.controller
        (n,), (n_z,) = self._shapes
        shape_u, shape_z = self._shapes
        ndarray, f64 = np.ndarray, np.dtype(np.float64)
        asarray = np.asarray

        def call(t: float, q: np.ndarray, v: np.ndarray, ref, z: np.ndarray):
            """The law at (t, q, v, ref, z): ``(u, z_out)`` as float arrays of their shapes, unchecked for finiteness.

            Raises :class:`LawRaised` for an exception from the law, ``ValueError`` for a malformed output.
            """
            try:
                out = law(t, q, v, ref, z)
            except Exception as exc:  # the user's code raised: the run ends at this sample (status 6), saying where
                exc.add_note(f"(raised at t = {t:g} s in the run of {type(controller).__name__} by torquelab.simulate; "
                             "the state it is handed is read-only)")
                raise LawRaised(t, exc) from exc
            try:
                u_cmd, z_out = out
                ok = out.__class__ is tuple or out.__class__ is list
                if u_cmd.__class__ is not ndarray or u_cmd.dtype is not f64:
                    u_cmd = asarray(u_cmd)
                    ok = ok and (u_cmd.dtype.kind in "fiu" or not u_cmd.size)  # the checker's rule: real numbers
                    u_cmd = u_cmd.astype(float) if ok else u_cmd
                if z_out.__class__ is not ndarray or z_out.dtype is not f64:
                    z_out = asarray(z_out)
                    ok = ok and (z_out.dtype.kind in "fiu" or not z_out.size)
                    z_out = z_out.astype(float) if ok else z_out
                ok = ok and u_cmd.shape == shape_u and z_out.shape == shape_z
            except (TypeError, ValueError, AttributeError):
                ok = False
            if not ok:
                problems = output_problems(out, n, n_z)
                raise ValueError(f"controller: at t = {t:g} s {type(controller).__name__}.controller(...) "
                                 f"returned a bad output: {'; '.join(problems) or 'not a (u, z_dot) pair of arrays'}")
            return u_cmd, z_out

        return call

    def _make_command(self):
        """``command`` as a closure over its constants (the continuous mode's period: it runs at every evaluation)."""
        call, reference = self._make_call(self.s.controller), self._reference
        (n,), (n_z,) = self._shapes
        zero_u = self._zero_u
        lo, hi, limited, gain = self._lo, self._hi, self._limited, self._gain
        names = self.s.state_names
        minimum, maximum = np.minimum, np.maximum
        controller = self.s.controller

        def command(t: float, q: np.ndarray, v: np.ndarray, z: np.ndarray):
            """Reference and law at (t, q, v, z): ``(ref, u_commanded, u_applied, z_out)``.

            ``u_commanded`` is joint torque (a voltage law's volts mapped through
            the plant's actuators); ``u_applied`` is it clipped to the plant's
            limits; ``z_out`` is ``z_dot`` or the next state. The state is handed
            to the law read-only (q, v and z are made so). Raises :class:`LawFailure`
            for a non-finite output and ``ValueError`` for a malformed one.
            """
            q.flags.writeable = v.flags.writeable = z.flags.writeable = False
            try:
                ref = reference(t)
            except Exception as exc:
                raise reference_raised(t, exc, controller) from exc
            u_cmd, z_out = call(t, q, v, ref, z)
            # x @ 0 is 0 exactly when x is finite (inf * 0 and nan * 0 are nan), with no overflow
            if not (u_cmd @ zero_u == 0.0 and (not n_z or z_out @ (z_out * 0.0) == 0.0)):
                raise LawFailure(t, "; ".join(output_problems((u_cmd, z_out), n, n_z))
                                 + nonfinite_states(names, z_out, z))
            if gain is not None:
                u_cmd = gain * u_cmd
            u = minimum(maximum(u_cmd, lo), hi) if limited else u_cmd
            return ref, u_cmd, u, z_out

        return command

    def python_step(self, controller):
        """The general loop's ``law`` and ``ref_fn`` (``_compiled_loop._sampled_loop``): Python callables of the
        compiled step's and evaluator's signatures around ``controller``'s law and the run's reference.

        ``ref_fn(t, data, rows)`` calls the reference, checks its fields (a field of
        the wrong shape is a ``ValueError``, never broadcast) and writes them into
        the rows the loop logs; ``law(t, q, v, rows, z, p, K, u, z_out)`` hands the
        law that Reference object and the state read-only, checks its output and
        writes it into the loop's buffers. An exception from the reference or the
        law is raised as :class:`LawRaised` (by ``law``, at the sample the
        reference raised at: its rows are NaN there).
        """
        call = self._make_call(controller)
        reference, kind, n = self._reference, self.s.kind, self.s.n
        fields = tuple((name, shape) for name, shape in self.s.fields)
        current: list = [None, None]  # the sample's Reference, or the LawRaised of a reference that raised
        views: list = [None, None, None, None, None, None]  # q, v, z and their read-only views

        def ref_fn(t: float, data, rows: np.ndarray) -> None:
            try:
                ref = reference(t)
            except Exception as exc:
                current[0], current[1] = None, reference_raised(t, exc, controller)
                rows[:] = np.nan
                return
            for name, shape in fields:
                check_field(ref, name, shape, kind, t)
            reference_rows(ref, kind, n, rows)
            current[0] = ref

        def law(t: float, q, v, rows, z, p, K, u_out, z_buf) -> None:
            if current[1] is not None:
                raise current[1]
            if q is not views[0] or v is not views[1] or z is not views[2]:  # the loop's arrays: views made once
                views[:3] = q, v, z
                views[3:] = q.view(), v.view(), z.view()
                for w in views[3:]:
                    w.flags.writeable = False
            u_cmd, z_out = call(t, views[3], views[4], current[0], views[5])
            u_out[:] = u_cmd
            z_buf[:] = z_out

        return law, ref_fn

    def _make_record(self):
        """``record`` as a closure over the log arrays."""
        t_log, q_log, qd_log, z_log, uc_log, u_log = self.t, self.q, self.qd, self.z, self.u_cmd, self.u
        ref_logs = tuple((name, log, log.shape[1:]) for name, log in self._ref_logs)
        kind = self.s.kind

        def record(k: int, t: float, q, v, z, ref, u_cmd, u) -> None:
            """Log sample ``k`` (a reference field of the wrong shape is an error, never broadcast)."""
            t_log[k] = t
            q_log[k] = q
            qd_log[k] = v
            z_log[k] = z
            uc_log[k] = u_cmd
            u_log[k] = u
            for name, log, shape in ref_logs:
                log[k] = check_field(ref, name, shape, kind, t)

        return record

    def record_failure(self, k: int, t: float, q, v, z) -> None:
        """Log sample ``k`` where the law failed: the state, and NaN for what it did not give."""
        self.t[k] = t
        self.q[k], self.qd[k], self.z[k] = q, v, z
        self.u[k] = self.u_cmd[k] = np.nan
        ref = self._reference(t)
        for name, log in self._ref_logs:
            log[k] = getattr(ref, name)

    def _task_fields(self, s: slice) -> dict[str, Any]:
        task = self.s.task
        if task is None:
            return {}
        if self.task_log is None:
            return task.log(self.q[s])
        return {"task_frame": task.frame, "pose": self.task_log[0][s], "sigma_min": self.task_log[1][s]}

    def result(self, K: int, *, success: bool, message: str, status: int, **typed: Any) -> Result:
        """The first ``K`` samples as a Result, with the after-run checks applied.

        A reference value that was not finite ends the run at that sample
        (status 3), before the last sample of a run whose law or reference
        raised there (status 6: a reference that raised left NaN). Saturation
        and velocity-limit excursions are added to the message, per joint.
        """
        plant = self.s.plant
        checked = K - 1 if status == 6 else K
        for name, log in self._ref_logs:
            rows = log[:checked].reshape(checked, int(np.prod(log.shape[1:])))
            bad = ~np.isfinite(rows).all(axis=1)
            if bad.any():
                k0 = int(np.argmax(bad))
                K = k0 + 1
                success, status = False, 3
                message = reference_nonfinite_message(name, self.t[k0])
        s = slice(0, K)
        res = Result(
            t=self.t[s], q=self.q[s], qd=self.qd[s], u=self.u[s], u_commanded=self.u_cmd[s], z=self.z[s],
            reference={name: log[s] for name, log in self._ref_logs}, success=success, message=message,
            status=status, input=self.s.output, reference_kind=self.s.kind, joint_names=plant.joint_names,
            voltage_gain=plant.voltage_gain, torque_limits=plant.torque_limits,
            limit_kinds=plant.torque_limit_kinds, velocity_limits=plant.velocity_limits,
            state_names=self.s.state_names, **typed,
            **self._task_fields(s),
        )
        notes = []
        if res.sigma_min is not None and (note := singular_note(res.t, res.sigma_min)):
            notes.append(note)
        notes += limit_notes(plant, res.saturation_fraction, res.velocity_exceeded_at)
        if notes:
            object.__setattr__(res, "message", res.message + "; " + "; ".join(notes))
        return res


def rk4_hold(forward, q: np.ndarray, v: np.ndarray, u: np.ndarray, h: float, steps: int):
    """``steps`` classical RK4 steps of size h of ``qdd = forward(q, v, u)`` with u held.

    Returns the new ``(q, v)`` (new arrays).
    """
    h2, h6 = 0.5 * h, h / 6.0
    for _ in range(steps):
        a1 = forward(q, v, u)
        q2, v2 = q + h2 * v, v + h2 * a1
        a2 = forward(q2, v2, u)
        q3, v3 = q + h2 * v2, v + h2 * a2
        a3 = forward(q3, v3, u)
        q4, v4 = q + h * v3, v + h * a3
        a4 = forward(q4, v4, u)
        q = q + h6 * (v + 2.0 * (v2 + v3) + v4)
        v = v + h6 * (a1 + 2.0 * (a2 + a3) + a4)
    return q, v


def state_names(controller: Any, n_z: int) -> tuple[str, ...]:
    """The law's names for its state entries (its ``state_names``), or z0, z1, ... (checked)."""
    names = getattr(controller, "state_names", None)
    if names is None:
        return tuple(f"z{i}" for i in range(n_z))
    if isinstance(names, str) or not all(isinstance(x, str) for x in names) or len(names) != n_z \
            or len(set(names)) != n_z:
        raise ValueError(f"controller.state_names: expected {n_z} distinct str (one per state), got {names!r:.80}")
    return tuple(names)


def check_field(ref: Any, name: str, shape: tuple, kind: str, t: float):
    """``ref.name``, which must have ``shape`` at every sample (a field of the wrong shape is an error, never
    broadcast); ValueError naming the field and the time otherwise."""
    value = getattr(ref, name, None)
    if getattr(value, "shape", None) != shape:
        raise ValueError(
            f"reference: at t = {t:g} s its .{name} is "
            + ("missing" if value is None else f"of shape {np.shape(value)}")
            + f"; a {kind!r} reference gives .{name} of shape {shape} at every time"
        )
    return value
