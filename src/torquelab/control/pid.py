"""Independent-joint PID with an output limit and anti-windup (SHV ch. 8).

The lecture's cure for the PD offset under gravity is to "introduce integration
in each loop". With ``e = q - q_des`` and ``s = integral of e dt`` (the
controller state, integrated by the simulator)::

    u_raw = -Kp e - Ki s - Kd edot,        u = sat(u_raw) = clip(u_raw, -u_max, u_max)

At a constant setpoint the only equilibrium with a bounded integral has
``e = 0``: ``s`` settles where ``-Ki s = g(q_des)``, so the integral supplies
the gravity torque that PD alone could only get from an offset.

Anti-windup (used only when ``u_max`` is finite), for ``s_dot``:

``"back_calculation"`` (default; Astrom & Hagglund)
    ``s_dot = e + (u_raw - u) / (Ki T_t)``. While saturated the integral is
    pulled back so that ``u_raw`` tracks the limit with time constant ``T_t``
    (derivation: ``d u_raw / d s = -Ki``, so this term drives ``u_raw - u``
    to 0 at rate ``1 / T_t``). Continuous in the state, so adaptive
    integrators handle it. Default ``T_t = sqrt(T_i T_d)`` with
    ``T_i = Kp / Ki`` and ``T_d = Kd / Kp``.
``"clamping"`` (conditional integration)
    ``s_dot = 0`` while the output is saturated and integrating ``e`` would
    push ``u_raw`` further into saturation (``u_raw e < 0``, since
    ``d u_raw / dt = -Ki e`` from the integral); otherwise ``s_dot = e``.
``"none"``
    ``s_dot = e`` always: the integral winds up.
"""

from __future__ import annotations

import numpy as np

from .._jit import jit
from .._validation import check_diagonal_gain, check_gain, check_int, strict_kwargs
from ._compiled import CompiledLaw
from .pd import _per_joint

__all__ = ["PID", "pid_step", "pid_limited_step"]

_AW_CODE = {"back_calculation": 0, "clamping": 1, "none": 2}


@jit
def pid_step(t, q, qd, ref, z, p, K, u, z_out):
    """Unlimited PID: u = -Kp e - Ki s - Kd edot, s_dot = e; p = (kp, ki, kd)."""
    kp, ki, kd = p
    for j in range(q.shape[0]):
        e = q[j] - ref[0, j]
        u[j] = -kp[j] * e - ki[j] * z[j] - kd[j] * (qd[j] - ref[1, j])
        z_out[j] = e


@jit
def pid_limited_step(t, q, qd, ref, z, p, K, u, z_out):
    """PID with output limit and anti-windup; p = (kp, ki, kd, u_max, 1 / (Ki T_t), mode: 0 back-calculation,
    1 clamping, 2 none)."""
    kp, ki, kd, u_max, back, mode = p
    for j in range(q.shape[0]):
        e = q[j] - ref[0, j]
        raw = -kp[j] * e - ki[j] * z[j] - kd[j] * (qd[j] - ref[1, j])
        lo, hi = -u_max[j], u_max[j]
        clipped = lo if raw < lo else (hi if raw > hi else raw)  # np.clip(u_raw, -u_max, u_max)
        u[j] = clipped
        if mode == 0:
            z_out[j] = e + back[j] * (raw - clipped)
        elif mode == 1:
            z_out[j] = 0.0 if (clipped != raw and raw * e < 0.0) else e
        else:
            z_out[j] = e

_ANTI_WINDUP = ("back_calculation", "clamping", "none")


def _common_length(arrays: dict[str, np.ndarray]) -> int | None:
    """The one length > 1 among the gain vectors, or None when all are scalars."""
    n = None
    first = None
    for name, arr in arrays.items():
        if arr.shape[0] == 1:
            continue
        if n is None:
            n, first = arr.shape[0], name
        elif arr.shape[0] != n:
            raise ValueError(f"{name}: expected the same length as {first} ({n}), got {arr.shape[0]}")
    return n


class PID(CompiledLaw):
    """Independent-joint PID on ``e = q - q_des``, with output limit and anti-windup.

    ``u = sat(-Kp e - Ki s - Kd edot)``, ``s = integral of e dt`` is the
    controller state (``n_states = n``). With a trajectory, edot = qd - qd_des
    feeds the reference velocity forward.

    Parameters
    ----------
    kp, ki, kd : float, array_like shape (n,), or diagonal array_like shape (n, n)
        Diagonal gains [N m/rad], [N m/(rad s)], [N m s/rad], all > 0 (a
        diagonal matrix is taken as its diagonal, a coupled one refused). A
        scalar applies to every joint.
    u_max : float or array_like, shape (n,), optional
        Output limit [N m], > 0: the law outputs ``clip(u_raw, -u_max, u_max)``.
        Set it to the actuators' limit (e.g. ``plant.torque_limits``, or
        ``VoltageDrive.torque_limits``) so the law knows where its output
        saturates; the simulator still applies the plant's own limits.
        Default None: no limit, and no anti-windup needed.
    anti_windup : {"back_calculation", "clamping", "none"}
        What the integral does while the output is saturated (see the module
        docstring). Default ``"back_calculation"``.
    tracking_time : float or array_like, shape (n,), optional
        T_t [s] of back-calculation, > 0. Default ``sqrt((Kp/Ki) (Kd/Kp))``.
        In sampled-data runs keep it above the control period (the integral
        is advanced by forward Euler).
    n : int, optional
        Number of joints, when every gain is a scalar and the law should be
        tied to one robot size. Otherwise taken from the gain vectors; with
        scalar gains and no ``n`` the law fits any robot (the simulator sizes
        it with :meth:`sized`).

    Attributes
    ----------
    n_states : int or None
        ``n``: the integral of e per joint (None until sized).
    """

    @strict_kwargs
    def __init__(self, kp, ki, kd, *, u_max=None, anti_windup: str = "back_calculation",
                 tracking_time=None, n: int | None = None) -> None:
        if n is not None:
            n = check_int(n, "n", minimum=1)
        given = {"kp": check_diagonal_gain(kp, "kp"), "ki": check_diagonal_gain(ki, "ki"), "kd": check_diagonal_gain(kd, "kd")}
        if u_max is not None:
            given["u_max"] = check_gain(u_max, "u_max")
        if tracking_time is not None:
            given["tracking_time"] = check_gain(tracking_time, "tracking_time")
        size = _common_length(given)
        if n is not None and size is not None and size != n:
            raise ValueError(f"n: the gains have length {size}, got n={n}")
        size = size if size is not None else n
        if anti_windup not in _ANTI_WINDUP:
            raise ValueError(f"anti_windup: expected one of {list(_ANTI_WINDUP)}, got {anti_windup!r}")
        # all-scalar gains and no n: one integral per joint of whatever robot it runs on (see sized)
        self.n = None if size is None else int(size)
        self.n_states = self.n
        full = {k: np.broadcast_to(v, (self.n or 1,)).copy() for k, v in given.items()}
        self.kp, self.ki, self.kd = full["kp"], full["ki"], full["kd"]
        self.u_max = full.get("u_max")
        self.anti_windup = anti_windup
        # T_t = sqrt(T_i T_d) = sqrt(Kd / Ki) and 1 / (Ki T_t) = 1 / sqrt(Ki Kd), each written as a
        # product of square roots: Kp / Ki for Ki = 1e-320 overflows to inf (and the gain to 0) although
        # T_t = 1e160 and the gain 1e160 are finite
        with np.errstate(all="ignore"):
            if "tracking_time" in full:
                self.tracking_time = full["tracking_time"]
                self._back_gain = 1.0 / (self.ki * self.tracking_time)
            else:
                self.tracking_time = np.sqrt(self.kd) / np.sqrt(self.ki)
                self._back_gain = 1.0 / (np.sqrt(self.ki) * np.sqrt(self.kd))
        self._limited = self.u_max is not None
        if not np.all(np.isfinite(self.tracking_time)):
            raise ValueError(
                "tracking_time: the default T_t = sqrt(Kd / Ki) overflows float64 for "
                f"Ki = {self.ki.tolist()} and Kd = {self.kd.tolist()}; expected a larger Ki or a tracking_time"
            )
        if not np.all(np.isfinite(self._back_gain) & (self._back_gain > 0)):
            raise ValueError(
                "tracking_time: the back-calculation gain 1 / (Ki T_t) is not a finite number > 0 in float64 for "
                f"Ki = {self.ki.tolist()} and T_t = {self.tracking_time.tolist()}; expected gains of physical size"
            )
        for arr in (self.kp, self.ki, self.kd, self.tracking_time, self._back_gain):
            arr.setflags(write=False)
        if self.u_max is not None:
            self.u_max.setflags(write=False)

    def sized(self, n: int) -> "PID":
        """This law for a robot of ``n`` joints (a copy when its gains are all scalars).

        Parameters
        ----------
        n : int
            Number of joints.

        Returns
        -------
        PID
        """
        if self.n is not None:
            return self
        first = {k: (None if v is None else float(v[0])) for k, v in
                 (("u_max", self.u_max), ("tracking_time", self.tracking_time))}
        return PID(float(self.kp[0]), float(self.ki[0]), float(self.kd[0]), u_max=first["u_max"],
                   anti_windup=self.anti_windup, tracking_time=first["tracking_time"], n=n)

    state_units = "rad s"  # the integral of e

    @classmethod
    def default_gains(cls, model, q0, *, bandwidth, damping_ratio):
        """Roots of ``(s + omega)(s^2 + 2 zeta omega s + omega^2)`` per joint (``control._defaults.pid_gains``)."""
        from ._defaults import pid_gains

        return pid_gains(model, q0, bandwidth, damping_ratio)

    def joint_loop(self, n: int) -> dict:
        """The per-joint loop this law closes, for ``torquelab.analysis.sampling_stability``."""
        kp, kd, ki = _per_joint(n, kp=self.kp, kd=self.kd, ki=self.ki)  # one gain per joint (PID's are)
        return {"kp": kp, "kd": kd,
                "ki": ki, "acceleration": False, "model": None}

    def compiled(self, n: int) -> tuple:
        """The unlimited step, or the limited one with this law's anti-windup (see :meth:`CompiledLaw.compiled`)."""
        if not self._limited:
            return pid_step, (self.kp, self.ki, self.kd)
        return pid_limited_step, (self.kp, self.ki, self.kd, self.u_max, self._back_gain, _AW_CODE[self.anti_windup])

    def __repr__(self) -> str:
        limit = None if self.u_max is None else self.u_max.tolist()
        return (f"PID(kp={self.kp.tolist()}, ki={self.ki.tolist()}, kd={self.kd.tolist()}, "
                f"u_max={limit}, anti_windup={self.anti_windup!r})")
