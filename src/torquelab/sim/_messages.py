"""The words of a run's outcome, written once: every driver turns its typed status into text here.

The sampled loops (compiled and general), the batch and the continuous mode
all end a run with one of these (``Result.status`` says which: 0 reached the
end, 1 blow-up, 2 a non-finite law output, 3 a non-finite reference, 4 the
solver gave up, 5 stopped, 6 the law raised), so the same run says the same
thing on every path.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..control import output_problems

__all__ = ["blow_up", "nonfinite_states", "limit_notes", "reached_message", "blow_up_message", "law_failure_message",
           "law_failure_text", "law_raised_message",
           "law_failure_text_message", "reference_nonfinite_message", "solved_message", "gave_up_message",
           "solver_failed_message", "plant_nonfinite_message", "speed_message"]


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


def law_raised_message(t: float, exc: BaseException, controller, reference=None) -> str:
    """The law ``controller`` (the watched law of a Watcher) raised ``exc`` at the sample at ``t``, or the run's
    ``reference`` did (when given)."""
    from ._watch import Watcher

    while isinstance(controller, Watcher):
        controller = controller.watched_law
    text = str(exc).strip().splitlines()
    who = f"controller {type(controller).__name__}" if reference is None else f"reference {type(reference).__name__}"
    return (f"{who} raised {type(exc).__name__} at t = {t:g} s: "
            f"{text[0] if text else ''}")[:1000]


def law_failure_text_message(t: float, text: str) -> str:
    """The message of a non-finite law output at ``t`` whose problems are ``text``."""
    return f"controller returned a non-finite output at t = {t:g} s ({text})"


def reference_nonfinite_message(name: str, t: float) -> str:
    """The reference's field ``name`` was not finite at ``t`` (status 3)."""
    return f"the reference returned a non-finite {name} at t = {t:g} s"


def solved_message(t: float, evaluations: int) -> str:
    """A continuous-time run that reached ``t`` after ``evaluations`` derivative evaluations."""
    return f"reached t = {t:g} s ({evaluations} derivative evaluations)"


def gave_up_message(t: float, max_evaluations: int, projected: float | None = None) -> str:
    """A continuous-time run that ran out of its evaluation budget at ``t`` (status 4), or that would have
    (``projected``: the evaluations its pace so far needs)."""
    why = ("(stiff or discontinuous dynamics, e.g. Coulomb friction near rest or very light links: check the "
           "model's masses, or try the sampled-data mode)")
    if projected is not None:
        return (f"gave up at t = {t:g} s: at its pace so far the solver would need ~{projected:.2g} derivative "
                f"evaluations to reach the end, beyond max_evaluations = {max_evaluations} {why}")
    return f"gave up at t = {t:g} s after max_evaluations = {max_evaluations} derivative evaluations {why}"


def solver_failed_message(t: float, why: str) -> str:
    """The ODE solver broke down after ``t`` (status 4, or 1 when the state became non-finite)."""
    return f"integration failed after t = {t:g} s: {why}"


def plant_nonfinite_message(t: float) -> str:
    """The plant's acceleration was not finite at ``t`` (a continuous-time blow-up, status 1)."""
    return f"blow-up at t = {t:g} s: the plant's acceleration became non-finite"


def speed_message(t: float, max_speed: float) -> str:
    """A continuous-time run whose joint speed passed ``max_speed`` at ``t`` (status 1)."""
    return f"blow-up at t = {t:g} s: joint speed exceeded max_speed = {max_speed:g}"


def blow_up(q: np.ndarray, v: np.ndarray, z: np.ndarray, max_speed: float,
            names: tuple[str, ...] = ()) -> str | None:
    """What is wrong with a state after a step, or None (the cheap test passed or all is well)."""
    speed = np.abs(v).max()
    if speed <= max_speed and np.isfinite(q).all() and np.isfinite(z).all():
        return None
    if np.isfinite(speed) and np.isfinite(q).all():
        if np.isfinite(z).all():
            return f"joint speed {speed:.3g} exceeded max_speed = {max_speed:g}"
        return "the controller state became non-finite" + nonfinite_states(names, z)
    return "the state became non-finite"


def nonfinite_states(names: tuple[str, ...], *states: np.ndarray) -> str:
    """" (controller state not finite: name, ...)" for the first of ``states`` with a non-finite entry, else ""."""
    for z in states:
        bad = np.nonzero(~np.isfinite(z))[0]
        if bad.size:
            listed = ", ".join(names[i] for i in bad[:5]) + (f" and {bad.size - 5} more" if bad.size > 5 else "")
            return f" (controller state not finite: {listed})"
    return ""


def limit_notes(plant: Any, saturation_fraction: np.ndarray, velocity_exceeded_at: np.ndarray) -> list[str]:
    """The message's notes on a run's limits: saturation per joint, first velocity-limit excursion (nan: none)."""
    notes = []
    for i, frac in enumerate(saturation_fraction):
        if frac > 0:
            notes.append(f"{plant.joint_names[i]} was at its {plant.torque_limit_kinds[i]} limit "
                         f"{100 * frac:.3g} % of the time")
    for i in np.nonzero(~np.isnan(velocity_exceeded_at))[0]:
        notes.append(f"{plant.joint_names[i]} exceeded its velocity limit {plant.velocity_limits[i]:g} "
                     f"first at t = {velocity_exceeded_at[i]:g} s")
    return notes
