"""The words of a run's outcome, written once: every driver turns its typed status into text here.

The general loop, the compiled loop and the batch all end a run with one of
these (``Result.status`` says which: 0 reached the end, 1 blow-up, 2 a
non-finite law output), so the same run says the same thing on every path.
"""

from __future__ import annotations

import numpy as np

from ..control import output_problems
from ._loop import blow_up, nonfinite_states

__all__ = ["reached_message", "blow_up_message", "law_failure_message", "law_failure_text", "law_raised_message"]


def reached_message(K: int, T: float) -> str:
    """A run of ``K`` samples of period ``T`` that reached its end."""
    return f"reached t = {(K - 1) * T:g} s"


def blow_up_message(t: float, T: float, q: np.ndarray, v: np.ndarray, z: np.ndarray, max_speed: float,
                    names: tuple[str, ...]) -> str:
    """A blow-up in the plant step from ``t`` to ``t + T``, with what was wrong with the state after it."""
    return f"blow-up between t = {t:g} s and t = {t + T:g} s: {blow_up(q, v, z, max_speed, names)}"


def law_failure_text(u: np.ndarray, z_out: np.ndarray, z: np.ndarray, n: int, n_z: int,
                     names: tuple[str, ...]) -> str:
    """What was not finite in a law's output ``(u, z_out)`` at state ``z``."""
    return "; ".join(output_problems((u, z_out), n, n_z)) + nonfinite_states(names, z_out, z)


def law_failure_message(t: float, u: np.ndarray, z_out: np.ndarray, z: np.ndarray, n: int, n_z: int,
                        names: tuple[str, ...]) -> str:
    """A law that returned a non-finite output at ``t``."""
    return law_failure_text_message(t, law_failure_text(u, z_out, z, n, n_z, names))


def law_raised_message(t: float, exc: BaseException, controller) -> str:
    """The law ``controller`` (the watched law of a Watcher) raised ``exc`` at the sample at ``t``."""
    from ._watch import Watcher

    while isinstance(controller, Watcher):
        controller = controller.watched_law
    text = str(exc).strip().splitlines()
    return (f"controller {type(controller).__name__} raised {type(exc).__name__} at t = {t:g} s: "
            f"{text[0] if text else ''}")[:1000]


def law_failure_text_message(t: float, text: str) -> str:
    """The message of a non-finite law output at ``t`` whose problems are ``text``."""
    return f"controller returned a non-finite output at t = {t:g} s ({text})"
