"""The Result of a simulation: samples, status and error metrics; save and load."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._io import atomic_write
from .._validation import check_finite_scalar

__all__ = ["Result"]

_ARRAYS = ("t", "q", "qd", "u", "u_commanded", "z", "q_des", "qd_des", "qdd_des")
_FORMAT = "torquelab.Result/1"


@dataclass(frozen=True, eq=False)
class Result:
    """What :func:`torquelab.simulate` computed.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times [s]. In sampled-data mode these are the control instants
        k * control_period.
    q, qd : ndarray, shape (T, n)
        Joint positions and velocities at ``t``.
    u : ndarray, shape (T, n)
        Torque applied to the plant from ``t[k]`` (held until ``t[k+1]`` in
        sampled-data mode), after the plant's actuator limits.
    u_commanded : ndarray, shape (T, n)
        What the controller asked for, before the limits (for a law that
        commands voltages: the torque its voltages would give unclipped).
    z : ndarray, shape (T, n_z)
        Controller state.
    q_des, qd_des, qdd_des : ndarray, shape (T, n)
        The reference at ``t``.
    success : bool
        False when the run stopped early (blow-up, controller failure).
    message : str
        What happened, and when.
    metadata : dict
        JSON-serialisable description of the run (robot, controller, options).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    u: np.ndarray
    u_commanded: np.ndarray
    z: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray
    qdd_des: np.ndarray
    success: bool
    message: str
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # a Result is a record of what happened: its own read-only copies
        for name in _ARRAYS:
            arr = np.array(getattr(self, name), dtype=np.float64)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)

    # ----------------------------------------------------------- errors
    @property
    def n(self) -> int:
        """Number of joints."""
        return self.q.shape[1]

    @property
    def error(self) -> np.ndarray:
        """e = q - q_des, shape (T, n)."""
        return self.q - self.q_des

    @property
    def error_dot(self) -> np.ndarray:
        """edot = qd - qd_des, shape (T, n)."""
        return self.qd - self.qd_des

    @property
    def rms_error(self) -> np.ndarray:
        """Root-mean-square of e over the samples, per joint, shape (n,)."""
        return np.sqrt(np.mean(self.error**2, axis=0))

    @property
    def max_error(self) -> np.ndarray:
        """max |e| over the samples, per joint, shape (n,)."""
        return np.max(np.abs(self.error), axis=0)

    @property
    def final_error(self) -> np.ndarray:
        """e at the last sample, shape (n,)."""
        return self.error[-1].copy()

    @property
    def saturated(self) -> bool:
        """True when the plant's limits clipped the commanded torque at some sample."""
        return bool(np.any(self.u != self.u_commanded))

    def settling_time(self, tolerance: float = 0.02) -> np.ndarray:
        """Time after which |e_i| stays within ``tolerance`` of its final band, per joint.

        The band is ``tolerance * max(|e_i(0) - e_i(end)|, 1e-12)`` around the
        final error, so the measure applies whether or not the error goes to
        zero (PD under gravity settles at an offset). A joint that never moves
        settles at t[0]; one still outside the band at the end gets ``nan``.

        Parameters
        ----------
        tolerance : float
            Fraction of the initial error (default 2 %).

        Returns
        -------
        ndarray, shape (n,) [s]
        """
        tolerance = check_finite_scalar(tolerance, "tolerance", positive=True)
        e = self.error
        final = e[-1]
        band = tolerance * np.maximum(np.abs(e[0] - final), 1e-12)
        out = np.empty(self.n)
        for i in range(self.n):
            outside = np.nonzero(np.abs(e[:, i] - final[i]) > band[i])[0]
            if outside.size == 0:
                out[i] = self.t[0]
            elif outside[-1] == len(self.t) - 1:
                out[i] = np.nan
            else:
                out[i] = self.t[outside[-1] + 1]
        return out

    # ----------------------------------------------------------- voltages
    def _voltage_gain(self, what: str) -> np.ndarray:
        gain = self.metadata.get("voltage_gain")
        if gain is None:
            raise ValueError(f"{what}: the plant of this run has no actuators, so there are no motor voltages")
        return np.asarray(gain, dtype=float)

    @property
    def V(self) -> np.ndarray:
        """Motor voltages applied, shape (T, n) [V]: ``u / (r K_m / R)`` with the plant's actuators.

        After the plant's limits, so ``|V| <= V_max`` (to round-off). Raises
        ``ValueError`` when the plant has no actuators.
        """
        return self.u / self._voltage_gain("V")

    @property
    def V_commanded(self) -> np.ndarray:
        """Motor voltages commanded, shape (T, n) [V]: ``u_commanded / (r K_m / R)``.

        For a law that commands voltages (``VoltageDrive``) these are its
        voltages; for a torque law, the voltages its torques would need.
        """
        return self.u_commanded / self._voltage_gain("V_commanded")

    # ----------------------------------------------------------- I/O
    def save(self, path: str | os.PathLike) -> None:
        """Write the result to an ``.npz`` file, atomically (temp file, then rename).

        Parameters
        ----------
        path : str or path-like
            Target file; ``.npz`` is not appended.
        """
        header = {"format": _FORMAT, "success": self.success, "message": self.message, "metadata": self.metadata}
        try:
            header_text = json.dumps(header)
        except TypeError as exc:
            raise ValueError(f"metadata: expected JSON-serialisable values ({exc})") from None
        arrays = {k: getattr(self, k) for k in _ARRAYS}
        atomic_write(path, lambda fh: np.savez(fh, header=np.array(header_text), **arrays))

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Result":
        """Read a result written by :meth:`save` (no pickled objects are loaded)."""
        path = os.fspath(path)
        if not os.path.isfile(path):
            raise FileNotFoundError(f"path: no result file at {path!r}")
        try:
            with np.load(path, allow_pickle=False) as data:
                header = json.loads(str(data["header"]))
                arrays = {k: np.array(data[k], dtype=np.float64) for k in _ARRAYS}
        except (ValueError, KeyError, OSError) as exc:
            raise ValueError(f"path: {path!r} is not a torquelab result file ({exc})") from None
        if header.get("format") != _FORMAT:
            raise ValueError(f"path: expected format {_FORMAT!r}, got {header.get('format')!r}")
        return cls(**arrays, success=bool(header["success"]), message=str(header["message"]), metadata=header["metadata"])

    def to_pandas(self):
        """A pandas DataFrame indexed by t, with columns q0.., qd0.., u0.., q_des0.., e0.., z0.."""
        try:
            import pandas as pd
        except ImportError:  # pandas is optional
            raise ImportError("to_pandas needs pandas: pip install pandas") from None
        columns: dict[str, np.ndarray] = {}
        for label, arr in (("q", self.q), ("qd", self.qd), ("u", self.u), ("q_des", self.q_des),
                           ("qd_des", self.qd_des), ("e", self.error), ("z", self.z)):
            for i in range(arr.shape[1]):
                columns[f"{label}{i}"] = arr[:, i]
        return pd.DataFrame(columns, index=pd.Index(self.t, name="t"))

    def __repr__(self) -> str:
        status = "ok" if self.success else "FAILED"
        return (f"Result({status}, T={len(self.t)}, n={self.n}, t=[{self.t[0]:g}, {self.t[-1]:g}] s, "
                f"max|e|={self.max_error.max():.3g}, message={self.message!r})")
