"""The sampled-data runs' driver, and when the compiled fast path applies.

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

Both loops are the one control period ``_compiled_loop._sampled_loop``
(:class:`FastRun` compiled, :class:`GeneralRun` run by Python, driven alike
by :class:`SampledRun`: pieces, stops, exceptions, messages), and the law's
step is the very function its Python ``controller`` calls, so the two paths
differ only in the plant's rigid-body dynamics (our ABA in place of
Pinocchio's, equal to round-off: tests/robot/test_compiled_dynamics.py) and a
fast run equals the general one to round-off amplified by the closed loop.
The messages come from ``_messages``.
"""

from __future__ import annotations

import math
import threading
from contextlib import contextmanager

import numpy as np

from ..control import CompiledLaw, check_compiled, compiled_pair, ref_width
from ..control._compiled import dummy_model, user_law
from ..robot.compiled import frame_arrays, make_kernel, model_arrays
from ._loop import LawRaised, Setup
from ._messages import law_failure_message, law_raised_message, blow_up_message, reached_message
from ._watch import Watcher

__all__ = ["plan", "general", "SampledRun", "FastRun", "GeneralRun", "COMPILING", "MAX_SUBSTEPS"]

_PIECES = 200  # a watched run goes in at least this many pieces (a stop request is seen between them)
# RK4 steps a piece of a run may take (~0.1-0.5 s of the compiled loop on a 7-joint arm, more on the general
# loop): every run goes in pieces this size at most, so Ctrl-C (KeyboardInterrupt, a watcher's stop) is seen
# between them within about a second of wall time
_PIECE_STEPS = 100_000
#: The most RK4 steps per control period (``substeps``): h = T / 10^4 is 0.1 us at T = 1 ms, far below any
#: arm's time scales; more only costs time (and would make a single sample take minutes).
MAX_SUBSTEPS = 10_000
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


def piece_samples(substeps: int) -> int:
    """The most samples a piece of a run may hold: ``_PIECE_STEPS`` plant steps at ``substeps`` a sample."""
    return max(1, _PIECE_STEPS // int(substeps))


def in_pieces(piece, state, K: int, most: int, out):
    """Samples 0 .. K - 1 in pieces of at most ``most`` samples, so Ctrl-C lands between them (a run in pieces is
    the run in one): ``piece(k0, k1, state) -> (status, last, steps)`` runs k0 .. k1 - 1 from ``state`` and
    leaves the final state in the arrays ``out``. Returns ``(status, last, steps)`` of the whole run."""
    k, steps = 0, 0
    while True:
        b = min(K, k + most)
        status, last, done = piece(k, b, state)
        steps += done
        if status != 0 or b == K:
            return status, last, steps
        state = tuple(a.copy() for a in out)
        k = b


class SampledRun:
    """A sampled run: the one control period (``_compiled_loop._sampled_loop``) over K samples, in pieces when
    watched, with its failures worded by ``_messages``. :class:`FastRun` runs it compiled, :class:`GeneralRun` as
    Python over Pinocchio; the driver below is theirs alike."""

    def __init__(self, setup: Setup, watcher=None, said: list | None = None) -> None:
        self.said = [] if said is None else said  # whether this run already said that it compiles
        self.setup = setup
        self.watcher = watcher

    path = ""

    def _loop(self, period, args: tuple):
        """``(loop, law, fixed)``: the loop function, the law it calls, its fixed leading arguments."""
        raise NotImplementedError

    def _law_exception(self, exc: Exception, t: float) -> BaseException | None:
        """The law's own exception behind ``exc`` from the loop (None: ``exc`` is the run's error, raised)."""
        raise NotImplementedError

    def _task_log(self, period, K: int) -> None:
        """Log the tool's pose and sigma_min for the first K samples (left to TaskRun.log here)."""

    def _watched(self, piece, state, K: int, T: float, out, most: int):
        """The run in pieces: at most 1/200 of the run each, cut at the watcher's report times.

        Before each piece, a stop request ends the run with a NaN output at the
        piece's first sample (a request made while a piece runs, by a signal,
        is seen at the piece's end, so at most 1/200 of the run later).
        ``report(t)`` comes at the first sample at or after ``next_report()``,
        before that sample runs; a stop asked for there lets that sample run and
        ends the run at the next. A run in pieces is the run in one.
        """
        watcher = self.watcher
        chunk = min(max(1, math.ceil(K / _PIECES)), most)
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
                watcher.observe(k * T, state[0])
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
        """Run ``K`` samples into ``period``'s logs; ``(last, success, status, message, steps, q, v, z)``."""
        s = self.setup
        n, n_z = s.n, s.n_z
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
        common = (s.update == "discrete", gain, lo, hi, bool(s.limited), int(K), float(T), int(substeps),
                  float(max_speed))
        outs = (period.t, period.q, period.qd, period.u, period.u_cmd, period.z, *logs, q_out, v_out, z_out,
                law_u, law_z)
        loop, law, fixed = self._loop(period, common, state + outs + (0, 1, False, at))
        raised: list[BaseException] = []
        by_reference: list[bool] = []

        def piece(k0: int, k1: int, state, stop_first: bool = False):
            try:
                return loop(law, *fixed, *state, *outs, k0, k1, stop_first, at)
            except Exception as exc:  # the law raised: the run ends at that sample, its samples kept
                k = int(at[0])
                original = self._law_exception(exc, k * T)
                if original is None:
                    raise
                raised.append(original)
                by_reference.append(getattr(exc, "by_reference", False))
                period.u[k] = period.u_cmd[k] = np.nan
                q_out[:], v_out[:], z_out[:] = period.q[k], period.qd[k], period.z[k]
                return 6, k, k - k0

        most = piece_samples(substeps)
        with np.errstate(invalid="ignore", over="ignore"):  # a law's overflow to inf is the run's to report
            if self.watcher is None:
                status, last, steps = in_pieces(piece, state, K, most, (q_out, v_out, z_out))
            else:
                status, last, steps = self._watched(piece, state, K, T, (q_out, v_out, z_out), most)
        if s.kind == "task":
            self._task_log(period, last + 1)
        success, message = True, reached_message(K, T)
        if status == 1:
            success, message = False, blow_up_message(last * T, T, q_out, v_out, z_out, max_speed, s.state_names)
        elif status == 2:
            success = False
            message = law_failure_message(last * T, law_u, law_z, z_out, n, n_z, s.state_names)
        elif status == 6:
            success, message = False, law_raised_message(last * T, raised[-1], s.controller,
                                                           s.reference if by_reference[-1] else None)
        return last, success, status, message, steps, q_out, v_out, z_out


class FastRun(SampledRun):
    """A sampled run the compiled loop can take: the arrays it needs, read once from the run's parts."""

    path = "fast"

    def __init__(self, setup: Setup, plant_arrays, law, ref, watcher=None, said: list | None = None) -> None:
        super().__init__(setup, watcher, said)
        self.plant_arrays = plant_arrays
        self.law = law  # (step, params, signature, law model arrays)
        self.ref = ref  # (evaluate, data)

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

    def _loop(self, period, common: tuple, rest: tuple):
        from ._compiled_loop import loop_for

        step, params, sig, law_model = self.law
        ref_fn, rdata = self.ref
        discrete, *limits = common
        fixed = (params, law_model, discrete, ref_fn, rdata, self.plant_arrays, *limits)
        announce = getattr(self.watcher, "announce", None)
        with _said_if_slow(announce, self.said):
            loop = loop_for(sig, fixed + rest)
        return loop, step, fixed

    def _law_exception(self, exc: Exception, t: float) -> BaseException:
        exc.add_note(f"(raised at t = {t:g} s in the run of {type(self.setup.controller).__name__} "
                     "by torquelab.simulate, on the compiled loop)")
        return exc


class GeneralRun(SampledRun):
    """A sampled run on the general loop: the control period run by Python over the plant's Pinocchio dynamics,
    with the law's Python ``controller`` (a Controller of any kind) and the reference's ``__call__``."""

    path = "general"

    def _loop(self, period, common: tuple, rest: tuple):
        from ._compiled_loop import general_loop

        controller = self.setup.controller
        if self.watcher is not None:
            controller = self.watcher.watched_law
        law, ref_fn = period.python_step(controller)
        discrete, *limits = common
        fixed = (None, None, discrete, ref_fn, None, self.setup.kernel.forward, *limits)
        return general_loop(), law, fixed

    def _law_exception(self, exc: Exception, t: float) -> BaseException | None:
        return exc.original if isinstance(exc, LawRaised) else None


def general(setup: Setup) -> GeneralRun:
    """The general loop's run of ``setup`` (any law, reference and robot Pinocchio models)."""
    controller, watcher = setup.controller, None
    if isinstance(controller, Watcher):
        watcher = controller
    return GeneralRun(setup, watcher)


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
