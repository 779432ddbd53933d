"""The Result of a simulation: samples, typed status, saturation, the run's spec; save and load."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any

import numpy as np

from .._io import atomic_write
from .._validation import check_finite_scalar

__all__ = ["Result", "STATUS"]

_ARRAYS = ("t", "q", "qd", "u", "u_commanded", "z")
_FORMAT = "torquelab.Result/2"
_MAX_HEADER = 50_000_000  # bytes of JSON header accepted by load (a spec is a few kB)
# rad (or m): the narrowest settling band, so that a joint that never moves is not judged by round-off
# (float64 states of metre-sized arms carry ~1e-15; integrator error at the default tolerances ~1e-10)
_SETTLE_FLOOR = 1e-9

#: ``Result.status`` codes (as ``OdeResult.status``): what ended the run.
STATUS = {
    0: "reached t_final",
    1: "blow-up: the state became non-finite or a joint speed passed max_speed",
    2: "the controller returned a non-finite output",
    3: "the reference returned a non-finite value",
    4: "the solver failed or ran out of its evaluation budget (continuous mode)",
    5: "interrupted (Ctrl-C): the samples simulated until then",
    6: "the controller raised an exception (sampled runs): the samples before it are kept",
}


_LIMIT_KINDS = ("voltage", "current", "torque", "effort", "none")


def _rebuild(values: dict[str, Any]) -> "Result":
    return Result(**values)


def _readonly(value: Any, dtype=np.float64) -> np.ndarray:
    arr = np.array(value, dtype=dtype)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class Result:
    """What :func:`torquelab.simulate` computed, and how to run it again.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times [s]. In sampled-data mode these are the control instants
        k * control_period.
    q, qd : ndarray, shape (T, n)
        Joint positions and velocities at ``t``.
    u : ndarray, shape (T, n)
        Torque applied to the plant from ``t[k]`` (held until ``t[k+1]`` in
        sampled-data mode), after the plant's limits.
    u_commanded : ndarray, shape (T, n)
        What the controller asked for, before the limits (for a law that
        commands voltages: the torque its voltages would give unclipped).
    z : ndarray, shape (T, n_z)
        Controller state.
    reference : mapping of str to ndarray
        The reference at ``t``, one array per field of its kind (see
        ``torquelab.trajectory.reference_fields``): ``"q", "qd", "qdd"`` of
        shape (T, n) for a joint reference.
    success : bool
        False when the run stopped early; ``status`` says why.
    message : str
        What happened, and when; for a run that saturated, which joints were
        at which limit for how long.
    status : int
        0 reached t_final; 1 blow-up; 2 controller output non-finite;
        3 reference non-finite; 4 solver failure; 5 interrupted (see ``STATUS``).
    mode : {"sampled", "continuous"}
    control_period : float or None
        T [s] in sampled-data mode.
    substeps : int or None
        RK4 steps per control period in sampled-data mode.
    nfev : int
        Evaluations of the plant's forward dynamics.
    input : {"torque", "voltage"}
        What the controller commanded.
    reference_kind : {"joint", "task"}
    joint_names : tuple of str
        The plant's joint names (columns of :meth:`to_pandas`).
    voltage_gain : ndarray, shape (n,), or None
        ``r K_m / R`` of the plant's actuators (None: no actuators).
    torque_limits : ndarray, shape (n,)
        The plant's bound on |u| [N m] (inf where none).
    limit_kinds : tuple of str
        Which limit that is per joint: ``"voltage"``, ``"current"``,
        ``"torque"``, ``"effort"`` or ``"none"``.
    velocity_limits : ndarray, shape (n,)
        The plant's joint speed limits (inf where none); see
        :attr:`velocity_exceeded`.
    state_names : tuple of str
        A name per column of ``z``: the law's ``state_names`` (e.g.
        ``"theta_hat[m_joint2]"`` for an adaptive estimate), else
        ``"z0", "z1", ...``; the ``z`` columns of :meth:`to_pandas`.
    task_frame : str or None
        A task-space run: the frame its law controlled (None for a joint run).
    pose : ndarray, shape (T, 4, 4), or None
        A task-space run: that frame's actual pose at ``t`` (from q, with the
        plant's kinematics); the desired one is :attr:`pose_des`.
    sigma_min : ndarray, shape (T,), or None
        A task-space run: the smallest singular value of the frame's
        geometric Jacobian (its task rows) at ``t``; see
        :attr:`smallest_singular_value`.
    q_motor, qd_motor : ndarray, shape (T, n), or None
        A flexible-joint plant's run (:meth:`Robot.with_elasticity`): the
        motor positions and velocities at ``t`` (``q``, ``qd`` are the
        links'); None for a rigid plant.
    path : {"general", "fast"}
        Which loop ran: ``"fast"`` for the compiled loop a sampled-data run of
        a built-in law, reference and 1-dof revolute/prismatic robot takes by
        itself (equal to the general loop to round-off), else ``"general"``.
    spec : dict or None
        The run's specification (robot, controller, reference, options) in
        JSON form, from which :meth:`rerun` and ``torquelab.sim.from_spec``
        rebuild it; None where a part cannot be described (a user's own
        controller or reference, a robot built from a bare Pinocchio model).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    u: np.ndarray
    u_commanded: np.ndarray
    z: np.ndarray
    reference: Mapping[str, np.ndarray]
    success: bool
    message: str
    status: int = 0
    mode: str = "sampled"
    control_period: float | None = None
    substeps: int | None = None
    nfev: int = 0
    input: str = "torque"
    reference_kind: str = "joint"
    joint_names: tuple[str, ...] = ()
    voltage_gain: np.ndarray | None = None
    torque_limits: np.ndarray | None = None
    limit_kinds: tuple[str, ...] = ()
    velocity_limits: np.ndarray | None = None
    state_names: tuple[str, ...] = ()
    task_frame: str | None = None
    pose: np.ndarray | None = field(default=None, repr=False)
    sigma_min: np.ndarray | None = field(default=None, repr=False)
    q_motor: np.ndarray | None = field(default=None, repr=False)
    qd_motor: np.ndarray | None = field(default=None, repr=False)
    path: str = "general"
    spec: dict[str, Any] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        # a Result is a record of what happened: its own read-only copies
        set_ = object.__setattr__
        for name in _ARRAYS:
            try:
                set_(self, name, _readonly(getattr(self, name)))
            except (TypeError, ValueError):
                raise ValueError(f"{name}: expected an array of real numbers") from None
        if self.q.ndim != 2 or self.q.shape[1] < 1:
            raise ValueError(f"q: expected shape (T, n) with n >= 1, got {self.q.shape}")
        K, n = self.q.shape
        if not isinstance(self.reference, Mapping):
            raise ValueError(f"reference: expected a mapping of field name to array, got {type(self.reference).__name__}")
        set_(self, "reference", MappingProxyType({str(k): _readonly(v) for k, v in self.reference.items()}))
        for name, kinds in (("success", (bool, np.bool_)), ("message", (str,))):
            if not isinstance(getattr(self, name), kinds):
                raise ValueError(f"{name}: expected a {kinds[0].__name__}, got {getattr(self, name)!r:.40}")
        set_(self, "success", bool(self.success))
        if isinstance(self.status, bool) or self.status not in STATUS:
            raise ValueError(f"status: expected one of {sorted(STATUS)}, got {self.status!r:.40}")
        if self.success != (self.status == 0):
            raise ValueError(f"success, status: success={self.success} does not go with status {self.status} "
                             f"({STATUS[self.status]})")
        for name, options in (("mode", ("sampled", "continuous")), ("input", ("torque", "voltage")),
                              ("reference_kind", ("joint", "task"))):
            if getattr(self, name) not in options:
                raise ValueError(f"{name}: expected one of {list(options)}, got {getattr(self, name)!r:.40}")
        if self.control_period is not None and not (isinstance(self.control_period, (int, float))
                                                    and not isinstance(self.control_period, bool)
                                                    and math.isfinite(self.control_period) and self.control_period > 0):
            raise ValueError(f"control_period: expected a finite number > 0 or None, got {self.control_period!r:.40}")
        for name, low in (("nfev", 0), ("substeps", 1)):
            value = getattr(self, name)
            if value is None and name == "substeps":
                continue
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise ValueError(f"{name}: expected an int >= {low}, got {value!r:.40}")
        if self.spec is not None and not isinstance(self.spec, Mapping):
            raise ValueError(f"spec: expected a mapping or None, got {type(self.spec).__name__}")
        set_(self, "joint_names", tuple(self.joint_names) or tuple(f"joint{i + 1}" for i in range(n)))
        set_(self, "torque_limits", _readonly(np.full(n, np.inf) if self.torque_limits is None else self.torque_limits))
        set_(self, "velocity_limits", _readonly(np.full(n, np.inf) if self.velocity_limits is None else self.velocity_limits))
        set_(self, "limit_kinds", tuple(self.limit_kinds) or ("none",) * n)
        n_z = self.z.shape[1] if self.z.ndim == 2 else 0
        set_(self, "state_names", tuple(str(x) for x in self.state_names) or tuple(f"z{i}" for i in range(n_z)))
        if len(self.state_names) != n_z:
            raise ValueError(f"state_names: expected {n_z} names (one per column of z), got {len(self.state_names)}")
        if self.path not in ("general", "fast"):
            raise ValueError(f"path: expected 'general' or 'fast', got {self.path!r:.40}")
        if self.voltage_gain is not None:
            set_(self, "voltage_gain", _readonly(self.voltage_gain))
            if self.voltage_gain.shape != (n,) or not np.all(np.isfinite(self.voltage_gain) & (self.voltage_gain != 0)):
                raise ValueError(f"voltage_gain: expected {n} finite nonzero numbers, got {self.voltage_gain.tolist()}")
        for name in ("torque_limits", "velocity_limits"):
            arr = getattr(self, name)
            if arr.shape != (n,) or np.any(np.isnan(arr)) or np.any(arr <= 0):
                raise ValueError(f"{name}: expected {n} numbers > 0 (inf for none), got {arr.tolist()}")
        unknown = sorted(set(self.limit_kinds) - set(_LIMIT_KINDS))
        if unknown:
            raise ValueError(f"limit_kinds: expected entries from {list(_LIMIT_KINDS)}, got {unknown}")
        for name in ("t",):
            if getattr(self, name).shape != (K,):
                raise ValueError(f"{name}: expected shape ({K},), got {getattr(self, name).shape}")
        for name in ("qd", "u", "u_commanded"):
            if getattr(self, name).shape != (K, n):
                raise ValueError(f"{name}: expected shape ({K}, {n}), got {getattr(self, name).shape}")
        if self.z.ndim != 2 or self.z.shape[0] != K:
            raise ValueError(f"z: expected shape ({K}, n_z), got {self.z.shape}")
        from ..trajectory import reference_fields

        expected = dict(reference_fields(self.reference_kind, n))
        for key, arr in self.reference.items():
            if key not in expected or arr.shape != (K, *expected[key]):
                raise ValueError(f"reference[{key!r}]: expected one of {sorted(expected)} with shape "
                                 f"({K}, ...{expected.get(key, '')}), got shape {arr.shape}")
        if self.task_frame is not None or self.pose is not None or self.sigma_min is not None:
            if not isinstance(self.task_frame, str) or self.pose is None or self.sigma_min is None:
                raise ValueError("task_frame, pose, sigma_min: a task-space run has all three, a joint run none")
            set_(self, "pose", _readonly(self.pose))
            set_(self, "sigma_min", _readonly(self.sigma_min))
            if self.pose.shape != (K, 4, 4) or self.sigma_min.shape != (K,):
                raise ValueError(f"pose, sigma_min: expected shapes ({K}, 4, 4) and ({K},), got "
                                 f"{self.pose.shape} and {self.sigma_min.shape}")
        if (self.q_motor is None) != (self.qd_motor is None):
            raise ValueError("q_motor, qd_motor: a flexible-joint run has both, a rigid one neither")
        for name in ("q_motor", "qd_motor"):
            if getattr(self, name) is not None:
                try:
                    set_(self, name, _readonly(getattr(self, name)))
                except (TypeError, ValueError):
                    raise ValueError(f"{name}: expected an array of real numbers") from None
                if getattr(self, name).shape != (K, n):
                    raise ValueError(f"{name}: expected shape ({K}, {n}), got {getattr(self, name).shape}")
        for name in ("joint_names", "limit_kinds"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"{name}: expected {n} entries, got {len(getattr(self, name))}")

    def __reduce__(self):
        # through the constructor, so an unpickled Result is checked and read-only like any other
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values["reference"] = dict(self.reference)
        return (_rebuild, (values,))

    # ----------------------------------------------------------- the reference
    def _joint_reference(self, key: str) -> np.ndarray:
        if self.reference_kind != "joint" or key not in self.reference:
            raise ValueError(f"{key}_des: this run tracked a {self.reference_kind!r} reference; see result.reference")
        return self.reference[key]

    @property
    def q_des(self) -> np.ndarray:
        """Desired joint positions, shape (T, n) (joint references)."""
        return self._joint_reference("q")

    @property
    def qd_des(self) -> np.ndarray:
        """Desired joint velocities, shape (T, n) (joint references)."""
        return self._joint_reference("qd")

    @property
    def qdd_des(self) -> np.ndarray:
        """Desired joint accelerations, shape (T, n) (joint references)."""
        return self._joint_reference("qdd")

    # ----------------------------------------------------------- task space
    def _task(self, what: str) -> None:
        if self.task_frame is None:
            raise ValueError(f"{what}: this run tracked a {self.reference_kind!r} reference with a joint-space law")

    @property
    def pose_des(self) -> np.ndarray:
        """Desired pose of :attr:`task_frame`, shape (T, 4, 4) (task-space runs)."""
        self._task("pose_des")
        return self.reference["pose"]

    @property
    def position_error(self) -> np.ndarray:
        """|p - p_des| of :attr:`task_frame`, shape (T,) [m] (task-space runs)."""
        self._task("position_error")
        return np.linalg.norm(self.pose[:, :3, 3] - self.pose_des[:, :3, 3], axis=1)

    @property
    def orientation_error(self) -> np.ndarray:
        """Angle of the relative rotation R_des' R, shape (T,) [rad], in [0, pi] (task-space runs)."""
        from ._task import relative_angles

        self._task("orientation_error")
        return relative_angles(self.pose_des[:, :3, :3], self.pose[:, :3, :3])

    @property
    def smallest_singular_value(self) -> float:
        """The least of :attr:`sigma_min` over the run (task-space runs; nan if no sample is finite)."""
        self._task("smallest_singular_value")
        finite = self.sigma_min[np.isfinite(self.sigma_min)]
        return float(finite.min()) if finite.size else math.nan

    @property
    def smallest_singular_value_at(self) -> float:
        """When :attr:`smallest_singular_value` occurred [s] (task-space runs)."""
        self._task("smallest_singular_value_at")
        if not np.isfinite(self.sigma_min).any():
            return math.nan
        return float(self.t[int(np.argmin(np.where(np.isfinite(self.sigma_min), self.sigma_min, np.inf)))])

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

    def settling_time(self, tolerance: float = 0.02) -> np.ndarray:
        """Time after which each joint's error stays within its settling band around its final value.

        The band of joint i is ``max(tolerance * max_t |e_i(t) - e_i(end)|, 1e-9)``:
        a fraction of the largest distance of the error from where it ends. For
        a step that is the classic "2 % of the move" (the distance is largest at
        the start); for a joint given no move of its own, pushed about by the
        others, it is 2 % of how far it was pushed (a band relative to its own
        move of ~0 would be round-off, and the joint would "settle" only at the
        end of the run). A joint whose error never leaves the band (it never
        moves) settles at 0 s. One still ringing at the end settles only in its
        last samples (the band is about its last value); ``nan`` where the
        error is not finite or is outside the band at the last sample.

        Parameters
        ----------
        tolerance : float
            Fraction, > 0 (default 2 %).

        Returns
        -------
        ndarray, shape (n,) [s]
            Measured from ``t[0]``.
        """
        tolerance = check_finite_scalar(tolerance, "tolerance", positive=True)
        t, e = self.t, self.error
        final = e[-1]
        with np.errstate(invalid="ignore"):  # a blown-up run's inf - inf: that joint gets nan below
            distance = np.abs(e - final)
            band = np.maximum(tolerance * distance.max(axis=0), _SETTLE_FLOOR)
        out = np.empty(e.shape[1])
        for i in range(e.shape[1]):
            with np.errstate(invalid="ignore"):
                outside = np.nonzero(distance[:, i] > band[i])[0]
            if not np.all(np.isfinite(e[:, i])):
                out[i] = np.nan
            elif outside.size == 0:
                out[i] = 0.0
            elif outside[-1] == len(t) - 1:
                out[i] = np.nan
            else:
                out[i] = t[outside[-1] + 1] - t[0]
        return out

    # ----------------------------------------------------------- controller state
    @property
    def theta_hat_names(self) -> tuple[str, ...]:
        """Names of the parameters an adaptive law estimated (``theta_hat[<name>]`` states), in order."""
        return tuple(x[len("theta_hat["):-1] for x in self.state_names if x.startswith("theta_hat[") and x.endswith("]"))

    @property
    def theta_hat(self) -> np.ndarray:
        """The adaptive law's parameter estimate over time, shape (T, p): its ``theta_hat[...]`` states.

        Columns named by :attr:`theta_hat_names`. Raises ``ValueError`` when
        the law estimated nothing.
        """
        cols = [i for i, x in enumerate(self.state_names) if x.startswith("theta_hat[") and x.endswith("]")]
        if not cols:
            raise ValueError("theta_hat: this run's controller has no parameter estimate (no theta_hat[...] states)")
        return self.z[:, cols]

    # ----------------------------------------------------------- limits
    @property
    def saturated(self) -> np.ndarray:
        """Shape (T, n) bool: the plant's limits clipped joint i's command at sample k."""
        with np.errstate(invalid="ignore"):
            return (self.u != self.u_commanded) & np.isfinite(self.u)

    @property
    def saturation_fraction(self) -> np.ndarray:
        """Fraction of the samples at which each joint was at its limit, shape (n,)."""
        return self.saturated.mean(axis=0) if len(self.t) else np.zeros(self.n)

    @property
    def velocity_exceeded(self) -> np.ndarray:
        """Shape (n,) bool: |qd_i| went past the plant's velocity limit at some sample."""
        return np.any(np.abs(self.qd) > self.velocity_limits, axis=0)

    @property
    def velocity_exceeded_at(self) -> np.ndarray:
        """First sample time at which |qd_i| passed its velocity limit, shape (n,) [s] (nan: never)."""
        over = np.abs(self.qd) > self.velocity_limits
        first = np.argmax(over, axis=0)
        return np.where(over.any(axis=0), self.t[first], np.nan)

    # ----------------------------------------------------------- voltages
    def _voltage_gain(self, what: str) -> np.ndarray:
        if self.voltage_gain is None:
            raise ValueError(f"{what}: the plant of this run has no actuators, so there are no motor voltages")
        return self.voltage_gain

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

    # ----------------------------------------------------------- running again
    def rerun(self) -> "Result":
        """Run the same simulation again from :attr:`spec` (robot, law, reference, options).

        Returns
        -------
        Result
            Bit-identical to this one for a deterministic run.
        """
        from ._spec import from_spec
        from ._simulate import simulate

        if self.spec is None:
            raise ValueError("spec: this run cannot be rebuilt (a user's own controller, reference or robot model)")
        return simulate(**from_spec(self.spec))

    # ----------------------------------------------------------- I/O
    def _header(self) -> dict[str, Any]:
        return {
            "format": _FORMAT, "success": self.success, "message": self.message, "status": self.status,
            "mode": self.mode, "control_period": self.control_period, "substeps": self.substeps,
            "nfev": self.nfev, "input": self.input, "reference_kind": self.reference_kind,
            "joint_names": list(self.joint_names), "limit_kinds": list(self.limit_kinds),
            "voltage_gain": None if self.voltage_gain is None else self.voltage_gain.tolist(),
            "torque_limits": [None if math.isinf(x) else x for x in self.torque_limits.tolist()],
            "velocity_limits": [None if math.isinf(x) else x for x in self.velocity_limits.tolist()],
            "reference_fields": sorted(self.reference), "spec": self.spec,
            "state_names": list(self.state_names), "task_frame": self.task_frame, "path": self.path,
            "flexible": self.q_motor is not None,
            "shape": [len(self.t), self.n, self.z.shape[1]],
        }

    def save(self, path: str | os.PathLike) -> None:
        """Write the result to an ``.npz`` file, atomically (temp file, then rename).

        Parameters
        ----------
        path : str or path-like
            Target file; ``.npz`` is not appended.
        """
        try:
            header_text = json.dumps(self._header(), allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"spec: expected JSON-serialisable values ({exc})") from None
        arrays = {k: getattr(self, k) for k in _ARRAYS}
        arrays.update({f"ref_{k}": v for k, v in self.reference.items()})
        if self.task_frame is not None:
            arrays.update(pose=self.pose, sigma_min=self.sigma_min)
        if self.q_motor is not None:
            arrays.update(q_motor=self.q_motor, qd_motor=self.qd_motor)
        atomic_write(path, lambda fh: np.savez(fh, header=np.array(header_text), **arrays))

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Result":
        """Read a result written by :meth:`save`.

        No pickled object is loaded, and every declared type and shape is
        checked before an array is read, so a corrupt or crafted file is a
        ``ValueError`` naming the path, never a crash or a huge allocation.

        Parameters
        ----------
        path : str or path-like
            A file written by :meth:`save`.

        Returns
        -------
        Result
        """
        from ._load import load_result

        return load_result(cls, path, _FORMAT, _ARRAYS, _MAX_HEADER)

    def to_pandas(self):
        """A pandas DataFrame indexed by t: one column per quantity and joint.

        Columns are ``<quantity>_<joint name>`` for q, qd, u, u_commanded,
        e (joint references: q_des, qd_des, qdd_des too), V and V_commanded
        (plants with actuators), q_motor and qd_motor (flexible-joint plants), then the controller state, one column per
        entry of :attr:`state_names` (``z0, z1, ...`` unless the law names them).

        Returns
        -------
        pandas.DataFrame
        """
        import pandas as pd

        columns: dict[str, np.ndarray] = {}
        blocks = [("q", self.q), ("qd", self.qd), ("u", self.u), ("u_commanded", self.u_commanded)]
        if self.reference_kind == "joint":
            blocks += [("q_des", self.q_des), ("qd_des", self.qd_des), ("qdd_des", self.qdd_des), ("e", self.error)]
        if self.voltage_gain is not None:
            blocks += [("V", self.V), ("V_commanded", self.V_commanded)]
        if self.q_motor is not None:
            blocks += [("q_motor", self.q_motor), ("qd_motor", self.qd_motor)]
        for label, arr in blocks:
            for i, joint in enumerate(self.joint_names):
                columns[f"{label}_{joint}"] = arr[:, i]
        for i, name in enumerate(self.state_names):
            columns[name] = self.z[:, i]
        return pd.DataFrame(columns, index=pd.Index(self.t, name="t"))

    def view3d(self, robot=None, **options):
        """The arm along this run in 3-D, animated (shown by Jupyter); see :func:`torquelab.plot.view3d`.

        Parameters
        ----------
        robot : Robot, optional
            The plant (default: rebuilt from :attr:`spec`).
        **options : keyword arguments
            :func:`torquelab.plot.view3d`'s keyword options.

        Returns
        -------
        torquelab.plot.View3D
        """
        from ..plot import view3d

        return view3d(self, robot, **options)

    def _repr_html_(self) -> str:
        """A short HTML summary for Jupyter: status, size, error and saturation per joint."""
        from html import escape

        status = "ok" if self.success else f"FAILED (status {self.status})"
        rows = []
        joint = self.reference_kind == "joint" and len(self.t) > 0
        for i, name in enumerate(self.joint_names):
            err = (f"<td>{self.max_error[i]:.3g}</td><td>{self.final_error[i]:.3g}</td>" if joint else "")
            rows.append(f"<tr><td>{escape(name)}</td>{err}<td>{100 * self.saturation_fraction[i]:.3g} %</td></tr>")
        head = "<th>joint</th>" + ("<th>max |e| [rad]</th><th>final e [rad]</th>" if joint else "") + "<th>saturated</th>"
        span = f"t = [{self.t[0]:g}, {self.t[-1]:g}] s" if len(self.t) else "no samples"
        return (f"<div><b>torquelab Result</b>: {status}, {len(self.t)} samples, n = {self.n}, {span}, "
                f"{escape(self.mode)}<br><i>{escape(self.message)}</i>"
                f"<table><tr>{head}</tr>{''.join(rows)}</table>"
                + ("<small><code>result.view3d()</code>: the arm in 3-D</small>" if self.spec is not None else "")
                + "</div>")

    def __repr__(self) -> str:
        status = "ok" if self.success else "FAILED"
        err = f"max|e|={self.max_error.max():.3g}, " if self.reference_kind == "joint" and len(self.t) else ""
        span = f"t=[{self.t[0]:g}, {self.t[-1]:g}] s, " if len(self.t) else ""
        return f"Result({status}, T={len(self.t)}, n={self.n}, {span}{err}message={self.message!r})"
