"""The memory budget of one run, written once for the parts that allocate per sample.

The simulator refuses a run whose log would need more than :data:`RUN_BYTES`
(``sim._simulate``: ``8 K (9 n + n_z + 1 + 16)`` bytes for K samples); the
tables a run draws before it starts (the sensor noise of an experiment, one
row per sample) count against the same budget, checked from the shapes before
anything is drawn.
"""

from __future__ import annotations

__all__ = ["RUN_BYTES", "log_bytes", "check_run_bytes"]

#: Bytes a run may hold for its per-sample arrays: its log and tables drawn per sample (4 GiB).
#: A 1 kHz run of a 6-joint arm logs ~0.6 MB per simulated second, so 4 GiB is ~2 hours; beyond
#: that the allocation itself (and every plot and file of the result) is the problem.
RUN_BYTES = 4 * 2**30


def log_bytes(samples: int, n: int, n_z: int) -> int:
    """Bytes of the simulator's log of ``samples`` samples (its own count, ``sim._simulate._check_memory``).

    Parameters
    ----------
    samples : int
        K, the logged samples.
    n, n_z : int
        Joints and controller states.

    Returns
    -------
    int
    """
    return 8 * samples * (9 * n + n_z + 1 + 16)


def check_run_bytes(need: int, what: str, hint: str) -> None:
    """Raise ``ValueError`` when ``need`` bytes exceed :data:`RUN_BYTES`.

    Parameters
    ----------
    need : int
        Bytes the allocation would take.
    what : str
        The start of the message: the argument and what it gives
        (``"duration: 1e+06 s at control_period = 0.001 s gives 1e+09 samples, whose ..."``).
    hint : str
        What to change.
    """
    if need > RUN_BYTES:
        raise ValueError(f"{what} would need {need / 2**30:.3g} GiB (at most {RUN_BYTES / 2**30:g} GiB); {hint}")
