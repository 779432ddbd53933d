"""The compiled fast path of sampled-data runs: when it applies, and how a run is handed to it.

``simulate`` takes it by itself, with nothing to ask for, when every part of
the run declares a compiled form (:func:`plan` says which, and returns None
otherwise, so the run takes the general loop of ``_loop.py``):

- the plant and the law's own model: every joint a one-degree-of-freedom
  revolute or prismatic joint (``torquelab.robot.compiled.model_arrays``);
- the law: a :class:`torquelab.control.CompiledLaw` whose ``controller`` is
  the protocol's (not overridden by a subclass, not replaced on the instance)
  and whose ``compiled(n)`` gives a step (a law's option that has no compiled
  form returns None there);
- the reference: one whose ``compiled(n, t_final)`` gives an evaluator (the
  built-in Setpoint, PiecewisePolynomial, Sinusoid, Circle, Line,
  PoseWaypoints);
- numba importable.

The compiled loop (``_compiled_loop``) performs the general loop's operations
in the same order, and the law's step is the very function its Python
``controller`` calls, so the two paths differ only in the plant's rigid-body
dynamics (our ABA in place of Pinocchio's, equal to round-off:
tests/robot/test_compiled_dynamics.py) and a fast run equals the general one
to round-off amplified by the closed loop. The messages come from
``_messages``, as the general loop's.
"""

from __future__ import annotations

import math
import threading
from contextlib import contextmanager

import numpy as np

from ..control import CompiledLaw, check_compiled, compiled_pair, ref_width
from ..control._compiled import dummy_model, user_law
from ..robot.compiled import frame_arrays, make_kernel, model_arrays
from ._loop import Setup
from ._messages import law_failure_message, law_raised_message, blow_up_message, reached_message
from ._watch import Watcher

__all__ = ["plan", "FastRun", "COMPILING"]

_PIECES = 200  # a watched run goes in at least this many pieces (a stop request is seen between them)
COMPILING = ("compiling the simulator's fast loop for this law (numba; once per law after an install, "
             "seconds; later runs load it from disk)")
_NOTICE_AFTER = 0.5  # s: a preparation that takes longer than this is a compile, said while it runs


def _numba_available() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


@contextmanager
def _said_if_slow(announce, said: list):
    """Call ``announce(COMPILING)`` if the block runs longer than _NOTICE_AFTER (it is compiling), once a run
    (``said`` remembers it across the run's blocks)."""
    if announce is None or said:
        yield
        return

    def say():
        if not said:
            said.append(True)
            announce(COMPILING)

    timer = threading.Timer(_NOTICE_AFTER, say)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


class FastRun:
    """A sampled run the compiled loop can take: the arrays it needs, read once from the run's parts."""

    def __init__(self, setup: Setup, plant_arrays, law, ref, watcher=None, said: list | None = None) -> None:
        self.said = [] if said is None else said  # whether this run already said that it compiles
        self.setup = setup
        self.plant_arrays = plant_arrays
        self.law = law  # (step, params, signature, law model arrays)
        self.ref = ref  # (evaluate, data)
        self.watcher = watcher

    def _task_log(self, period, K: int) -> None:
        """The tool's logged pose and sigma_min of the plant, computed by the compiled kinematics."""
        from ._compiled_loop import task_log

        task = self.setup.task
        where = frame_arrays(self.setup.plant, task.fid, self.plant_arrays)
        if where is None:
            return  # TaskRun.log computes them
        poses, sigma = np.empty((K, 4, 4)), np.empty(K)
        task_log(self.plant_arrays, period.q, K, where[0], where[1], where[2], task.rows, poses, sigma)
        period.task_log = (poses, sigma)

    def _watched(self, piece, state, K: int, T: float, out):
        """The run in pieces: at most 1/200 of the run each, cut at the watcher's report times.

        Before each piece, a stop request ends the run with a NaN output at the
        piece's first sample (as a stopped watcher answers on the general loop
        from the first sample after the request; a request made while a piece
        runs, by a signal, is seen at the piece's end, so at most 1/200 of the
        run later). ``report(t)`` comes at the first sample at or after
        ``next_report()``, before that sample runs; a stop asked for there lets
        that sample run and ends the run at the next, as on the general loop.
        A run in pieces is the run in one.
        """
        watcher = self.watcher
        chunk = max(1, math.ceil(K / _PIECES))
        k, steps = 0, 0

        def stop_at(k: int, state, steps: int):
            """The run ends at sample k with the NaN output of a stopped watcher."""
            watcher.stopped(k * T)
            status, last, done = piece(k, k + 1, state, True)
            return status, last, steps + done

        while True:
            if watcher.stop_requested():
                return stop_at(k, state, steps)
            nxt = watcher.next_report()
            due = math.isfinite(nxt)
            if due and nxt <= k * T:  # k is the first sample at or after the report time
                stop = watcher.report(k * T)
                status, last, done = piece(k, k + 1, state)  # the reporting sample runs
                steps += done
                if status != 0 or k + 1 == K:
                    return status, last, steps
                state = tuple(a.copy() for a in out)
                k += 1
                if stop:  # asked for inside the report: the next sample ends the run
                    return stop_at(k, state, steps)
                continue
            b = min(K, k + chunk)
            if due and nxt < b * T:  # end the piece at the first sample at or after the report time
                b = max(k + 1, min(b, math.ceil(nxt / T) - 1))
                while b * T < nxt:
                    b += 1
                while b > k + 1 and (b - 1) * T >= nxt:
                    b -= 1
            status, last, done = piece(k, b, state)
            steps += done
            if status != 0 or b == K:
                return status, last, steps
            state = tuple(a.copy() for a in out)
            k = b

    def run(self, period, K: int, q0, qd0, T: float, substeps: int, max_speed: float):
        """Run ``K`` samples into ``period``'s logs; ``(last, success, status, message, steps, q, v, z)``.

        The same tuple, messages and logs as the general loop of ``_simulate``.
        """
        from ._compiled_loop import loop_for

        s = self.setup
        n, n_z = s.n, s.n_z
        step, params, sig, law_model = self.law
        ref_fn, rdata = self.ref
        gain = np.ones(n) if s.gain is None else np.array(s.gain, dtype=float)
        lo, hi = np.array(-s.u_lim, dtype=float), np.array(s.u_lim, dtype=float)
        q_out, v_out, z_out = np.empty(n), np.empty(n), np.empty(n_z)
        law_u, law_z = np.empty(n), np.empty(n_z)
        at = np.zeros(1, dtype=np.int64)
        ref = period.ref
        if s.kind == "task":  # the pose log (K, 4, 4) is written as (K, 16) rows
            logs = (ref["pose"].reshape(ref["pose"].shape[0], 16), ref["velocity"], ref["acceleration"])
        else:
            logs = (ref["q"], ref["qd"], ref["qdd"])
        state = (np.array(q0, dtype=float), np.array(qd0, dtype=float), np.array(s.z0, dtype=float))
        fixed = (params, law_model, s.update == "discrete", ref_fn, rdata, self.plant_arrays, gain, lo, hi,
                 bool(s.limited), int(K), float(T), int(substeps), float(max_speed))
        outs = (period.t, period.q, period.qd, period.u, period.u_cmd, period.z, *logs, q_out, v_out, z_out,
                law_u, law_z)
        announce = getattr(self.watcher, "announce", None)
        with _said_if_slow(announce, self.said):
            loop = loop_for(sig, fixed + state + outs + (0, 1, False, at))

        raised: list[BaseException] = []

        def piece(k0: int, k1: int, state, stop_first: bool = False):
            try:
                return loop(step, *fixed, *state, *outs, k0, k1, stop_first, at)
            except Exception as exc:  # the law's step raised: the run ends at that sample, as on the general loop
                k = int(at[0])
                exc.add_note(f"(raised at t = {k * T:g} s in the run of {type(s.controller).__name__} "
                             "by torquelab.simulate, on the compiled loop)")
                raised.append(exc)
                period.u[k] = period.u_cmd[k] = np.nan
                q_out[:], v_out[:], z_out[:] = period.q[k], period.qd[k], period.z[k]
                return 6, k, k - k0

        if self.watcher is None:
            status, last, steps = piece(0, K, state)
        else:
            status, last, steps = self._watched(piece, state, K, T, (q_out, v_out, z_out))
        if s.kind == "task":
            self._task_log(period, last + 1)
        success, message = True, reached_message(K, T)
        if status == 1:
            success, message = False, blow_up_message(last * T, T, q_out, v_out, z_out, max_speed, s.state_names)
        elif status == 2:
            success = False
            message = law_failure_message(last * T, law_u, law_z, z_out, n, n_z, s.state_names)
        elif status == 6:
            success, message = False, law_raised_message(last * T, raised[-1], s.controller)
        return last, success, status, message, steps, q_out, v_out, z_out


def plan(setup: Setup, t_final: float, T: float) -> FastRun | None:
    """The compiled run of ``setup``, or None when a part is not covered (the general loop runs).

    A :class:`~torquelab.sim.Watcher` around the law (progress and stop
    requests: the experiment's monitor) is run by the loop in pieces.

    Parameters
    ----------
    setup : Setup
        The run's checked ingredients.
    t_final : float
        End time [s] (a Sinusoid whose phase would need reducing is not compiled).
    T : float
        The control period [s].

    Raises
    ------
    ValueError
        For a compiled law whose declaration is wrong (see
        :func:`torquelab.control.check_compiled`), before the run starts.
    """
    if not _numba_available():
        return None
    plant_arrays = model_arrays(setup.plant)
    if plant_arrays is None:
        return None
    controller, watcher = setup.controller, None
    if isinstance(controller, Watcher):
        watcher, controller = controller, controller.watched_law
    if not isinstance(controller, CompiledLaw):
        return None
    try:
        if compiled_pair(controller, setup.n) is None:
            return None
    except ValueError as exc:
        raise ValueError(f"controller: {type(controller).__name__}.compiled({setup.n}): "
                         f"{str(exc).removeprefix('controller: ')}") from None
    robot = controller.law_robot()
    if robot is not None and robot.n != setup.n:
        raise ValueError(f"controller: {type(controller).__name__}'s model {robot.name!r} has {robot.n} joints, but "
                         f"the plant {setup.plant.name!r} has {setup.n}")
    law_model = dummy_model(setup.n) if robot is None else model_arrays(robot)  # no model: a massless arm's
    if law_model is None:
        return None
    compiled_ref = getattr(setup.reference, "compiled", None)
    ref = compiled_ref(setup.n, t_final) if callable(compiled_ref) else None
    if ref is None:
        return None
    K = make_kernel(law_model)
    trial = None
    if user_law(controller):  # a user's step (or one inside a wrapper): one checked call as Python first
        rows = np.zeros((3, ref_width(setup.n)))
        ref[0](0.0, ref[1], rows)
        trial = (0.0, np.zeros(setup.n), np.zeros(setup.n), rows, np.array(setup.z0, dtype=float))
    announce = getattr(watcher, "announce", None)
    said: list = []
    with _said_if_slow(announce, said):
        step, params, sig = check_compiled(controller, setup.n, K, trial=trial)
        from numba import typeof, types

        ref[0].compile(types.void(types.float64, typeof(ref[1]), types.float64[:, ::1]))
    return FastRun(setup, plant_arrays, (step, params, sig, law_model), ref, watcher, said)
