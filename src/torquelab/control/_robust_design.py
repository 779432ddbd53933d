"""rho and epsilon of the robust laws from an uncertainty set and the error bound a user wants (SHV 8.4-8.5).

**Robust inverse dynamics.** On a plant with parameters theta the outer loop's
acceleration error is, since ``M a + N = Y(q, qd, a) theta``,

    eta = M(q; theta)^-1 Y(q, qd, a) (theta_hat - theta),   a = qdd_d - K x + delta_a,

with K = [Kp Kd], x = [e; edot], |delta_a| <= rho. Y is affine in a through
``M(q; Delta) a``, so with Delta = theta_hat - theta

    |eta| <= |Y(q, qd, qdd_d) Delta| / lambda + alpha (|K| R + rho)

wherever |x| <= R, with ``beta = max |Y(q, qd, qdd_d) Delta|``, ``lambda = min
lambda_min(M(q; theta))`` and alpha a bound on ``|M(q; theta)^-1 M(q; Delta)|``
over the set: the smaller of ``max |M(Delta)| / lambda`` and ``b / (1 - b)``,
``b = max |M_hat^-1 M(Delta)|`` (``M = M_hat - M(Delta)``). |eta| <= rho holds
as soon as ``rho (1 - alpha) >= beta / lambda + alpha |K| R``: the smallest such
rho at each state is ``(beta / lambda + alpha |K| R) / (1 - alpha)``, which
needs alpha < 1 (Spong's condition ``|M^-1 M_hat - I| <= alpha < 1``: no rho
helps otherwise; on a badly conditioned arm it fails already for a few per
cent of error). The module docstring of
:mod:`torquelab.control.robust` gives the Lyapunov argument: with |eta| <= rho,
``V = x'Px`` decreases outside ``|x| <= sqrt(rho epsilon / (2 lambda_min(Q)))``, so
from ``x(0) = 0`` the error never leaves ``|x| <= sqrt(kappa(P) rho epsilon /
(2 lambda_min(Q)))``, and that is the bound r the user asks for when

    epsilon = 2 lambda_min(Q) r^2 / (kappa(P) rho).

The tube is ``R = max(r, sqrt(kappa(P)) |x(0)|)`` (V does not rise before x
enters the bound).

**Passivity-based robust.** ``rho = max |theta_0 - theta|`` over the set (the
law needs nothing else). With z = [e; r], ``Vdot <= -z'Q2 z + rho epsilon / 4``,
``Q2 = [[2 Lambda K Lambda, -Lambda K], [-K Lambda, K]]`` (from
``edot'K edot + e'Lambda K Lambda e`` with edot = r - Lambda e), and
``a1 |z|^2 <= V <= a2 |z|^2`` with ``a1 = min(lambda_min(Lambda K), m_min / 2)``,
``a2 = max(lambda_max(Lambda K), m_max / 2)``, m the true inertia's eigenvalues
on the tube; so ``|e| <= |z| <= sqrt(a2 / a1) sqrt(rho epsilon / (4 lambda_min(Q2)))
= r`` when ``epsilon = 4 lambda_min(Q2) a1 r^2 / (a2 rho)``.

What is guaranteed: the extremes over the set are exact at each state where
the set has few generators (vertices: beta up to 2^12, the matrices up to 2^8)
and bounded from above by the triangle inequality (Weyl's for eigenvalues)
otherwise; the states are sampled: the reference at ``samples`` times and
``tube_points`` points on the tube's sphere around each. ``margin`` covers what
falls between samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import check_finite_scalar, check_int, strict_kwargs
from ..robot import check_robot
from ..robot._uncertainty_set import MAX_VERTEX_GENERATORS, UncertaintySet, _signs
from ._gains import error_system_P, spd_gain
from .robust import PassivityBasedRobust, RobustInverseDynamics

__all__ = ["RobustDesign", "design_robust_inverse_dynamics", "design_passivity_robust"]

_MATRIX_VERTICES = 8  # generators up to which the matrix extremes visit every vertex (256 eigenproblems a state)
_TUBE_PASSES = 5  # fixed-point passes of the passivity design's tube radius
_SYMMETRY = 1e-9  # relative asymmetry of Lambda K accepted (round-off of a product of diagonal gains)


@dataclass(frozen=True, eq=False)
class RobustDesign:
    """A robust law designed from an uncertainty set, and the numbers behind its rho and epsilon.

    Attributes
    ----------
    law : RobustInverseDynamics or PassivityBasedRobust
        The law, built on the model with the designed ``rho`` and ``epsilon``.
    rho, epsilon : float
        As the law's.
    error_bound : float
        r: the bound on |x| = |[e; edot]| (robust inverse dynamics) or on
        |z| = |[e; r]| (passivity-based) the design promises from x(0) = 0;
        |e| <= r either way [rad].
    tube : float
        R, the radius around the reference the design's states cover.
    alpha : float
        Robust inverse dynamics: the largest ``|M(q; Delta)| / lambda_min(M(q; theta))``
        met (< 1); NaN for the passivity-based law.
    worst_time : float
        The reference time [s] that set rho (NaN for the passivity-based law:
        its rho holds at every state).
    exact_over_set : bool
        True when every extreme over the set was found at its vertices, False
        where a triangle-inequality bound was used (rho is then conservative).
    n_states : int
        The states sampled.
    torque_bound : ndarray, shape (n,)
        Robust inverse dynamics: an upper bound on each joint's |u| [N m] on
        the tube, ``|row_j M_hat| (|qdd_d| + |K| R + rho) + |N_hat_j|``; a
        plant that saturates below it is outside the guarantee. NaN for the
        passivity-based law.
    """

    law: object
    rho: float
    epsilon: float
    error_bound: float
    tube: float
    alpha: float
    worst_time: float
    exact_over_set: bool
    n_states: int
    torque_bound: np.ndarray

    def text(self) -> str:
        """The design in a few lines: what was chosen, from what, and what is guaranteed.

        Returns
        -------
        str
        """
        lines = [f"{type(self.law).__name__}: rho = {self.rho:.4g}, epsilon = {self.epsilon:.4g}",
                 (f"  promised: |e| <= {self.error_bound:.4g} rad at all times (the start is inside the bound)"
                  if self.tube <= self.error_bound else
                  f"  promised: |e| <= {self.error_bound:.4g} rad ultimately, and within {self.tube:.3g} on the way "
                  "(the start is outside the bound)")]
        if np.isfinite(self.alpha):
            lines.append(f"  model inertia error alpha = {self.alpha:.3g} (< 1 needed), rho set at t = "
                         f"{self.worst_time:.4g} s")
        over = "exact at the set's vertices" if self.exact_over_set else "bounded by the triangle inequality"
        lines.append(f"  over the set: {over}; {self.n_states} states sampled within {self.tube:.3g} of the reference")
        if not np.isfinite(self.alpha):
            return "\n".join(lines)
        limits = self.law.model.torque_limits
        beyond = np.flatnonzero(self.torque_bound > limits)
        if beyond.size:
            names = ", ".join(self.law.model.joint_names[j] for j in beyond)
            lines.append(f"  warning: the law may ask for more torque than the limits on {names} "
                         f"(bound {np.array2string(self.torque_bound[beyond], precision=4)} N m): "
                         "saturation is outside the guarantee")
        lines.append(f"  sampled at T, switching adds a ripple of about rho T = {self.rho:.3g} T in edot: keep it "
                     "below the bound")
        return "\n".join(lines)


def _common(model, uncertainty, reference, error_bound, t_final, initial_error, samples, tube_points, margin, seed):
    model = check_robot(model, "model")
    if not isinstance(uncertainty, UncertaintySet):
        raise TypeError(f"uncertainty: expected a torquelab.robot.UncertaintySet, got {type(uncertainty).__name__}")
    if uncertainty.center.size != model.parameters.size:
        raise ValueError(f"uncertainty: expected a set of plants with the model's {model.parameters.size} parameters, "
                         f"got one with {uncertainty.center.size}")
    if not callable(reference) or getattr(reference, "kind", "joint") != "joint":
        what = f"a {reference.kind!r} reference" if callable(reference) else type(reference).__name__
        raise TypeError(f"reference: expected a joint reference (callable of t with q, qd, qdd), got {what}")
    r = check_finite_scalar(error_bound, "error_bound", positive=True)
    t_final = check_finite_scalar(t_final, "t_final", positive=True)
    x0 = check_finite_scalar(initial_error, "initial_error", nonnegative=True)
    samples = check_int(samples, "samples", minimum=2, maximum=100_000)
    tube_points = check_int(tube_points, "tube_points", minimum=0, maximum=1000)
    margin = check_finite_scalar(margin, "margin", positive=True)
    if margin < 1.0:
        raise ValueError(f"margin: expected a factor >= 1 on rho, got {margin!r}")
    seed = check_int(seed, "seed", minimum=0)
    return model, r, t_final, x0, samples, tube_points, margin, seed


def _reference_samples(reference, n, t_final, samples):
    times = np.linspace(0.0, t_final, samples)
    rows = []
    for t in times:
        s = reference(float(t))
        try:
            rows.append([np.asarray(s.q, float), np.asarray(s.qd, float), np.asarray(s.qdd, float)])
        except AttributeError:
            raise TypeError(f"reference: expected samples with q, qd and qdd (a joint reference), got "
                            f"{type(s).__name__}") from None
    arr = np.array(rows)
    if arr.shape != (samples, 3, n) or not np.all(np.isfinite(arr)):
        raise ValueError(f"reference: expected finite joint samples of {n} joints on [0, {t_final:g}] s, got "
                         f"shape {arr.shape[1:]}" + ("" if arr.shape[1:] != (3, n) else " with non-finite values"))
    return times, arr


def _directions(rng, count, dim):
    d = rng.standard_normal((count, dim))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _mass_tensor(model, q):
    """T, shape (n, n, 13 n): ``M(q; theta) = T @ theta`` (the regressor's columns at unit accelerations)."""
    n = model.n
    zero = np.zeros(n)
    Y0 = model.regressor(q, zero, zero)
    T = np.empty((n, n, Y0.shape[1]))
    for k in range(n):
        T[:, k, :] = model.regressor(q, zero, np.eye(n)[k]) - Y0
    return T


def _vector_max(Y, d, G):
    """max over s in [-1, 1]^k of |Y (d - G s)|, exact at the vertices when k is small. Returns (value, exact)."""
    k = G.shape[1]
    Yd, YG = Y @ d, Y @ G
    if k <= MAX_VERTEX_GENERATORS:
        return float(np.sqrt(np.max(np.sum((Yd - _signs(k) @ YG.T) ** 2, axis=1)))), True
    return float(np.linalg.norm(Yd) + np.sum(np.linalg.norm(YG, axis=0))), False


def _matrix_extremes(T, d, c, G, signs, theta_hat=None):
    """Bounds over the set on the inertia: (alpha, min lambda_min(M(theta)), max lambda_max(M(theta)), exact).

    alpha bounds ``|M(theta)^-1 M(Delta)|_2`` (Delta = theta_hat - theta = d - G s) by the smaller of
    ``max |M(Delta)| / min lambda_min(M(theta))`` and ``b / (1 - b)``, ``b = max |M_hat^-1 M(Delta)|`` (from
    ``M = M_hat - M(Delta)``: ``M^-1 M(Delta) = (I - M_hat^-1 M(Delta))^-1 M_hat^-1 M(Delta)``), the second far
    tighter on a badly conditioned arm. Each max of a norm is convex in s (exact at the vertices, else the
    triangle inequality); each eigenvalue extreme is at a vertex (else Weyl's inequality). NaN alpha when
    ``theta_hat`` is None.
    """
    Md, Mc = T @ d, T @ c
    MG = np.einsum("ijp,pk->kij", T, G)
    Mh_inv = None if theta_hat is None else np.linalg.inv(T @ theta_hat)
    if signs is not None:
        Mv = np.einsum("vk,kij->vij", signs, MG)
        lam = np.linalg.eigvalsh(Mc + Mv)
        lo, hi = float(lam[:, 0].min()), float(lam[:, -1].max())
        if Mh_inv is None:
            return float("nan"), lo, hi, True
        Mdelta = Md - Mv
        mu = float(np.max(np.linalg.norm(Mdelta, ord=2, axis=(1, 2))))
        b = float(np.max(np.linalg.norm(Mh_inv @ Mdelta, ord=2, axis=(1, 2))))
        exact = True
    else:
        spread = float(np.sum(np.linalg.norm(MG, ord=2, axis=(1, 2)))) if MG.shape[0] else 0.0
        lam = np.linalg.eigvalsh(Mc)
        lo, hi = float(lam[0]) - spread, float(lam[-1]) + spread
        if Mh_inv is None:
            return float("nan"), lo, hi, False
        mu = float(np.linalg.norm(Md, 2)) + spread
        b = float(np.linalg.norm(Mh_inv @ Md, 2)) + (
            float(np.sum(np.linalg.norm(Mh_inv @ MG, ord=2, axis=(1, 2)))) if MG.shape[0] else 0.0)
        exact = False
    alpha = min(mu / lo if lo > 0 else np.inf, b / (1.0 - b) if b < 1.0 else np.inf)
    return alpha, lo, hi, exact


def _tube_states(times, ref, radius, tube_points, rng, with_velocity):
    """(index into times, q, qd) for the reference and tube_points points on the tube's sphere around each sample."""
    n = ref.shape[2]
    for i in range(times.size):
        q, qd = ref[i, 0], ref[i, 1]
        yield i, q, qd
        if radius > 0:
            for x in _directions(rng, tube_points, 2 * n if with_velocity else n):
                yield i, q + radius * x[:n], (qd + radius * x[n:] if with_velocity else qd)


@strict_kwargs
def design_robust_inverse_dynamics(model, uncertainty, reference, *, kp, kd, error_bound, t_final, Q=None,
                                   initial_error=0.0, samples=400, tube_points=4, margin=1.1, seed=0) -> RobustDesign:
    """Spong's robust inverse dynamics with rho from an uncertainty set and epsilon from the error bound wanted.

    rho bounds the model's acceleration error |eta| for every plant in the
    set, at states within the tube around the reference; epsilon makes the
    law's ultimate bound on |x| equal ``error_bound``. See the module
    docstring of :mod:`torquelab.control._robust_design` for the derivation.

    Parameters
    ----------
    model : Robot
        The controller's model (theta_hat); the plants share its kinematics.
    uncertainty : UncertaintySet
        Where the plant's parameters are.
    reference : callable
        The joint reference, ``reference(t)`` with ``q``, ``qd``, ``qdd`` of shape (n,).
    kp, kd : float, array_like (n,) or (n, n)
        The outer loop's gains [1/s^2], [1/s], as :class:`RobustInverseDynamics`.
    error_bound : float
        r > 0: the bound wanted on |[e; edot]| (so on |e|) [rad, rad/s].
    t_final : float
        The reference is sampled on [0, t_final] [s].
    Q : array_like, shape (2n, 2n), optional
        As :class:`RobustInverseDynamics` (default I).
    initial_error : float
        |x(0)|, >= 0 (0: the run starts on the reference).
    samples : int
        Reference times sampled, 2 .. 100,000.
    tube_points : int
        States on the tube's sphere around each sample, 0 .. 1000.
    margin : float
        Factor >= 1 on rho for what falls between the samples.
    seed : int
        For the tube's random directions, >= 0.

    Returns
    -------
    RobustDesign
        ``.law`` is the :class:`RobustInverseDynamics` to run.

    Raises
    ------
    ValueError
        When no rho can hold: the set holds a plant whose inertia is not
        positive definite, or one the model's inertia differs from by
        alpha >= 1.
    """
    model, r, t_final, x0, samples, tube_points, margin, seed = _common(
        model, uncertainty, reference, error_bound, t_final, initial_error, samples, tube_points, margin, seed)
    n = model.n
    probe = RobustInverseDynamics(model, kp=kp, kd=kd, rho=0.0, Q=Q)
    Qm = np.eye(2 * n) if probe.Q is None else probe.Q
    lam_P = np.linalg.eigvalsh(probe.P)
    kappa = float(lam_P[-1] / lam_P[0])
    gain = float(np.linalg.norm(np.hstack([probe.kp, probe.kd]), 2))
    R = max(r, np.sqrt(kappa) * x0)
    times, ref = _reference_samples(reference, n, t_final, samples)
    d = model.parameters - uncertainty.center
    G = uncertainty.generators
    signs = _signs(G.shape[1]) if G.shape[1] <= _MATRIX_VERTICES else None
    rng = np.random.default_rng(seed)
    worst, worst_t, alpha, exact, count = 0.0, 0.0, 0.0, True, 0
    # per state, for the torque bound once rho is known: |row_j M_hat| and |qdd_d| + |K| R, and |N_hat_j|
    row_norms, accelerations, bias = [], [], []
    for i, q, qd in _tube_states(times, ref, R, tube_points, rng, True):
        count += 1
        beta, ex1 = _vector_max(model.regressor(q, qd, ref[i, 2]), d, G)
        T = _mass_tensor(model, q)
        a, lam, _, ex2 = _matrix_extremes(T, d, uncertainty.center, G, signs, model.parameters)
        exact = exact and ex1 and ex2
        if lam <= 0:
            raise ValueError(f"uncertainty: the set holds plants whose mass matrix is not positive definite near the "
                             f"reference at t = {times[i]:.4g} s (lambda_min bound {lam:.3g}); no rho bounds eta there"
                             + ("" if ex2 else " (a triangle-inequality bound: fewer generators make it exact)"))
        if a >= 1:
            raise ValueError(f"uncertainty: the model's inertia is too wrong for robust inverse dynamics: "
                             f"|M(q; theta)^-1 M(q; theta_hat - theta)| may reach {a:.3g} >= 1 at t = "
                             f"{times[i]:.4g} s, so no rho keeps |eta| <= rho (a smaller set, or a model nearer the "
                             "plants, e.g. the set's centre, is needed)")
        alpha = max(alpha, a)
        row_norms.append(np.linalg.norm(T @ model.parameters, axis=1))
        accelerations.append(float(np.linalg.norm(ref[i, 2])) + gain * R)
        bias.append(np.abs(model.inverse_dynamics(q, qd, np.zeros(n))))
        # |eta| <= (beta + |M^-1 M(Delta)| |M(theta)| ... ): with alpha bounding |M^-1 M(Delta)|,
        # |eta| <= beta / lam + alpha (|K| R + rho), so rho (1 - alpha) >= beta / lam + alpha |K| R
        need = (beta / lam + a * gain * R) / (1.0 - a)
        if need > worst:
            worst, worst_t = need, float(times[i])
    rho = margin * worst
    epsilon = 2.0 * float(np.linalg.eigvalsh(Qm)[0]) * r**2 / (kappa * rho) if rho > 0 else 0.0
    law = RobustInverseDynamics(model, kp=kp, kd=kd, rho=rho, epsilon=epsilon, Q=Q)
    torque = np.max(np.array(row_norms) * (np.array(accelerations)[:, None] + rho) + np.array(bias), axis=0)
    return RobustDesign(law, rho, epsilon, r, R, alpha, worst_t, exact, count, torque)


@strict_kwargs
def design_passivity_robust(model, uncertainty, reference, *, lam, kd, error_bound, t_final, initial_error=0.0,
                            samples=400, tube_points=4, margin=1.0, seed=0) -> RobustDesign:
    """The passivity-based robust law with ``rho = max |theta_0 - theta|`` over the set and epsilon from the bound.

    rho is exact (or a triangle-inequality bound for large groups of
    overlapping generators, see :meth:`UncertaintySet.max_distance`) and holds
    at every state; the reference is only needed for the bounds on the true
    inertia that turn the Lyapunov function's ultimate bound into one on |e|.

    Parameters
    ----------
    model : Robot
        The controller's model (theta_0).
    uncertainty : UncertaintySet
        Where the plant's parameters are.
    reference : callable
        The joint reference, ``reference(t)`` with ``q``, ``qd``, ``qdd``.
    lam, kd : float, array_like (n,) or (n, n)
        Lambda [1/s] and K [N m s/rad], as :class:`PassivityBasedRobust`;
        ``Lambda K`` must be symmetric (diagonal gains are).
    error_bound : float
        r > 0: the bound wanted on |[e; r]| (so on |e|) [rad].
    t_final : float
        The reference is sampled on [0, t_final] [s].
    initial_error : float
        |[e(0); edot(0)]|, >= 0.
    samples : int
        Reference times sampled, 2 .. 100,000.
    tube_points : int
        States on the tube's sphere around each sample, 0 .. 1000.
    seed : int
        For the tube's random directions, >= 0.
    margin : float
        Factor >= 1 on rho (default 1: rho is exact over the set).

    Returns
    -------
    RobustDesign
        ``.law`` is the :class:`PassivityBasedRobust` to run.
    """
    model, r, t_final, x0, samples, tube_points, margin, seed = _common(
        model, uncertainty, reference, error_bound, t_final, initial_error, samples, tube_points, margin, seed)
    n = model.n
    L, K = spd_gain(lam, "lam", n), spd_gain(kd, "kd", n)
    LK = L @ K
    if not np.allclose(LK, LK.T, rtol=_SYMMETRY, atol=_SYMMETRY * np.abs(LK).max()):
        raise ValueError("lam, kd: expected gains with Lambda K symmetric (the Lyapunov function e'Lambda K e needs "
                         f"it), got |Lambda K - K Lambda| = {np.abs(LK - LK.T).max():.3g}")
    LK = 0.5 * (LK + LK.T)
    Q2 = np.block([[2.0 * L @ K @ L, -LK], [-LK, K]])
    c = float(np.linalg.eigvalsh(0.5 * (Q2 + Q2.T))[0])
    lk = np.linalg.eigvalsh(LK)
    # |z(0)| <= (1 + |Lambda|) |x(0)|; the tube holds |e| <= |z| <= R
    z0 = (1.0 + float(np.linalg.norm(L, 2))) * x0
    times, ref = _reference_samples(reference, n, t_final, samples)
    G = uncertainty.generators
    signs = _signs(G.shape[1]) if G.shape[1] <= _MATRIX_VERTICES else None
    d = model.parameters - uncertainty.center
    rng = np.random.default_rng(seed)
    R = r
    for _ in range(_TUBE_PASSES):  # R needs a1/a2, which need the inertia on the tube of radius R
        m_min, m_max, exact, count = np.inf, 0.0, True, 0
        for i, q, qd in _tube_states(times, ref, R, tube_points, rng, False):
            count += 1
            _, lo, hi, ex = _matrix_extremes(_mass_tensor(model, q), d, uncertainty.center, G, signs)
            exact = exact and ex
            if lo <= 0:
                raise ValueError(f"uncertainty: the set holds plants whose mass matrix is not positive definite near "
                                 f"the reference at t = {times[i]:.4g} s (lambda_min bound {lo:.3g})")
            m_min, m_max = min(m_min, lo), max(m_max, hi)
        a1, a2 = min(lk[0], 0.5 * m_min), max(lk[-1], 0.5 * m_max)
        needed = max(r, np.sqrt(a2 / a1) * z0)
        if needed <= R:
            break
        R = needed
    else:
        raise ValueError(f"initial_error: {x0:g} is too large for a tube whose inertia bounds settle: the tube "
                         f"grew to {R:.3g} rad in {_TUBE_PASSES} passes; start nearer the reference")
    dist, dist_exact = uncertainty._max_distance(model.parameters)
    exact = exact and dist_exact
    rho = margin * dist
    epsilon = 4.0 * c * a1 * r**2 / (a2 * rho) if rho > 0 else 0.0
    law = PassivityBasedRobust(model, lam=lam, kd=kd, rho=rho, epsilon=epsilon)
    return RobustDesign(law, rho, epsilon, r, R, float("nan"), float("nan"), exact, count, np.full(n, np.nan))

