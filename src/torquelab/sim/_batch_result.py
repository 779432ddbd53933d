"""The result of :func:`torquelab.sim.simulate_batch`: N rollouts with a leading rollout axis."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any

import numpy as np

from .._spec import jsonable
from ._result import Result

__all__ = ["BatchResult", "Rollout"]


@dataclass(frozen=True, eq=False)
class Rollout:
    """What rollout i's Result says about its plant and law, and what its run spec is made of.

    ``template`` is the spec of the rollout's (plant, law, reference), shared
    by the rollouts that run them (a spec costs ~1 ms to describe: once per
    distinct triple, not per rollout); :attr:`spec` puts this rollout's
    options into a fresh copy of it.
    """

    input: str
    voltage_gain: np.ndarray | None
    torque_limits: np.ndarray
    limit_kinds: tuple[str, ...]
    velocity_limits: np.ndarray
    joint_names: tuple[str, ...]
    state_names: tuple[str, ...]
    template: dict[str, Any] | None = field(repr=False)
    options: dict[str, Any] = field(repr=False)

    @classmethod
    def of(cls, s, q0, qd0, options, template) -> "Rollout":
        p = s.plant
        return cls(s.output, p.voltage_gain, p.torque_limits, p.torque_limit_kinds, p.velocity_limits,
                   p.joint_names, s.state_names, template, {**options, "q0": q0, "qd0": qd0})

    @property
    def spec(self) -> dict[str, Any] | None:
        """The run spec of this rollout (a new dict at each call), or None where a part cannot be described."""
        if self.template is None:
            return None
        return {**copy.deepcopy(self.template), "options": jsonable(self.options)}


def _readonly(value, dtype=np.float64):
    arr = np.asarray(value, dtype=dtype)  # no copy: a batch's logs can be gigabytes
    arr.flags.writeable = False
    return arr


def _rebuild_batch(values: dict[str, Any]) -> "BatchResult":
    return BatchResult(**values)


@dataclass(frozen=True, eq=False)
class BatchResult:
    """What :func:`simulate_batch` computed: N rollouts on one time grid, a leading rollout axis.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Kept sample times [s] (every control instant, every ``decimate``-th,
        or none for ``keep="metrics"``).
    q, qd, u, u_commanded : ndarray, shape (N, T, n), or None
        As in :class:`Result`, per rollout; rows after a rollout's last kept
        sample (``n_kept[i]``) are NaN. None with ``keep="metrics"``.
    z : ndarray, shape (N, T, n_z), or None
        Controller states.
    reference : mapping of str to ndarray (N, T, n), or None
        ``"q", "qd", "qdd"``: each rollout's joint reference at ``t``.
    n_samples : ndarray, shape (N,), int
        Control instants each rollout simulated (fewer than the grid's when it failed).
    n_kept : ndarray, shape (N,), int
        Rows of the sample arrays that hold rollout i's samples.
    success : ndarray, shape (N,), bool
    status : ndarray, shape (N,), int
        As ``Result.status`` (0 reached t_final, 1 blow-up, 2 non-finite command).
    message : tuple of str
        Per rollout, worded as ``simulate`` words it.
    rms_error, max_error : ndarray, shape (N, n)
        RMS and max of ``|q - q_des|`` per joint over every simulated sample.
    saturation_fraction : ndarray, shape (N, n)
        Fraction of the simulated samples at which the limits clipped joint j's command.
    velocity_exceeded_at : ndarray, shape (N, n)
        First sample time [s] at which |qd_j| passed the plant's velocity limit (nan: never).
    q_final, qd_final, z_final : ndarray, shape (N, n), (N, n), (N, n_z)
        The state where each rollout stopped (after its last step).
    nfev : ndarray, shape (N,), int
        Forward-dynamics evaluations per rollout.
    keep : {"all", "decimate", "metrics"}
    decimate : int or None
    control_period : float
        T [s].
    substeps : int
    rollouts : tuple of Rollout
        Per rollout, what its Result says about the plant and law (input,
        limits, joint and state names) and its run spec.
    """

    t: np.ndarray
    n_samples: np.ndarray
    n_kept: np.ndarray
    success: np.ndarray
    status: np.ndarray
    message: tuple[str, ...]
    rms_error: np.ndarray
    max_error: np.ndarray
    saturation_fraction: np.ndarray
    velocity_exceeded_at: np.ndarray
    q_final: np.ndarray
    qd_final: np.ndarray
    z_final: np.ndarray
    nfev: np.ndarray
    keep: str
    decimate: int | None
    control_period: float
    substeps: int
    rollouts: tuple[Rollout, ...] = field(repr=False)
    q: np.ndarray | None = field(default=None, repr=False)
    qd: np.ndarray | None = field(default=None, repr=False)
    u: np.ndarray | None = field(default=None, repr=False)
    u_commanded: np.ndarray | None = field(default=None, repr=False)
    z: np.ndarray | None = field(default=None, repr=False)
    reference: Any = field(default=None, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("t", "rms_error", "max_error", "saturation_fraction", "velocity_exceeded_at", "q_final",
                     "qd_final", "z_final", "q", "qd", "u", "u_commanded", "z"):
            if getattr(self, name) is not None:
                set_(self, name, _readonly(getattr(self, name)))
        for name in ("n_samples", "n_kept", "status", "nfev"):
            set_(self, name, _readonly(getattr(self, name), np.int64))
        set_(self, "success", _readonly(self.success, bool))
        if self.reference is not None:
            set_(self, "reference", MappingProxyType({k: _readonly(v) for k, v in self.reference.items()}))

    def __reduce__(self):
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        if self.reference is not None:
            values["reference"] = dict(self.reference)
        return (_rebuild_batch, (values,))

    def __len__(self) -> int:
        return len(self.status)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.rms_error.shape[1]

    @property
    def saturated(self) -> np.ndarray:
        """Shape (N, T, n) bool: the limits clipped joint j's command at kept sample k of rollout i."""
        self._samples("saturated")
        with np.errstate(invalid="ignore"):
            return (self.u != self.u_commanded) & np.isfinite(self.u)

    @property
    def specs(self) -> tuple[dict[str, Any] | None, ...]:
        """Each rollout's run spec: ``torquelab.simulate(**torquelab.sim.from_spec(batch.specs[i]))`` reruns it."""
        return tuple(r.spec for r in self.rollouts)

    def _samples(self, what: str) -> None:
        if self.keep == "metrics":
            raise ValueError(f"{what}: this batch kept only per-rollout metrics (keep='metrics'); "
                             "run again with keep='all' or 'decimate', or rerun a rollout with "
                             "torquelab.simulate(**torquelab.sim.from_spec(batch.specs[i]))")

    def __iter__(self):
        return (self[i] for i in range(len(self)))

    def __getitem__(self, i: Any) -> Result:
        """Rollout ``i`` as a :class:`Result` (its kept samples; for ``keep="decimate"`` every k-th one).

        Parameters
        ----------
        i : int
            Rollout index, ``-N <= i < N``.

        Returns
        -------
        Result
            With ``path="fast"``; equal to ``simulate`` of that rollout for ``keep="all"``.
        """
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
            raise TypeError(f"i: expected an int rollout index, got {type(i).__name__}")
        N = len(self)
        if not -N <= i < N:
            raise IndexError(f"i: rollout {i} is out of range for a batch of {N}")
        i = int(i) % N
        self._samples(f"batch[{i}]")
        r, k = self.rollouts[i], int(self.n_kept[i])
        return Result(
            t=self.t[:k], q=self.q[i, :k], qd=self.qd[i, :k], u=self.u[i, :k], u_commanded=self.u_commanded[i, :k],
            z=self.z[i, :k], reference={name: arr[i, :k] for name, arr in self.reference.items()},
            success=bool(self.success[i]), message=self.message[i], status=int(self.status[i]), mode="sampled",
            control_period=self.control_period, substeps=self.substeps, nfev=int(self.nfev[i]), input=r.input,
            reference_kind="joint", joint_names=r.joint_names, voltage_gain=r.voltage_gain,
            torque_limits=r.torque_limits, limit_kinds=r.limit_kinds, velocity_limits=r.velocity_limits,
            state_names=r.state_names, path="fast", spec=r.spec)

    def __repr__(self) -> str:
        ok = int(self.success.sum())
        return (f"BatchResult(N={len(self)}, n={self.n}, keep={self.keep!r}, T={len(self.t)}, "
                f"{ok} of {len(self)} reached t_final)")
