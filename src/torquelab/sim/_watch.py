"""The watcher protocol: progress reports and stop requests around a run's law (sim's, implemented elsewhere).

A :class:`Watcher` is a law around a law that reports progress and stops the
run on request (the experiment's monitor: a progress bar and Ctrl-C). The
sampled loops (compiled and general alike) run the watched law in pieces
between report times and call the hooks below, so a watched run ends at the
same sample on both paths; in the continuous mode it acts as a law (its
``controller`` reports and answers NaN once stopped).
"""

from __future__ import annotations

import math

__all__ = ["Watcher"]


class Watcher:
    """Hooks the compiled loop calls on a watched run (subclass with a Controller; see the module docstring)."""

    @property
    def watched_law(self):
        """The law that runs (the watcher changes nothing of it)."""
        raise NotImplementedError

    def next_report(self) -> float:
        """Simulated time [s] of the next progress report (inf: none)."""
        return math.inf

    def report(self, t: float) -> bool:
        """Report progress at the sample at ``t`` [s]; True when a stop was requested.

        Parameters
        ----------
        t : float
            Simulated time [s].
        """
        return False

    def observe(self, t: float, q) -> None:
        """The joint positions at the reporting sample, just before :meth:`report` (default: unused).

        Parameters
        ----------
        t : float
            Simulated time [s].
        q : ndarray, shape (n,)
            Joint positions at ``t`` (the loop's own buffer: copy what you keep).
        """

    def stop_requested(self) -> bool:
        """True once a stop was requested (the run ends at its next sample)."""
        return False

    def stopped(self, t: float) -> None:
        """The run answers NaN from the sample at ``t`` [s] on.

        Parameters
        ----------
        t : float
            Simulated time [s] of the stop.
        """

    def announce(self, text: str) -> None:
        """A line for the user from the simulator (that it compiles first).

        Parameters
        ----------
        text : str
            The line.
        """
