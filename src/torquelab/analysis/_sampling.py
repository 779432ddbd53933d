"""Is a PD-type loop stable at a control period T? One joint at a time, exactly under zero-order hold.

The digital law sees ``q_k, qd_k`` at ``t_k = k T`` and holds its torque over
the period; the plant integrates exactly in between. Near a setpoint, with the
gravity compensated (or its stiffness small next to kp) and the joints
decoupled, joint i is the inertia ``m = M_ii(q)`` with damping ``b = B_ii``::

    m e'' + b e' = u,    u_k = -kp e_k - kd e'_k    (e = q - q_des)

With ``x = [e, e']`` the exact discretisation is ``x_k+1 = Phi x_k``,
``Phi = A_d - B_d [kp, kd]``, with ``A_d = exp(A T)``,
``B_d = int_0^T exp(A s) ds B``, ``A = [[0, 1], [0, -b/m]]``, ``B = [0, 1/m]``.
For ``b = 0``, ``A_d = [[1, T], [0, 1]]`` and ``B_d = [T^2/(2m), T/m]``::

    Phi = [[1 - kp T^2/(2m),  T - kd T^2/(2m)],
           [-kp T/m,          1 - kd T/m     ]]

Its characteristic polynomial ``z^2 - tr z + det`` has, with
``alpha = kp T^2/m`` and ``beta = kd T/m``, ``tr = 2 - alpha/2 - beta`` and
``det = 1 - beta + alpha/2``. Jury's conditions for both roots inside the
unit circle:

- ``P(1) = 1 - tr + det = alpha > 0``: always (kp > 0);
- ``P(-1) = 1 + tr + det = 4 - 2 beta > 0``: **kd T / m < 2**, whatever kp
  (for kp -> 0 it is the only one: a pure damper sampled too slowly
  overshoots and flips sign every period);
- ``|det| < 1``: ``alpha/2 < beta``, i.e. **kp T / kd < 2**, whatever m.

With damping the limits move; both ``tr`` and ``det`` are affine in
``(kp, kd)`` (``B_d [kp, kd]`` has rank one), so the exact limits are still
found in closed form from two evaluations. PID adds the integral
``s_k+1 = s_k + T e_k`` (the simulator's forward Euler) as a third state.
Computed torque with an exact model turns every joint into the double
integrator ``e'' = -K0 e - K1 e'`` (its gains are accelerations): the same
analysis with ``m = 1`` and ``b = 0``, to first order in the motion over one
period.

Neglected, so the verdict is for the linearised, decoupled loop: off-diagonal
terms of M, Coriolis terms, the gravity stiffness ``dg/dq`` for plain PD and
PID, Coulomb friction and saturation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from .._validation import check_finite_scalar, check_vector, strict_kwargs
from ..robot import check_robot

__all__ = ["SamplingStability", "sampling_stability", "likely_cause", "with_likely_cause"]

LONG_SATURATION = 0.25  # a joint at its limit this fraction of a run: ask whether the sampled loop is unstable


@dataclass(frozen=True, eq=False)
class SamplingStability:
    """Per-joint verdict on a PD-type law sampled at a control period.

    Attributes
    ----------
    law : str
        The law's class name.
    control_period : float
        T [s].
    joint_names : tuple of str
    inertia : ndarray, shape (n,)
        The joint inertia M_ii the verdict used [kg m^2, or kg for a prismatic
        joint]: at the worst of the configurations given; 1 for computed
        torque, whose gains are accelerations.
    damping : ndarray, shape (n,)
        B_ii [N m s/rad]; 0 for computed torque (its model cancels B).
    spectral_radius : ndarray, shape (n,)
        Largest eigenvalue modulus of each joint's one-period map Phi; the
        loop is stable where it is below 1, and the error shrinks by about
        this factor per period.
    stable : ndarray of bool, shape (n,)
    kd_limit : ndarray, shape (n,)
        The kd at which the oscillating mode (z = -1) becomes unstable, with
        this kp [N m s/rad, or 1/s for computed torque]: ``2 m / T`` without
        damping.
    kp_limit : ndarray, shape (n,)
        The kp at which the complex pair leaves the unit circle, with this kd
        [N m/rad, or 1/s^2]: ``2 kd / T`` without damping.
    configuration : ndarray of int, shape (n,)
        For each joint, the row of ``q`` where its spectral radius was largest.
    reasons : tuple of str
        One readable line per unstable joint, e.g. ``"joint 7 (panda_joint7):
        kd T / M_77 = 2.99 exceeds 2: lower kd or the control period"``.
    """

    law: str
    control_period: float
    joint_names: tuple[str, ...]
    inertia: np.ndarray
    damping: np.ndarray
    spectral_radius: np.ndarray
    stable: np.ndarray
    kd_limit: np.ndarray
    kp_limit: np.ndarray
    configuration: np.ndarray
    reasons: tuple[str, ...]

    @property
    def all_stable(self) -> bool:
        """True when every joint's loop is stable."""
        return bool(np.all(self.stable))

    @property
    def text(self) -> str:
        """A readable report."""
        head = (f"{self.law} sampled at T = {self.control_period:g} s: "
                + ("every joint's loop is stable" if self.all_stable else f"{len(self.reasons)} joint loop(s) unstable"))
        rows = [f"  joint {i + 1} ({name}): spectral radius {r:.4g}{'' if ok else '  UNSTABLE'}"
                for i, (name, r, ok) in enumerate(zip(self.joint_names, self.spectral_radius, self.stable))]
        return "\n".join([head] + rows + ["  " + r for r in self.reasons])

    def __str__(self) -> str:
        return self.text


def _hold(m: float, b: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """A_d (2, 2) and B_d (2,) of ``m e'' + b e' = u`` with u held over T (exact)."""
    aug = np.zeros((3, 3))
    aug[0, 1] = 1.0
    aug[1, 1] = -b / m
    aug[1, 2] = 1.0 / m
    E = expm(aug * T)
    return E[:2, :2], E[:2, 2]


def _phi(Ad: np.ndarray, Bd: np.ndarray, kp: float, kd: float) -> np.ndarray:
    return Ad - np.outer(Bd, [kp, kd])


def _joint(m: float, b: float, kp: float, kd: float, ki: float | None, T: float):
    """(radius, radius of the PD part, P(-1), det, kd_limit, kp_limit) of one joint's loop."""
    Ad, Bd = _hold(m, b, T)
    Phi = _phi(Ad, Bd, kp, kd)
    # tr Phi = tr A_d - B_d . K and det Phi = det A_d (1 - K A_d^-1 B_d): affine in K = (kp, kd),
    # written out so that the limits do not come from differences of nearly equal numbers
    det_ad = np.exp(-b * T / m)
    w = np.linalg.solve(Ad, Bd)
    tr_ad = np.trace(Ad)
    p_minus_one = 1.0 + tr_ad - Bd[0] * kp - Bd[1] * kd + det_ad * (1.0 - kp * w[0] - kd * w[1])
    det = det_ad * (1.0 - kp * w[0] - kd * w[1])
    kd_limit = (1.0 + tr_ad - Bd[0] * kp + det_ad * (1.0 - kp * w[0])) / (Bd[1] + det_ad * w[1])
    kp_limit = (-np.expm1(b * T / m) - kd * w[1]) / w[0]  # det_ad (1 - kp w0 - kd w1) = 1
    radius_pd = float(np.abs(np.linalg.eigvals(Phi)).max())
    if ki is None:
        radius = radius_pd
    else:
        full = np.zeros((3, 3))
        full[:2, :2] = Phi
        full[:2, 2] = -Bd * ki
        full[2, 0] = T
        full[2, 2] = 1.0
        radius = float(np.abs(np.linalg.eigvals(full)).max())
    return radius, radius_pd, p_minus_one, det, kd_limit, kp_limit


def _reason(i: int, name: str, ct: bool, m, kp, kd, ki, T, radius, radius_pd, p_minus, det_, kd_lim, kp_lim) -> str:
    j = i + 1
    what = f"joint {j} ({name}): "
    if radius_pd >= 1.0 and p_minus <= 0.0:
        ratio = f"kd T = {kd * T:.3g}" if ct else f"kd T / M_{j}{j} = {kd * T / m:.3g}"
        limit = kd_lim * T if ct else kd_lim * T / m
        return what + f"{ratio} exceeds {limit:.3g}: lower kd or the control period"
    if radius_pd >= 1.0 and det_ >= 1.0:
        return (what + f"kp T / kd = {kp * T / kd:.3g} exceeds {kp_lim * T / kd:.3g}: "
                "raise kd, or lower kp or the control period")
    if ki is not None and radius_pd < 1.0:
        return (what + f"the integral gain ki = {ki:.3g} is too high for kp = {kp:.3g}, kd = {kd:.3g} at "
                f"T = {T:g} s (spectral radius {radius:.4g}): lower ki")
    return what + f"spectral radius {radius:.4g} >= 1 at T = {T:g} s"


@strict_kwargs
def sampling_stability(controller, control_period: float, *, plant=None, q=None) -> SamplingStability:
    """Check each joint's PD-type loop for stability at a control period (zero-order hold).

    See the module docstring for the derivation: for a pure inertia m the
    loop is stable iff ``kd T / m < 2`` and ``kp T / kd < 2``; damping moves
    these limits and is included exactly.

    Parameters
    ----------
    controller : Controller
        A law that declares its joint loop (``joint_loop(n)``: PD, PDGravity,
        PID, ComputedTorque, and VoltageDrive over one of them). kp, kd (and
        ki) are torque gains, or acceleration gains where the loop says so
        (ComputedTorque).
    control_period : float
        T [s], > 0.
    plant : Robot, optional
        The robot whose inertia and damping the loop sees. Required for PD
        and PID; default the law's own model for PDGravity; not used by
        ComputedTorque (which, with an exact model, leaves the double
        integrator).
    q : array_like, shape (n,) or (K, n), optional
        The configuration(s) [rad or m] where M_ii is taken; with several,
        each joint's verdict is the worst over them. Required for PD, PID and
        PDGravity (M depends on q); not used by ComputedTorque.

    Returns
    -------
    SamplingStability
        Per joint: the spectral radius, stable or not, the kd and kp limits,
        and for each unstable joint a reason naming it and the gain to change.

    Raises
    ------
    ValueError
        If the controller declares no joint loop, or an argument is bad.
    """
    declared = getattr(controller, "joint_loop", None)
    n_guess = getattr(controller, "n", None) or (check_robot(plant, "plant").n if plant is not None else None)
    loop = declared(n_guess or 1) if callable(declared) else None
    coupled = any(np.ndim(getattr(getattr(controller, "torque_controller", controller), g, None)) == 2
                  for g in ("kp", "kd"))
    if loop is None and coupled:
        raise ValueError(f"controller: {type(controller).__name__} with coupled (matrix) gains closes no per-joint "
                         "loop; this analysis is for one gain per joint")
    if loop is None:
        raise ValueError("controller: expected a law with a PD-type joint loop (one that declares joint_loop: PD, "
                         f"PDGravity, PID, ComputedTorque, VoltageDrive over one), got {type(controller).__name__}")
    T = check_finite_scalar(control_period, "control_period", positive=True)
    law_name = type(controller).__name__
    acceleration = bool(loop["acceleration"])
    if acceleration:
        model = loop["model"]
        if plant is not None and check_robot(plant, "plant").n != model.n:
            raise ValueError(f"plant: expected a robot with {model.n} joints (the law's model), got {plant.n}")
        n = model.n
        names = model.joint_names
        inertia_rows = np.ones((1, n))
        damping = np.zeros(n)
    else:
        if plant is None:
            if loop["model"] is None:
                raise ValueError(f"plant: {law_name} has no model of the robot; give the plant whose inertia the loop sees")
            plant = loop["model"]
        plant = check_robot(plant, "plant")
        n = plant.n
        n_law = getattr(controller, "n", None)
        if n_law is not None and n_law != n:
            raise ValueError(f"plant: expected a robot with {n_law} joints (the law's), got {plant.n}")
        if q is None:
            raise ValueError(f"q: {law_name}'s loop depends on M(q); give the configuration(s), shape ({n},) or (K, {n})")
        rows = np.atleast_2d(np.asarray(q, dtype=object))
        if rows.ndim != 2 or rows.shape[1] != n or rows.shape[0] == 0:
            raise ValueError(f"q: expected shape ({n},) or (K, {n}), got shape {np.shape(q)}")
        inertia_rows = np.array([np.diag(plant.mass_matrix(check_vector(r, f"q[{k}]", n))) for k, r in enumerate(rows)])
        names = plant.joint_names
        damping = np.diag(plant.damping).copy()
        bad = ~(np.isfinite(inertia_rows) & (inertia_rows > 0))
        if bad.any():
            k, i = map(int, np.argwhere(bad)[0])
            raise ValueError(f"plant: M_{i + 1}{i + 1} = {inertia_rows[k, i]:.3g} at q[{k}] is not a positive finite "
                             "inertia, so no sampled loop can be judged")
    loop = declared(n)
    kp, kd, ki = loop["kp"], loop["kd"], loop["ki"]

    out = {key: np.zeros(n) for key in ("inertia", "radius", "kd_limit", "kp_limit")}
    worst = np.zeros(n, dtype=int)
    reasons = []
    for i in range(n):
        best = None
        for k, m in enumerate(inertia_rows[:, i]):
            res = _joint(float(m), float(damping[i]), kp[i], kd[i], None if ki is None else ki[i], T)
            if best is None or res[0] > best[1][0]:
                best = (k, res, float(m))
        k, (radius, radius_pd, p_minus, det_, kd_lim, kp_lim), m = best
        worst[i] = k
        out["inertia"][i], out["radius"][i], out["kd_limit"][i], out["kp_limit"][i] = m, radius, kd_lim, kp_lim
        if radius >= 1.0:
            reasons.append(_reason(i, names[i], acceleration, m, kp[i], kd[i], None if ki is None else ki[i], T,
                                   radius, radius_pd, p_minus, det_, kd_lim, kp_lim))
    stable = out["radius"] < 1.0
    for v in (*out.values(), worst, damping, stable):
        v.setflags(write=False)
    return SamplingStability(
        law=law_name, control_period=T, joint_names=tuple(names), inertia=out["inertia"], damping=damping,
        spectral_radius=out["radius"], stable=stable, kd_limit=out["kd_limit"], kp_limit=out["kp_limit"],
        configuration=worst, reasons=tuple(reasons),
    )


def likely_cause(result, *, controller=None, plant=None) -> str:
    """Why a sampled run blew up, or rang at its limits, when its PD-type loop is unstable at its period; else "".

    The sampling-stability check (:func:`sampling_stability`) of the run's law
    at its control period and initial pose: ``"likely cause: joint 7 (...): kd T
    / M_77 = 2.99 exceeds 2: lower kd or the control period"``. It is asked for
    a run that blew up (status 1) and for one that reached its end with a
    joint at its limit at least a quarter of the time (an unstable loop held
    by the limits rings there instead of blowing up).

    Parameters
    ----------
    result : Result
        A sampled run.
    controller, plant : optional
        The run's law and plant; default rebuilt from ``result.spec`` (where
        the run's parts are torquelab's own).

    Returns
    -------
    str
        "" where nothing applies (another mode or law, a stable loop).
    """
    T = getattr(result, "control_period", None)
    if getattr(result, "mode", None) != "sampled" or T is None or len(result.t) == 0:
        return ""
    ringing = result.success and result.saturation_fraction.max(initial=0.0) >= LONG_SATURATION
    if result.status != 1 and not ringing:
        return ""
    if controller is None or plant is None:
        try:
            from ..sim import from_spec

            parts = from_spec(result.spec)
        except (ValueError, TypeError):
            return ""
        controller = parts["controller"] if controller is None else controller
        plant = parts["plant"] if plant is None else plant
    try:
        report = sampling_stability(controller, T, plant=plant, q=result.q[0])
    except Exception:  # noqa: BLE001 - a diagnosis never raises (not a PD-type law, an odd M)
        return ""
    return "likely cause: " + "; ".join(report.reasons) if report.reasons else ""


def with_likely_cause(result, *, controller=None, plant=None):
    """The Result with :func:`likely_cause` added to its message (the same Result where there is none).

    Parameters
    ----------
    result : Result
    controller, plant : optional
        As for :func:`likely_cause`.

    Returns
    -------
    Result
    """
    import dataclasses

    cause = likely_cause(result, controller=controller, plant=plant)
    if not cause:
        return result
    lead = "the limits hold a loop that is unstable at this control period; " if result.status != 1 else ""
    return dataclasses.replace(result, message=f"{result.message}; {lead}{cause}")
