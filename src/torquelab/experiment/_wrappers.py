"""The run's monitor (progress and Ctrl-C), and the laws around a law the experiment builds.

``Disturbed`` and ``Measured`` (disturbance torques, noisy and quantised
measurements) are law combinators of ``torquelab.control.combinators``,
compiled with the law they wrap.

``Monitor``
    Reports the simulated time to a progress callback and stops the run when
    asked (Ctrl-C): from the first call after the request, at a time
    ``t_stop``, it returns NaN for every ``t >= t_stop``, and the simulator ends
    the run there keeping the samples before it (as for any non-finite
    output). Calls at earlier times (a continuous run logging its samples
    after the solver stopped) are answered by the law as usual. It is a
    :class:`torquelab.sim.Watcher`: the compiled loop runs the watched law
    compiled, in pieces between report times, calling its hooks.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from ..control import Controller
from ..control.combinators import Disturbance, Disturbed, Measured, pass_through
from ..sim import Watcher

__all__ = ["Disturbance", "Disturbed", "Measured", "Monitor", "StopRequest"]


def _nothing(t: float) -> None:
    """A progress callback that does nothing (reports kept for ``observe`` alone)."""


class _Wrapper(Controller):
    def __init__(self, inner: Any) -> None:
        pass_through(self, inner)

    def initial_state(self) -> np.ndarray:
        return np.asarray(self.inner.initial_state(), dtype=float)


class StopRequest:
    """Set by a signal handler; read by :class:`Monitor` (one per run)."""

    def __init__(self) -> None:
        self.requested = False
        self.at: float | None = None

    def request(self) -> None:
        """Ask the run to stop at its next control call."""
        self.requested = True


class Monitor(_Wrapper, Watcher):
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
    observe : callable, optional
        ``observe(t, q)`` with the joint positions (a copy, shape (n,)) at
        each progress report (the live view).
    """

    def __init__(self, inner: Any, stop: StopRequest, progress: Callable[[float], None] | None = None,
                 step: float = math.inf, notice: Callable[[str], None] | None = None,
                 observe: Callable[[float, np.ndarray], None] | None = None) -> None:
        super().__init__(inner)
        self.stop = stop
        if progress is None and observe is not None:
            progress = _nothing
        self._progress = progress
        self._step = step
        self._next = 0.0
        self._notice = notice
        self._observe = observe

    def announce(self, text: str) -> None:
        """Pass the simulator's line for the user to ``notice`` (nothing without one)."""
        if self._notice is not None:
            self._notice(text)

    def spec(self) -> dict[str, Any] | None:
        """The inner law's spec: watching a run does not change it."""
        describe = getattr(self.inner, "spec", None)
        return describe() if callable(describe) else None

    # torquelab.sim.Watcher: the compiled loop runs ``watched_law`` compiled, in pieces between report times,
    # and calls report() / stopped() where controller() would act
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

    def observe(self, t: float, q) -> None:
        """Pass a copy of the joint positions at a reporting sample to ``observe`` (nothing without one)."""
        if self._observe is not None:
            self._observe(float(t), np.array(q, dtype=float))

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
        if self._progress is not None and t >= self._next:
            self.observe(t, q)
        self.report(t)
        return self.inner.controller(t, q, qd, ref, z)
