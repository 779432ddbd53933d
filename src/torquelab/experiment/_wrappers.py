"""Laws around a law: disturbance torques, corrupted measurements, and the run's monitor.

Each wrapper follows the Controller protocol and passes the inner law's
declarations (state, output, reference kind, state update) through, so the
simulator runs it like any law.

``Disturbed``
    Adds a disturbance torque d(t) to the law's output: an input disturbance,
    ``u = u_law + d``, applied before the plant's limits (so it shows in
    ``Result.u_commanded`` and is clipped with the command). For a law that
    commands voltages, d is turned into volts with the *plant's* gain,
    ``V = V_law + d / (r K_m / R)``, so the torque is again ``u_law + d``.
``Measured``
    Hands the law ``q + n_q`` and ``qd + n_qd`` (white Gaussian noise, one
    draw per sample, from the experiment's seed), then rounded to the encoder's
    resolution. The noise is indexed by the sample number ``k = round(t / T)``,
    not drawn at each call, so the run is the same whichever way it is
    evaluated, and the same seed gives the same run bit for bit.
``Monitor``
    Reports the simulated time to a progress callback and stops the run when
    asked (Ctrl-C): from the first call after the request, at a time
    ``t_stop``, it returns NaN for every ``t >= t_stop``, and the simulator ends
    the run there keeping the samples before it (as for any non-finite
    output). Calls at earlier times (a continuous run logging its samples
    after the solver stopped) are answered by the law as usual.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from ..control import Controller, check_protocol

__all__ = ["Disturbance", "Disturbed", "Measured", "Monitor", "StopRequest"]


class _Wrapper(Controller):
    def __init__(self, inner: Any) -> None:
        n_states, output, kind, update = check_protocol(inner, "controller")
        self.inner = inner
        self.n = getattr(inner, "n", None)
        self.n_states = n_states
        self.output, self.reference_kind, self.state_update = output, kind, update
        names = getattr(inner, "state_names", None)
        if names is not None:
            self.state_names = names  # the law's names for its state (estimates, integrals) reach the Result
        for name in ("frame", "position_only"):  # a task law's: the run logs the frame it controls, its rows
            if hasattr(inner, name):
                setattr(self, name, getattr(inner, name))

    def initial_state(self) -> np.ndarray:
        return np.asarray(self.inner.initial_state(), dtype=float)

    def spec(self) -> dict[str, Any] | None:
        """None: the experiment file, not a law's spec, rebuilds a disturbed or noisy run."""
        return None


class Disturbance:
    """A sum of joint torques d(t): constant, step (or pulse) and sinusoidal terms.

    Parameters
    ----------
    terms : list of tuple
        ``("constant", torque)``, ``("step", torque, start, end)`` (end None:
        never) and ``("sinusoid", amplitude, frequency, phase)``, each vector
        shape (n,) in [N m], [s], [Hz], [rad].
    n : int
        Number of joints.
    """

    def __init__(self, terms: list[tuple], n: int) -> None:
        self.terms = list(terms)
        self.n = n

    def __call__(self, t: float) -> np.ndarray:
        """d(t), shape (n,) [N m]."""
        d = np.zeros(self.n)
        for term in self.terms:
            kind = term[0]
            if kind == "constant":
                d += term[1]
            elif kind == "step":
                if t >= term[2] and (term[3] is None or t < term[3]):
                    d += term[1]
            else:
                d += term[1] * np.sin(2 * math.pi * term[2] * t + term[3])
        return d

    def sample(self, t: np.ndarray) -> np.ndarray:
        """d at each time, shape (T, n) [N m]."""
        return np.array([self(float(s)) for s in np.asarray(t, dtype=float)]).reshape(-1, self.n)


class Disturbed(_Wrapper):
    """The inner law's output plus a disturbance torque (see the module docstring).

    Parameters
    ----------
    inner : Controller
        The law, sized for the plant.
    disturbance : Disturbance
        d(t) [N m].
    plant_gain : ndarray, shape (n,), or None
        The plant's ``r K_m / R`` [N m/V], for a law that commands voltages.
    """

    def __init__(self, inner: Any, disturbance: Disturbance, plant_gain: np.ndarray | None = None) -> None:
        super().__init__(inner)
        self.disturbance = disturbance
        self._scale = None if self.output == "torque" else 1.0 / np.asarray(plant_gain, dtype=float)

    @property
    def input_disturbance(self) -> tuple[list[tuple], np.ndarray | None] | None:
        """``(terms, scale)``: the disturbance's terms and the factor on d (None: 1), for the compiled loop.

        None when d(t) is not exactly a :class:`Disturbance` of its terms (another
        callable, a subclass, a replaced method): the general loop evaluates it.
        """
        d = self.disturbance
        if type(d) is not Disturbance or any(name in vars(d) for name in ("__call__", "sample")):
            return None
        return d.terms, self._scale

    def controller(self, t, q, qd, ref, z):
        u, z_out = self.inner.controller(t, q, qd, ref, z)
        d = self.disturbance(t)
        return np.asarray(u, dtype=float) + (d if self._scale is None else self._scale * d), z_out


class Measured(_Wrapper):
    """The inner law fed noisy, quantised measurements of q and qd (see the module docstring).

    Parameters
    ----------
    inner : Controller
        The law, sized for the plant.
    control_period : float
        T [s]: sample k is at ``t = k T``.
    samples : int
        Number of samples of the run (noise is drawn for each).
    q_noise, qd_noise : ndarray, shape (n,)
        Standard deviations [rad], [rad/s].
    encoder_counts : int or None
        Counts per revolution: q to multiples of ``2 pi / N``, qd to multiples
        of ``2 pi / (N T)``.
    rng : numpy.random.Generator
        The draws, made once here.
    """

    def __init__(self, inner: Any, control_period: float, samples: int, q_noise: np.ndarray,
                 qd_noise: np.ndarray, encoder_counts: int | None, rng: np.random.Generator) -> None:
        super().__init__(inner)
        n = q_noise.shape[0]
        self.control_period = control_period
        self.encoder_counts = encoder_counts
        self._nq = rng.standard_normal((samples, n)) * q_noise
        self._nqd = rng.standard_normal((samples, n)) * qd_noise
        self._last = samples - 1
        if encoder_counts is None:
            self._dq = self._dqd = None
        else:
            self._dq = 2 * math.pi / encoder_counts
            self._dqd = self._dq / control_period

    @property
    def measurement_noise(self) -> tuple[float, np.ndarray, np.ndarray, float, float]:
        """``(T, n_q (K, n), n_qd (K, n), dq, dqd)``: the draws and the encoder steps (0: none), for the compiled loop."""
        if self._dq is None:
            return self.control_period, self._nq, self._nqd, 0.0, 0.0
        return self.control_period, self._nq, self._nqd, self._dq, self._dqd

    def measure(self, t: float, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the sensors report at t for the true (q, qd): shapes (n,), (n,)."""
        k = min(max(int(round(t / self.control_period)), 0), self._last)
        qm, qdm = q + self._nq[k], qd + self._nqd[k]
        if self._dq is not None:
            qm = self._dq * np.round(qm / self._dq)
            qdm = self._dqd * np.round(qdm / self._dqd)
        return qm, qdm

    def controller(self, t, q, qd, ref, z):
        qm, qdm = self.measure(t, q, qd)
        return self.inner.controller(t, qm, qdm, ref, z)


class StopRequest:
    """Set by a signal handler; read by :class:`Monitor` (one per run)."""

    def __init__(self) -> None:
        self.requested = False
        self.at: float | None = None

    def request(self) -> None:
        """Ask the run to stop at its next control call."""
        self.requested = True


class Monitor(_Wrapper):
    """Progress reports and a stop on request, around the law that runs (see the module docstring).

    Parameters
    ----------
    inner : Controller
        The law that runs (possibly wrapped).
    stop : StopRequest
        Checked at every call.
    progress : callable, optional
        ``progress(t)`` with the largest simulated time so far [s], called at
        most every ``step`` seconds of simulated time.
    step : float
        Simulated time between progress calls [s].
    notice : callable, optional
        ``notice(text)`` with a line for the user from the simulator (that it
        compiles its fast loop first, a minute once after an install).
    """

    def __init__(self, inner: Any, stop: StopRequest, progress: Callable[[float], None] | None = None,
                 step: float = math.inf, notice: Callable[[str], None] | None = None) -> None:
        super().__init__(inner)
        self.stop = stop
        self._progress = progress
        self._step = step
        self._next = 0.0
        self._notice = notice

    def announce(self, text: str) -> None:
        """Pass the simulator's line for the user to ``notice`` (nothing without one)."""
        if self._notice is not None:
            self._notice(text)

    def spec(self) -> dict[str, Any] | None:
        """The inner law's spec: watching a run does not change it."""
        describe = getattr(self.inner, "spec", None)
        return describe() if callable(describe) else None

    # the watcher protocol of the compiled loop (torquelab.sim._fast.plan): it runs ``watched_law`` compiled,
    # in pieces between report times, and calls report() / stopped() where controller() would act
    @property
    def watched_law(self) -> Any:
        """The law this monitor watches (it changes nothing of it)."""
        return self.inner

    def next_report(self) -> float:
        """The simulated time [s] of the next progress report (inf: none)."""
        return self._next if self._progress is not None else math.inf

    def report(self, t: float) -> bool:
        """Report progress at the sample at ``t`` [s] (if one is due); True when a stop was requested."""
        if self._progress is not None and t >= self._next:
            self._next = t + self._step
            self._progress(t)
        return self.stop.requested

    def stop_requested(self) -> bool:
        """True once a stop was requested (the run ends at its next sample)."""
        return self.stop.requested

    def stopped(self, t: float) -> None:
        """The run answers NaN from the sample at ``t`` [s] on: record it as the stop time."""
        if self.stop.at is None:
            self.stop.at = t

    def controller(self, t, q, qd, ref, z):
        stop = self.stop
        if stop.requested:
            if stop.at is None:
                stop.at = t
            if t >= stop.at:
                u, z_out = self.inner.controller(t, q, qd, ref, z)
                return np.full(np.shape(u), np.nan), z_out
        self.report(t)
        return self.inner.controller(t, q, qd, ref, z)
