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
        from ..plot._view3d_scene import robot_parts

        self.path = os.path.join(folder, LIVE_FILE)
        self._built = built
        self._period = float(period_s)
        self._clock = clock
        self._start = clock()
        self._last_write = -np.inf
        self._t: list[float] = []
        self._q: list[np.ndarray] = []
        self.parts, note = robot_parts(built.plant)
        self.notes = [note] if note else []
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
            self._t = [float(x) for x in result.t]
            self._q = list(np.asarray(result.q))
        if self._t:
            self.write(running=False)

    def write(self, *, running: bool) -> None:
        """Write the page of the samples so far.

        Parameters
        ----------
        running : bool
            The run goes on: the page reloads itself.
        """
        from .._io import atomic_write
        from ..plot._view3d import _Builder, view3d_page
        from ..plot._view3d_scene import frame_indices, poses_at

        t = np.array(self._t)
        q = np.array(self._q)
        idx = frame_indices(t)
        t, q = t[idx], q[idx]
        if not np.all(np.isfinite(q), axis=1).any():
            return
        ref = [self._built.reference(float(s)) for s in t]
        q_des = np.array([r.q for r in ref]) if hasattr(ref[0], "q") else None
        target = np.array([r.pose for r in ref]) if q_des is None else None
        frame = getattr(self._built.controller, "frame", None) if q_des is None else None
        frames = poses_at(self._built.plant, t, q, q_des=q_des, target=target,
                          frame=frame if isinstance(frame, str) else None)
        builder = _Builder()
        info = builder.add_run("run0", frames, self.parts, offset=np.zeros(3), opacity=1.0)
        duration = float(self._built.options["t_final"])
        rtf = self.real_time_factor
        status = (f"live: t = {t[-1]:.3g} of {duration:g} s simulated, real-time factor {rtf:.3g}" if running else
                  f"the run ended at t = {t[-1]:.3g} s (real-time factor {rtf:.3g})")
        page = view3d_page(builder.packed(), [{"label": self._built.label, **info}], self.notes + [status],
                           builder.duration, float(t[0]), f"{self._built.label}: live",
                           live=running)
        data = page.encode("utf-8")
        atomic_write(self.path, lambda fh: fh.write(data))
        self._last_write = self._clock()
        self.writes += 1
