"""``torquelab run --live``: the arm in 3-D as it simulates, in a page the browser reloads.

How it streams: no server. The run's monitor hands the joint positions at
each progress report (200 a run) to :class:`LiveView`, which rewrites
``live.html`` in the output folder (atomically) at most once per
``period_s`` of wall time: the 3-D view of the run so far, the arm at its
latest sample, with the simulated time and the real-time factor (simulated
seconds per wall-clock second) in its bar. While the run goes on the page
reloads itself every second (``<meta http-equiv="refresh">``), keeping the
camera where the user turned it; the last write, when the run ends, does not
reload. A meshcat server (zmq and a web socket) would stream without
reloads, but it is a second process, two ports and a connection to lose;
a file is what every machine (a headless one included) can do.
"""

from __future__ import annotations

import os
import time
from typing import Callable

import numpy as np

__all__ = ["LIVE_FILE", "LiveView"]

LIVE_FILE = "live.html"
_PERIOD_S = 1.0  # wall-clock seconds between rewrites of the page (its reload period too)


class LiveView:
    """The live page of one run: :meth:`observe` is the monitor's ``observe(t, q)``; :meth:`close` at the end.

    Parameters
    ----------
    folder : str
        Where ``live.html`` goes (the run's output folder).
    built : Built
        The experiment that runs (its plant, reference, duration).
    period_s : float
        Wall-clock seconds between rewrites, > 0.
    clock : callable
        ``clock()`` -> seconds (default ``time.monotonic``; a test passes its own).
    """

    def __init__(self, folder: str, built, *, period_s: float = _PERIOD_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        from ..plot import arm_parts

        self.path = os.path.join(folder, LIVE_FILE)
        self._built = built
        self._period = float(period_s)
        self._clock = clock
        self._start = clock()
        self._last_write = -np.inf
        self._t: list[float] = []
        self._q: list[np.ndarray] = []
        self.parts = arm_parts(built.plant)
        self.writes = 0

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second so far (nan before the first sample)."""
        wall = self._clock() - self._start
        return self._t[-1] / wall if self._t and wall > 0 else float("nan")

    def observe(self, t: float, q: np.ndarray) -> None:
        """Keep the sample; rewrite the page when ``period_s`` has passed since the last write.

        Parameters
        ----------
        t : float
            [s].
        q : ndarray, shape (n,)
        """
        if self._t and t <= self._t[-1]:
            return  # a continuous run's solver steps back: keep the samples in time order
        self._t.append(float(t))
        self._q.append(np.array(q, dtype=float))
        if self._clock() - self._last_write >= self._period:
            self.write(running=True)

    def close(self, result=None) -> None:
        """The last write, which does not reload: the whole run when its Result is given.

        Parameters
        ----------
        result : Result, optional
        """
        if result is not None and len(result.t):
            self.write(running=False, result=result)
        elif self._t:
            self.write(running=False)

    def write(self, *, running: bool, result=None) -> None:
        """Write the page of the samples so far (or of the whole ``result``).

        Parameters
        ----------
        running : bool
            The run goes on: the page reloads itself.
        result : Result, optional
            The finished run (its own reference samples are drawn).
        """
        from .._io import atomic_write
        from ..plot import view3d_samples

        if result is not None:
            t, q = result.t, result.q
            q_des = result.q_des if result.reference_kind == "joint" else None
            target = result.pose_des if q_des is None else None
            frame = result.task_frame
        else:  # the samples of the progress reports (about 200 a run): the reference evaluated at them
            t, q = np.array(self._t), np.array(self._q)
            ref = [self._built.reference(float(s)) for s in t]
            q_des = np.array([r.q for r in ref]) if hasattr(ref[0], "q") else None
            target = np.array([r.pose for r in ref]) if q_des is None else None
            frame = getattr(self._built.controller, "frame", None) if q_des is None else None
        if not np.all(np.isfinite(q), axis=1).any():
            return
        duration = float(self._built.options["t_final"])
        rtf = self.real_time_factor
        status = (f"live: t = {t[-1]:.3g} of {duration:g} s simulated, real-time factor {rtf:.3g}" if running else
                  f"the run ended at t = {t[-1]:.3g} s (real-time factor {rtf:.3g})")
        view = view3d_samples(self._built.plant, t, q, q_des=q_des, target=target,
                              frame=frame if isinstance(frame, str) else None, parts=self.parts, notes=[status],
                              live=running, title=f"{self._built.label}: live")
        page = view.html
        data = page.encode("utf-8")
        atomic_write(self.path, lambda fh: fh.write(data))
        self._last_write = self._clock()
        self.writes += 1
