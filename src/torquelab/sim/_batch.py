"""Batched rollouts: N sampled-data runs of compiled laws, each the call simulate's fast path makes.

``simulate_batch(plants, controllers, references, *, q0s, ...)`` runs N
rollouts on one time grid: each may have its own plant (a payload, a
perturbed model: ``with_parameters``), its own compiled law (built-in or a
user's :class:`~torquelab.control.CompiledLaw`: other gains, another model),
its own compiled joint reference and initial state. Each rollout is exactly
the call that :func:`torquelab.simulate`'s fast path makes (the compiled loop
of ``_compiled_loop``, prepared by ``_fast.plan``), so rollout ``i`` of a
batch has the samples, status and message of ``simulate`` of rollout ``i``;
the rollouts follow one another in Python (one compiled call each, a few
microseconds against the milliseconds of a rollout), in ``threads`` groups at
once (the loop releases the GIL).

A failed rollout (blow-up, non-finite command) stops and keeps its samples;
the others go on. What is kept is asked for: every sample (``keep="all"``),
every k-th (``"decimate"``) or only per-rollout metrics (``"metrics"``), and
the memory that takes is checked before anything runs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validation import check_finite_scalar, check_int, strict_kwargs
from ..robot import Robot
from ._fast import MAX_SUBSTEPS, _numba_available, in_pieces, piece_samples, plan as fast_plan
from ._loop import Setup
from ._messages import blow_up_message, law_failure_message, law_raised_message, limit_notes, reached_message
from ._batch_result import BatchResult, Rollout
from ._simulate import _MAX_LOG_BYTES
from ._spec import run_spec

__all__ = ["BatchResult", "simulate_batch", "batch_memory"]

_KEEP = ("all", "decimate", "metrics")
_REFERENCES = "Setpoint, PiecewisePolynomial or Sinusoid"
_MAX_THREADS = 256


def _samples(t_final: float, T: float) -> int:
    """Control instants of a run, as ``simulate`` counts them (the first at or after t_final is the last)."""
    return max(1, math.ceil(t_final / T - 1e-9)) + 1


# Python objects each rollout keeps besides its arrays: a Rollout (object and attribute dict), its options
# dict, its own copies of q0 and qd0 (two small ndarrays) and its message string; tracemalloc measures
# ~700 bytes of them at n = 2 (tests/reliability/test_batch_memory.py checks the estimate against it).
_ROLLOUT_OBJECT_BYTES = 1024


def _per_rollout_bytes(n: int, n_z: int) -> int:
    """Bytes of every per-rollout array simulate_batch makes (and of its Python objects), for one rollout."""
    floats = (2 * n + n_z  # q_final, qd_final, z_final
              + n + n_z  # the law's last output and state (messages)
              + 3 * n  # rms, max error, saturation fraction
              + 2 * n  # first velocity-limit excursion (int64) and its time
              + 2 * n  # the checked copies of q0s and qd0s
              + 2 * n)  # the Rollout's own q0 and qd0
    ints = 6  # status, last sample, steps, n_samples, n_kept, nfev (int64)
    pointers = 2  # the entries of the messages and rollouts tuples
    return 8 * (floats + ints + pointers) + 1 + _ROLLOUT_OBJECT_BYTES  # + success (bool)


def batch_memory(n_rollouts: int, n: int, t_final: float, *, control_period: float = 1e-3,
                 keep: str = "all", decimate: int | None = None, n_states: int = 0, threads: int = 1) -> int:
    """Bytes a :func:`simulate_batch` run will hold at its peak: kept samples, per-rollout arrays, scratch logs.

    Every per-rollout array is counted (final states, the law's last output,
    metrics, statuses, the copies of q0s and qd0s, the messages and the
    :class:`Rollout` records, about ``80 n + 16 n_z + 1.1 kB`` per rollout),
    and one scratch log per thread group. The estimate is checked against
    tracemalloc's peak (tests/reliability/test_batch_memory.py: it must not
    be below it).

    Parameters
    ----------
    n_rollouts : int
        N, the number of rollouts.
    n : int
        Joints of the robot.
    t_final : float
        End time [s].
    control_period : float
        Sampling period [s].
    keep : {"all", "decimate", "metrics"}
        What is kept (see :func:`simulate_batch`).
    decimate : int, optional
        With ``keep="decimate"``: every how many samples one is kept.
    n_states : int
        The law's state size (PID: n).
    threads : int
        Thread groups (each has its own scratch log).

    Returns
    -------
    int
        Bytes (float64 samples: q, qd, u, u_commanded, reference q, qd, qdd, z).
    """
    N = check_int(n_rollouts, "n_rollouts", minimum=1)
    n = check_int(n, "n", minimum=1)
    n_z = check_int(n_states, "n_states", minimum=0)
    T = check_finite_scalar(control_period, "control_period", positive=True)
    K = _samples(check_finite_scalar(t_final, "t_final", positive=True), T)
    keep, dec = _check_keep(keep, decimate)
    groups = min(check_int(threads, "threads", minimum=1), N)
    row = 7 * n + n_z  # one sample of one rollout
    per_rollout = _per_rollout_bytes(n, n_z)
    times = 8 * 2 * K  # the result's t and each group's time log (bounded by two of them)
    if keep == "all":
        return 8 * N * K * row + times + groups * 8 * K + N * per_rollout
    scratch = groups * 8 * K * (row + 1)
    kept = 0 if keep == "metrics" else 8 * (N * _kept(K, dec) * row + _kept(K, dec))
    return kept + times + scratch + N * per_rollout


def _check_batch_memory(N: int, n: int, K: int, t_final: float, T: float, keep: str, dec: int, n_z: int,
                        threads: int) -> None:
    need = batch_memory(N, n, t_final, control_period=T, keep=keep, decimate=dec if keep == "decimate" else None,
                        n_states=n_z, threads=threads)
    if need > _MAX_LOG_BYTES:
        hint = "keep='decimate' or keep='metrics'" if keep == "all" else "a larger decimate or keep='metrics'" \
            if keep == "decimate" else "fewer rollouts per call (each keeps ~1 kB of metrics and records)"
        raise ValueError(f"keep: {N} rollouts of {K} samples would need {need / 2**30:.3g} GiB "
                         f"(at most {_MAX_LOG_BYTES / 2**30:g} GiB); use {hint}")


def _kept(K: int, dec: int) -> int:
    return (K - 1) // dec + 1


def _check_keep(keep: Any, decimate: Any) -> tuple[str, int]:
    if not isinstance(keep, str) or keep not in _KEEP:
        raise ValueError(f"keep: expected one of {list(_KEEP)}, got {keep!r:.40}")
    if keep == "decimate":
        if decimate is None:
            raise ValueError("decimate: keep='decimate' needs decimate=k (keep every k-th sample), got None")
        return keep, check_int(decimate, "decimate", minimum=1)
    if decimate is not None:
        raise ValueError(f"decimate: only with keep='decimate', got decimate={decimate!r:.40} with keep={keep!r}")
    return keep, 1


def _per_rollout(value: Any, name: str, N: int, what: str) -> list:
    """``value`` repeated N times, or the N entries of a sequence of them."""
    if isinstance(value, (list, tuple)):
        if len(value) != N:
            raise ValueError(f"{name}: expected one {what} or a sequence of N = {N} (the rows of q0s), "
                             f"got a sequence of {len(value)}")
        return list(value)
    if isinstance(value, Sequence) and not isinstance(value, str) and not callable(value):
        return _per_rollout(list(value), name, N, what)
    return [value] * N


def _rollout_matrix(value: Any, name: str, N: int | None, n: int | None) -> np.ndarray:
    want = f"({'N' if N is None else N}, {'n' if n is None else n})"
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raw = None
    if raw is None or raw.dtype.kind not in "fiu":
        got = type(value).__name__ if raw is None else f"{type(value).__name__} of dtype {raw.dtype}"
        raise ValueError(f"{name}: expected an {want} array of real numbers, got {got}")
    arr = np.array(raw, dtype=float)
    if arr.ndim != 2 or (N is not None and arr.shape[0] != N) or (n is not None and arr.shape[1] != n) \
            or arr.shape[0] < 1:
        raise ValueError(f"{name}: expected shape {want} (one row per rollout), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name}: expected finite values, got {arr[tuple(bad)]} at row {bad[0]}, column {bad[1]}")
    return arr


@strict_kwargs
def simulate_batch(
    plants: Any,
    controllers: Any,
    references: Any,
    *,
    q0s: Any,
    qd0s: Any = None,
    t_final: float,
    control_period: float = 1e-3,
    substeps: int = 1,
    max_speed: float = 1e3,
    keep: str = "all",
    decimate: int | None = None,
    threads: int = 1,
) -> "BatchResult":
    """Run N sampled-data rollouts of compiled laws on one time grid, each one call of the compiled loop.

    Rollout ``i`` is ``simulate(plants[i], controllers[i], references[i],
    t_final=t_final, q0=q0s[i], qd0=qd0s[i], control_period=...,
    substeps=..., max_speed=...)`` on its fast path: the same samples, status
    and message (tests/sim/test_batch.py checks it on every kept field).

    Parameters
    ----------
    plants : Robot or sequence of N Robot
        One plant for every rollout, or one per rollout sharing the joint
        structure (same joints, types and tree; other inertial parameters,
        payloads, friction or actuators: ``with_parameters``, ``perturbed``).
    controllers : Controller or sequence of N Controller
        One compiled joint-space law (every built-in one, and a user's
        :class:`~torquelab.control.CompiledLaw`), or N of them (other gains,
        other models, other laws). A law of Python's own (a ``Controller``
        with no compiled step) and the task-space laws run with
        :func:`torquelab.simulate`.
    references : reference or sequence of N references
        Built-in joint references (Setpoint, PiecewisePolynomial, Sinusoid).
    q0s : array_like, shape (N, n)
        Initial joint positions, one row per rollout; its rows set N.
    qd0s : array_like, shape (N, n), optional
        Initial joint velocities; default zero.
    t_final : float
        End time [s], > 0 (the first control instant at or after it is the last).
    control_period : float
        Sampling period T [s] (default 1 ms). The continuous-time mode is not
        batched: use :func:`torquelab.simulate` with ``control_period=None``.
    substeps : int
        RK4 steps per control period, 1 ... 10,000.
    max_speed : float
        A joint speed above this [rad/s or m/s] is a blow-up of that rollout.
    keep : {"all", "decimate", "metrics"}
        Every sample; every ``decimate``-th sample (0, k, 2k, ...); or only
        per-rollout metrics (RMS and max error per joint, saturation
        fraction, velocity-limit excursions, status). Metrics are over every
        simulated sample whatever is kept.
    decimate : int, optional
        k >= 1, with ``keep="decimate"`` only.
    threads : int
        Run the rollouts in this many contiguous groups at once, on threads
        (>= 1; the compiled loop releases the GIL). The result is the same bit
        for bit whatever the number; more threads than cores gain nothing.

    Returns
    -------
    BatchResult
        Arrays with a leading rollout axis; ``batch[i]`` is rollout i's Result.

    Raises
    ------
    ValueError
        For bad arguments; N that disagree; plants of different joint
        structure; controllers of different state sizes; a law, reference or
        robot the compiled loop does not cover (a law with no compiled step, a
        task-space law or reference, a joint that is not 1-dof revolute or
        prismatic); or a
        batch whose kept samples would need more than 4 GiB (say how much,
        before anything runs).
    """
    keep, dec = _check_keep(keep, decimate)
    if control_period is None:
        raise ValueError("control_period: simulate_batch runs sampled-data rollouts only (a period T > 0); "
                         "for the continuous-time mode run each with torquelab.simulate(control_period=None)")
    T = check_finite_scalar(control_period, "control_period", positive=True)
    t_final = check_finite_scalar(t_final, "t_final", positive=True)
    substeps = check_int(substeps, "substeps", minimum=1, maximum=MAX_SUBSTEPS)
    max_speed = check_finite_scalar(max_speed, "max_speed", positive=True)
    threads = check_int(threads, "threads", minimum=1)
    if threads > _MAX_THREADS:
        raise ValueError(f"threads: expected at most {_MAX_THREADS} (one per core is the most that helps), got {threads}")
    q0s = _rollout_matrix(q0s, "q0s", None, None)
    N, n = q0s.shape
    K = _samples(t_final, T)
    # a first check from the shapes alone (no state: a lower bound), before the per-rollout Python work
    # below (10^7 rows took minutes there before the check came)
    _check_batch_memory(N, n, K, t_final, T, keep, dec, 0, threads)
    plant_list = _per_rollout(plants, "plants", N, "Robot")
    law_list = _per_rollout(controllers, "controllers", N, "controller")
    ref_list = _per_rollout(references, "references", N, "reference")
    qd0s = np.zeros((N, n)) if qd0s is None else _rollout_matrix(qd0s, "qd0s", N, n)
    if not _numba_available():
        raise ValueError("simulate_batch: needs numba (pip install numba); without it run each with torquelab.simulate")
    plan = _Plan(plant_list, law_list, ref_list, n, K, T)
    _check_batch_memory(N, n, K, t_final, T, keep, dec, plan.n_z, threads)
    options = {"t_final": t_final, "control_period": T, "substeps": substeps, "max_speed": max_speed}
    return plan.run(q0s, qd0s, K, T, substeps, max_speed, keep, dec, options, threads)


class _Plan:
    """Each distinct (plant, law, reference) of the batch prepared once for the compiled loop."""

    def __init__(self, plants: list, laws: list, refs: list, n: int, K: int, T: float) -> None:
        N = len(plants)
        setups: dict[tuple[int, int, int], Setup] = {}
        self.setups: list[Setup] = []
        for i in range(N):
            key = (id(plants[i]), id(laws[i]), id(refs[i]))
            if key not in setups:
                if not isinstance(plants[i], Robot):
                    raise ValueError(f"plants: entry {i} is a {type(plants[i]).__name__}, expected a Robot")
                try:
                    setup = Setup(plants[i], laws[i], refs[i])
                    setup.check_first(0.0)
                except ValueError as exc:
                    text = str(exc)
                    for one, many in (("plant:", "plants:"), ("controller:", "controllers:"),
                                      ("reference:", "references:")):
                        if text.startswith(one):
                            text = many + text[len(one):]
                    raise ValueError(f"{text} (rollout {i})") from None
                if setup.n != n:
                    raise ValueError(f"q0s: has {n} columns, but the plant {setup.plant.name!r} of rollout {i} "
                                     f"has {setup.n} joints")
                setups[key] = setup
            self.setups.append(setups[key])
        self.runs: dict[int, object] = {}
        first = None
        for i, s in enumerate(self.setups):
            if id(s) in self.runs:
                continue
            if s.kind != "joint":
                raise ValueError(f"controllers: {type(s.controller).__name__} (rollout {i}) takes task references; "
                                 "task-space laws run with torquelab.simulate, one rollout at a time")
            try:
                run = fast_plan(s, (K - 1) * T, T)
            except ValueError as exc:
                raise ValueError(f"controllers: {str(exc).removeprefix('controller: ')} (rollout {i})") from None
            if run is None:
                from ..robot.compiled import model_arrays

                if model_arrays(s.plant) is None:
                    raise ValueError(f"plants: {s.plant.name!r} of rollout {i} has a joint the compiled loop does "
                                     "not cover (only 1-dof revolute and prismatic joints); run it with "
                                     "torquelab.simulate")
                compiled_ref = getattr(s.reference, "compiled", None)
                if not callable(compiled_ref) or compiled_ref(n, (K - 1) * T) is None:
                    raise ValueError(f"references: {type(s.reference).__name__} (rollout {i}) is not a joint "
                                     f"reference the compiled batch runs ({_REFERENCES}, a Sinusoid whose phase "
                                     "needs no reduction); run it with torquelab.simulate")
                raise ValueError(f"controllers: {type(s.controller).__name__} (rollout {i}) has no compiled step "
                                 "the batch can run (a law of Python's own, or an option without a compiled form); "
                                 "run it with torquelab.simulate, or write it as a torquelab.control.CompiledLaw")
            if first is None:
                first = (run, s)
            elif any(not np.array_equal(a, b) for a, b in zip(first[0].plant_arrays[:2], run.plant_arrays[:2])):
                raise ValueError(f"plants: rollout {i}'s {s.plant.name!r} has another joint structure (joint tree or "
                                 f"types) than rollout 0's {first[1].plant.name!r}; a batch shares one structure")
            self.runs[id(s)] = run
        self.n = n
        self.n_z = self.setups[0].n_z
        for i, s in enumerate(self.setups):
            if s.n_z != self.n_z:
                raise ValueError(f"controllers: rollout {i}'s {type(s.controller).__name__} has {s.n_z} states, "
                                 f"rollout 0's {type(self.setups[0].controller).__name__} {self.n_z}; a batch's "
                                 "laws share one state size (the state log is one array)")

    def run(self, q0s, qd0s, K, T, substeps, max_speed, keep, dec, options, threads=1) -> "BatchResult":
        from ._compiled_loop import loop_for, rollout_metrics

        N, n, n_z = q0s.shape[0], self.n, self.n_z
        keep_all = keep == "all"
        rows = K if keep_all else (_kept(K, dec) if keep == "decimate" else 1)
        shape_n = (N if keep != "metrics" else 1, rows, n)
        logs = [np.full(shape_n, np.nan) for _ in range(4)]  # q, qd, u, u_commanded
        z_log = np.full(shape_n[:2] + (n_z,), np.nan)
        refs = [np.full(shape_n, np.nan) for _ in range(3)]
        status, last, steps = np.empty(N, dtype=np.int64), np.empty(N, dtype=np.int64), np.empty(N, dtype=np.int64)
        q_end, v_end, z_end = np.empty((N, n)), np.empty((N, n)), np.empty((N, n_z))
        law_u, law_z = np.empty((N, n)), np.empty((N, n_z))
        rms, max_err, sat = np.empty((N, n)), np.empty((N, n)), np.empty((N, n))
        vel_first = np.empty((N, n), dtype=np.int64)
        q0s, qd0s = np.ascontiguousarray(q0s), np.ascontiguousarray(qd0s)
        prepared = {}
        for key, fast in self.runs.items():
            s = fast.setup
            gain = np.ones(n) if s.gain is None else np.array(s.gain, dtype=float)
            lo, hi = np.array(-s.u_lim, dtype=float), np.array(s.u_lim, dtype=float)
            step, params, sig, law_model = fast.law
            fixed = (params, law_model, s.update == "discrete", fast.ref[0], fast.ref[1], fast.plant_arrays, gain,
                     lo, hi, bool(s.limited), int(K), float(T), int(substeps), float(max_speed))
            z0 = np.array(s.z0, dtype=float)
            probe = fixed + (q0s[0].copy(), qd0s[0].copy(), z0, np.empty(K), *(np.empty((K, n)) for _ in range(4)),
                             np.empty((K, n_z)), *(np.empty((K, n)) for _ in range(3)), q_end[0], v_end[0], z_end[0],
                             law_u[0], law_z[0], 0, K, False, np.zeros(1, dtype=np.int64))
            prepared[key] = (step, fixed, z0, s, loop_for(sig, probe))  # the loop, found once per distinct run

        vel_limits = {id(s): np.ascontiguousarray(s.plant.velocity_limits, dtype=float) for s in self.setups}
        raised: dict[int, BaseException] = {}
        most = piece_samples(substeps)

        def group(a: int, b: int) -> None:
            """Rollouts a .. b - 1, with their own scratch logs (groups may run at once on threads)."""
            t_log = np.empty(K)
            scratch = None if keep_all else [np.empty((K, n)) for _ in range(7)]
            z_scratch = None if keep_all else np.empty((K, n_z))
            at = np.zeros(1, dtype=np.int64)
            for i in range(a, b):
                step, fixed, z0, s, loop = prepared[id(self.setups[i])]
                if keep_all:
                    ql, qdl, ul, ucl = (log[i] for log in logs)
                    rql, rqdl, rqddl = (log[i] for log in refs)
                    zl = z_log[i]
                else:
                    ql, qdl, ul, ucl, rql, rqdl, rqddl = scratch
                    zl = z_scratch
                logs_i = (t_log, ql, qdl, ul, ucl, zl, rql, rqdl, rqddl)
                outs_i = (q_end[i], v_end[i], z_end[i], law_u[i], law_z[i])
                try:
                    st, la, sp = in_pieces(
                        lambda k0, k1, state: loop(step, *fixed, *state, *logs_i, *outs_i, k0, k1, False, at),
                        (q0s[i].copy(), qd0s[i].copy(), z0), K, most, outs_i[:3])
                except Exception as exc:  # the law raised: this rollout stops at that sample, the others go on
                    la = int(at[0])
                    st, sp = 6, la
                    raised[i] = exc
                    ul[la], ucl[la] = np.nan, np.nan
                    q_end[i], v_end[i], z_end[i] = ql[la], qdl[la], zl[la]
                status[i], last[i], steps[i] = st, la, sp
                cnt = la + 1
                rollout_metrics(cnt, ql, rql, qdl, ul, ucl, vel_limits[id(s)], rms[i], max_err[i], sat[i],
                                vel_first[i])
                if keep == "decimate":
                    kept = slice(0, cnt, dec)
                    m = len(range(0, cnt, dec))
                    for log, src in zip(logs + refs, (ql, qdl, ul, ucl, rql, rqdl, rqddl)):
                        log[i, :m] = src[kept]
                    z_log[i, :m] = zl[kept]
        bounds = np.linspace(0, N, min(threads, N) + 1).round().astype(int)
        if len(bounds) == 2:
            group(0, N)
        else:
            from concurrent.futures import ThreadPoolExecutor

            with ThreadPoolExecutor(max_workers=len(bounds) - 1) as pool:
                for future in [pool.submit(group, int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]:
                    future.result()  # raises a group's exception here
        t = np.arange(K) * float(T)  # the loop's own k * T, the same for every rollout
        vel_at = np.where(vel_first >= 0, vel_first * float(T), np.nan)
        messages, success = [], status == 0
        for i, s in enumerate(self.setups):
            messages.append(self._message(s, int(status[i]), int(last[i]), K, T, max_speed, q0s[i], q_end[i],
                                          v_end[i], z_end[i], law_u[i], law_z[i], sat[i], vel_at[i], raised.get(i)))
        samples = last + 1
        kept = samples if keep_all else ((samples - 1) // dec + 1 if keep == "decimate" else np.zeros(N, np.int64))
        arrays = {}
        if keep != "metrics":
            arrays = dict(q=logs[0], qd=logs[1], u=logs[2], u_commanded=logs[3], z=z_log,
                          reference={"q": refs[0], "qd": refs[1], "qdd": refs[2]})
        return BatchResult(
            t=t if keep_all else (t[::dec] if keep == "decimate" else t[:0]), **arrays,
            n_samples=samples, n_kept=kept, success=success, status=status, message=tuple(messages),
            rms_error=rms, max_error=max_err, saturation_fraction=sat, velocity_exceeded_at=vel_at,
            q_final=q_end, qd_final=v_end, z_final=z_end, nfev=4 * substeps * steps, keep=keep,
            decimate=dec if keep == "decimate" else None, control_period=float(T), substeps=substeps,
            rollouts=self._rollouts(q0s, qd0s, options))

    def _rollouts(self, q0s, qd0s, options) -> tuple[Rollout, ...]:
        templates: dict[int, dict | None] = {}
        out = []
        for i, s in enumerate(self.setups):
            if id(s) not in templates:  # one spec per distinct (plant, law, reference)
                templates[id(s)] = run_spec(s.plant, s.controller, s.reference, {})
            out.append(Rollout.of(s, q0s[i].copy(), qd0s[i].copy(), options, templates[id(s)]))
        return tuple(out)

    @staticmethod
    def _message(s: Setup, status, last, K, T, max_speed, q0, q, v, z, law_u, law_z, sat, vel_at, exc=None) -> str:
        """Rollout's message, as ``simulate`` words it (the same ``_messages`` and ControlPeriod.result's notes)."""
        message = reached_message(K, T)
        if status == 1:
            message = blow_up_message(last * T, T, q, v, z, max_speed, s.state_names)
        elif status == 2:
            message = law_failure_message(last * T, law_u, law_z, z, s.n, s.n_z, s.state_names)
        elif status == 6:
            message = law_raised_message(last * T, exc, s.controller)
        notes = limit_notes(s.plant, sat, vel_at)
        if notes:
            message += "; " + "; ".join(notes)
        return message
