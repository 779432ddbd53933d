"""Identification: least squares on the base regressor from a run, simulated or recorded.

For each sample the dynamics are linear in the base parameters,
``u_k = Y_b(q_k, qd_k, qdd_k) theta_b``; stacking the samples gives
``W theta_b = U``, solved by least squares. The acceleration is not measured:

- a sampled-data Result (torque held over each period T): the midpoint rule,
  ``qdd = (qd_{k+1} - qd_k) / T`` at ``((q_k + q_{k+1}) / 2, (qd_k + qd_{k+1}) / 2)``
  against the held ``u_k``: second-order accurate in T, and exact in the limit
  of the held torque's average;
- otherwise (a continuous-time Result or arrays): central differences of qd
  (``numpy.gradient``, second order), or, with ``smoothing=w``, a
  Savitzky-Golay filter of window w (cubic) on qd that gives qd and qdd
  together, for noisy measurements.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .._validation import check_finite_scalar, check_int, check_vector, strict_kwargs
from ..robot import check_robot

__all__ = ["IdentificationResult", "identify"]

_FLOOR = 1e-3  # relative weight of a parameter that is zero in the model (it may still have to move)
_ROUND_OFF_FIT = 1e-12  # relative residuals this close: the least-squares estimate is physical to round-off
_MARGIN_MAX = 1e3  # kg m^2: a margin beyond this is no robot link's second moment


@dataclass(frozen=True, eq=False)
class IdentificationResult:
    """What :func:`identify` estimated, and how well the data determined it.

    Attributes
    ----------
    robot : Robot or None
        The identified robot. With ``physical=True`` (the default) the
        physically consistent fit: every link's pseudo-inertia positive
        semi-definite, armature, damping and Coulomb >= 0, never None. With
        ``physical=False`` the smallest change of the model's theta that
        gives ``P theta = theta_b`` (absolute, or else relative to each
        parameter's size), or None when that is not a physical robot
        (``message`` says which check failed).
    base_parameters : ndarray, shape (p,)
        theta_b of :attr:`robot` (``P theta``): the constrained estimate with
        ``physical=True``, else the least-squares one.
    base_names : tuple of str
        Their names (combinations of the standard parameters).
    standard_errors : ndarray, shape (p,)
        Of the (weighted) least-squares estimate: ``sqrt(diag(covariance))``.
    condition_number : float
        cond(W) of the column-normalised stacked (weighted) regressor (scale
        free): large means a poorly exciting trajectory.
    residual_rms : ndarray, shape (n,)
        RMS of ``u - W theta_b`` per joint [N m], for :attr:`base_parameters`.
    relative_residual : float
        ``|U - W theta_b| / |U|`` for :attr:`base_parameters`.
    n_samples : int
        Samples used.
    message : str
    unconstrained_base_parameters : ndarray, shape (p,)
        The (weighted) least-squares estimate, physics ignored.
    covariance : ndarray, shape (p, p)
        Of the least-squares estimate: ``s^2 (W' L^2 W)^-1``, L = diag(1 /
        torque_noise) per joint, s^2 the weighted residual's variance per
        degree of freedom (1 when ``torque_noise`` was given as numbers).
    unconstrained_relative_residual : float
        ``|U - W theta_b| / |U|`` of the least-squares estimate.
    unconstrained_physical : bool
        True when a physical robot has the least-squares base parameters
        (the smallest change of the prior with them passes the physical
        checks), or fits the data as well to round-off (relative residuals
        within 1e-12); False when only a nearby one does.
    physical_distance : float
        How far the least-squares estimate is from the constrained one, in
        the data's metric: ``sqrt((x_u - x_c)' C^-1 (x_u - x_c))`` with C
        :attr:`covariance`, in standard errors (the square root of the rise of
        the weighted residual's sum of squares over s^2). 0 when
        ``physical=False``.
    largest_shift : float
        ``max_i |x_u,i - x_c,i| / standard_error_i``.
    torque_noise : ndarray, shape (n,)
        The per-joint torque standard deviations the weights came from [N m]
        (all ones for ordinary least squares).
    unphysical_prior_links : tuple of str
        The joints whose links are not physical in the prior ``model`` (its
        pseudo-inertia not positive semi-definite: Corke's Puma 560 links 1
        and 3 as published); the identified robot is physical on all of them.
    solver_status : str
        Clarabel's status for the second SDP (``"optimal"``, or often
        ``"optimal_inaccurate"``: its fit constraint is tight by design; the
        solution is polished and its residual above is exact either way), or
        ``"none"`` for ``physical=False``.
    """

    robot: object
    base_parameters: np.ndarray
    base_names: tuple[str, ...]
    standard_errors: np.ndarray
    condition_number: float
    residual_rms: np.ndarray
    relative_residual: float
    n_samples: int
    message: str
    unconstrained_base_parameters: np.ndarray
    covariance: np.ndarray
    unconstrained_relative_residual: float
    unconstrained_physical: bool
    physical_distance: float
    largest_shift: float
    torque_noise: np.ndarray
    unphysical_prior_links: tuple[str, ...]
    solver_status: str


def _arrays(data, n: int):
    if hasattr(data, "q") and hasattr(data, "u") and hasattr(data, "mode"):
        got = np.shape(data.q)
        if len(got) != 2 or got[1] != n:  # another robot's run: refuse before Pinocchio asserts on the size
            names = getattr(data, "joint_names", ())
            raise ValueError(f"data: expected a run of a robot with {n} joints (the model's), got one with q of "
                             f"shape {got}{' (joints ' + ', '.join(names) + ')' if names else ''}")
        return (np.asarray(data.t, float), np.asarray(data.q, float), np.asarray(data.qd, float),
                np.asarray(data.u, float), None, data.mode == "sampled")
    if not isinstance(data, Mapping):
        raise ValueError(f"data: expected a Result or a mapping with 't', 'q', 'qd', 'u' (and optionally 'qdd'), "
                         f"got {type(data).__name__}")
    missing = [k for k in ("t", "q", "qd", "u") if k not in data]
    if missing:
        raise ValueError(f"data: missing {missing}; expected 't' (T,), 'q', 'qd', 'u' (T, n)")
    from .._validation import _real_array

    out = {}
    for key in ("t", "q", "qd", "u", "qdd"):
        if key not in data:
            continue
        try:
            out[key] = _real_array(data[key])
        except (TypeError, ValueError):
            raise ValueError(f"data[{key!r}]: expected an array of real numbers") from None
    T = out["t"].shape[0] if out["t"].ndim == 1 else -1
    if T < 0:
        raise ValueError(f"data['t']: expected shape (T,), got {out['t'].shape}")
    for key in ("q", "qd", "u", "qdd"):
        if key in out and out[key].shape != (T, n):
            raise ValueError(f"data[{key!r}]: expected shape ({T}, {n}), got {out[key].shape}")
    if T > 1 and not np.all(np.diff(out["t"]) > 0):
        raise ValueError("data['t']: expected strictly increasing times")
    return out["t"], out["q"], out["qd"], out["u"], out.get("qdd"), False


#: The largest |u| [N m], and the largest entry of the regressor, identify accepts: the least squares
#: square them (W'W, |U|^2 summed over up to ~1e8 equations), which must stay below float64's 1.8e308.
MAX_DATA_MAGNITUDE = 1e150


def _check_scale(W: np.ndarray, q, qd, qdd, u, n: int) -> None:
    """Refuse data whose regressor or torques would overflow the least squares (naming which)."""
    with np.errstate(all="ignore"):
        bad_w = ~np.all(np.isfinite(W) & (np.abs(W) <= MAX_DATA_MAGNITUDE), axis=1)
    if bad_w.any():
        k = int(np.argmax(bad_w)) // n
        raise ValueError(f"data['qd'], data['qdd']: the regressor overflows float64 (entries above "
                         f"MAX_DATA_MAGNITUDE = {MAX_DATA_MAGNITUDE:g}) at usable sample {k} (|qd| up to "
                         f"{np.abs(qd[k]).max():.3g}, |qdd| up to {np.abs(qdd[k]).max():.3g}); expected data of "
                         "physical size")
    if np.abs(u).max(initial=0.0) > MAX_DATA_MAGNITUDE:
        raise ValueError(f"data['u']: expected torques of at most MAX_DATA_MAGNITUDE = {MAX_DATA_MAGNITUDE:g} N m "
                         f"(the least squares square them), got up to {np.abs(u).max():.3g}")


def _accelerations(t, q, qd, u, qdd, sampled, smoothing):
    """q, qd, qdd, u at the samples the fit uses (see the module docstring)."""
    if smoothing is not None:
        from scipy.signal import savgol_filter

        w = check_int(smoothing, "smoothing", minimum=5)
        if w % 2 == 0 or w > t.shape[0]:
            raise ValueError(f"smoothing: expected an odd window of at most {t.shape[0]} samples, got {w}")
        h = np.diff(t)
        if not np.allclose(h, h[0], rtol=1e-6):
            raise ValueError("smoothing: needs uniformly spaced samples")
        qd, qdd = savgol_filter(qd, w, 3, axis=0), savgol_filter(qd, w, 3, deriv=1, delta=h[0], axis=0)
    elif qdd is None and sampled:
        dt = np.diff(t)[:, None]
        qdd = np.diff(qd, axis=0) / dt
        q, qd, u = 0.5 * (q[1:] + q[:-1]), 0.5 * (qd[1:] + qd[:-1]), u[:-1]
    elif qdd is None:
        qdd = np.gradient(qd, t, axis=0, edge_order=2)
    finite = np.isfinite(q).all(1) & np.isfinite(qd).all(1) & np.isfinite(qdd).all(1) & np.isfinite(u).all(1)
    return q[finite], qd[finite], qdd[finite], u[finite]


def _noise(torque_noise, n: int):
    """None (ordinary least squares), "estimate", or the given per-joint sigmas (checked)."""
    if torque_noise is None or (isinstance(torque_noise, str) and torque_noise == "estimate"):
        return torque_noise
    if isinstance(torque_noise, str):
        raise ValueError(f"torque_noise: expected None, 'estimate' or {n} standard deviations [N m], "
                         f"got {torque_noise!r}")
    sigma = check_vector(torque_noise, "torque_noise", n)
    if np.any(sigma <= 0):
        raise ValueError(f"torque_noise: expected standard deviations > 0 [N m], got {sigma.tolist()}")
    return sigma


def _least_squares(W, U, sigma, K: int, n: int, p: int):
    """Weighted least squares: (theta_b, covariance up to s^2, chi^2, cond, weighted W, weighted U)."""
    Lw = np.tile(1.0 / sigma, K)
    Ww, Uw = W * Lw[:, None], U * Lw
    norms = np.linalg.norm(Ww, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    Wn = Ww / norms
    sv = np.linalg.svd(Wn, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
    theta_b = np.linalg.lstsq(Wn, Uw, rcond=None)[0] / norms
    resid = Uw - Ww @ theta_b
    cov = np.linalg.pinv(Wn.T @ Wn) / np.outer(norms, norms)
    return theta_b, cov, float(resid @ resid), cond, Ww, Uw


def _projection(model, base, theta_b):
    """The smallest change of the model's theta with ``P theta = theta_b``, or None and why not."""
    theta0 = model.parameters
    problems = []
    # first in absolute terms, then relative to the model's own values (each parameter moves in
    # proportion to its size, zeros stay zero)
    for weight in (np.ones(theta0.size), theta0**2 + (_FLOOR * np.abs(theta0).max()) ** 2):
        PD = base.P * weight
        try:
            theta = theta0 + PD.T @ np.linalg.solve(PD @ base.P.T, theta_b - base.P @ theta0)
            return model.with_parameters(theta), ""
        except (ValueError, np.linalg.LinAlgError) as exc:
            problems.append(str(exc))
    return None, problems[-1]


@strict_kwargs
def identify(model, data, *, smoothing=None, seed=0, physical=True, torque_noise=None, margin=0.0,
             held=None) -> IdentificationResult:
    """Estimate ``model``'s parameters from a run: least squares on the base parameters, physically consistent.

    With ``physical=True`` the estimate is the robot that fits the data best
    among the physical ones (each link's pseudo-inertia positive
    semi-definite, armature, damping and Coulomb >= 0): a semidefinite
    program solved by Clarabel, see ``docs/uncertain_models.md``. Among the
    robots that fit as well, the one nearest the prior ``model`` is
    returned (the directions the data cannot see stay at the prior where
    physics allows).

    Parameters
    ----------
    model : Robot
        The kinematics (and the prior for the unidentifiable directions).
    data : Result, mapping, str or path-like
        A Result of a run on the real (or simulated) robot; a mapping with
        ``"t"`` (T,) [s], ``"q"``, ``"qd"``, ``"u"`` (T, n) and optionally
        ``"qdd"`` (T, n) (then used as it is); or the path of a CSV or
        Parquet log read by :func:`load_log` (columns named by the model's
        joints).
    smoothing : int, optional
        Savitzky-Golay window (odd, >= 5 samples) for qd and qdd from noisy
        data on a uniform time grid; default none (see the module docstring).
    seed : int
        For :meth:`Robot.base_parameters`, >= 0.
    physical : bool
        True (default): the physically consistent fit; False: plain least
        squares and the smallest change of the prior with those base
        parameters, ``robot=None`` when that is not physical.
    torque_noise : None, "estimate" or array_like, shape (n,)
        Weights per joint, 1 / sigma_j: None for ordinary least squares;
        ``"estimate"`` for sigma_j the RMS residual of joint j after an
        ordinary fit; or the standard deviations sigma_j [N m] themselves
        (then the covariance is taken as absolute).
    margin : float
        Lower bound on every link's second moments about its centre of mass
        (the principal ``s_i``, which also bounds ``I_i + I_j - I_k``)
        [kg m^2], >= 0; default 0 (the boundary of the physical set allowed).
    held : bool, optional
        Whether each ``u_k`` was held over ``[t_k, t_k+1)`` (a sampled-data
        log): then the midpoint rule gives the acceleration. Default: a
        Result's own mode; False for arrays and logs.

    Returns
    -------
    IdentificationResult

    Raises
    ------
    ValueError
        For data of another robot (q not (T, n)), too few usable samples,
        data whose regressor or torques exceed ``MAX_DATA_MAGNITUDE``
        (1e150: the least squares square them) or whose solution leaves
        float64, a bad log file (see :func:`load_log`), or a bad option,
        naming it.
    RuntimeError
        When the SDP solver fails (the SDP itself is always feasible).
    OSError
        For a log file that cannot be read.
    """
    model = check_robot(model, "model")
    n = model.n
    if not isinstance(physical, bool):
        raise ValueError(f"physical: expected True or False, got {physical!r}")
    sigma_given = _noise(torque_noise, n)
    margin = check_finite_scalar(margin, "margin", nonnegative=True)
    if margin > _MARGIN_MAX:
        raise ValueError(f"margin: expected a second moment of at most {_MARGIN_MAX:g} kg m^2, got {margin!r}")
    if isinstance(data, (str, os.PathLike)):
        from ._log import load_log

        data = load_log(data, joint_names=model.joint_names)
    t, q, qd, u, qdd, sampled = _arrays(data, n)
    if held is not None:
        if not isinstance(held, bool):
            raise ValueError(f"held: expected True, False or None, got {held!r}")
        sampled = held
    if t.shape[0] < 3:
        raise ValueError(f"data: expected at least 3 samples, got {t.shape[0]}")
    q, qd, qdd, u = _accelerations(t, q, qd, u, qdd, sampled, smoothing)
    K = q.shape[0]
    base = model.base_parameters(seed=seed)
    p = base.size
    if K * n < p:
        raise ValueError(f"data: {K} usable samples give {K * n} equations for {p} base parameters; expected more")
    kernel = model.kernel()
    W = np.empty((K * n, p))
    with np.errstate(all="ignore"):  # an overflow is refused below, naming the data
        for k in range(K):
            W[k * n : (k + 1) * n] = kernel.regressor(q[k], qd[k], qdd[k])[:, base.independent]
    _check_scale(W, q, qd, qdd, u, n)
    U = u.reshape(-1)
    dof = max(K * n - p, 1)
    with np.errstate(all="ignore"):  # a result that leaves float64 is refused below
        sigma = np.ones(n) if sigma_given is None or isinstance(sigma_given, str) else sigma_given
        theta_b, cov, chi2, cond, Ww, Uw = _least_squares(W, U, sigma, K, n, p)
        if isinstance(sigma_given, str):  # "estimate": sigma_j from the ordinary fit's residual
            rms0 = np.sqrt(np.mean((U - W @ theta_b).reshape(K, n) ** 2, axis=0) * K * n / dof)
            # a joint that fits exactly shares the others' weight (all exact: ordinary least squares)
            sigma = np.where(rms0 > 0, rms0, float(rms0.max())) if rms0.max() > 0 else np.ones(n)
            theta_b, cov, chi2, cond, Ww, Uw = _least_squares(W, U, sigma, K, n, p)
        s2 = 1.0 if isinstance(sigma_given, np.ndarray) else chi2 / dof
        cov = s2 * cov
        stderr = np.sqrt(np.maximum(np.diag(cov), 0.0))
        resid = U - W @ theta_b
        rel_unc = float(np.linalg.norm(resid) / max(np.linalg.norm(U), np.finfo(float).tiny))
    if not (np.isfinite(rel_unc) and np.all(np.isfinite(theta_b)) and np.isfinite(chi2)):
        raise ValueError(f"data: the least squares do not stay finite in float64 (|u| up to {np.abs(u).max():.3g} N m, "
                         f"|qd| up to {np.abs(qd).max():.3g}, |qdd| up to {np.abs(qdd).max():.3g}); expected data of "
                         "physical size")
    message = f"{p} base parameters from {K} samples; cond(W) = {cond:.3g}"
    from ._identify_physical import unphysical_links

    bad_prior = tuple(model.joint_names[k] for k in unphysical_links(model.parameters, n))
    if bad_prior:
        message += f"; the model's own link(s) of {', '.join(bad_prior)} are not physical (pseudo-inertia not PSD)"
    projected, problem = _projection(model, base, theta_b)
    if not physical:
        message += f"; relative residual {rel_unc:.3g}"
        if projected is None:
            message += f"; no physical robot has these base parameters near the model's other values ({problem})"
        return IdentificationResult(
            robot=projected, base_parameters=theta_b, base_names=base.names, standard_errors=stderr,
            condition_number=cond, residual_rms=np.sqrt(np.mean(resid.reshape(K, n) ** 2, axis=0)),
            relative_residual=rel_unc, n_samples=K, message=message, unconstrained_base_parameters=theta_b,
            covariance=cov, unconstrained_relative_residual=rel_unc, unconstrained_physical=projected is not None,
            physical_distance=0.0, largest_shift=0.0, torque_noise=sigma, unphysical_prior_links=bad_prior,
            solver_status="none")
    from ._identify_physical import physical_fit

    # the RMS of the weighted regressor's armature, damping and Coulomb columns: diag(qdd), diag(qd), diag(sign qd)
    tail_rms = np.concatenate([np.linalg.norm(x / sigma, axis=0) for x in (qdd, qd, np.sign(qd))]) / np.sqrt(K * n)
    theta, status = physical_fit(Ww, Uw, base.P, model.parameters, n, margin=margin, tail_rms=tail_rms)
    robot = model.with_parameters(theta)
    theta_c = base.P @ robot.parameters
    resid_c = U - W @ theta_c
    rel = float(np.linalg.norm(resid_c) / max(np.linalg.norm(U), np.finfo(float).tiny))
    shift = theta_b - theta_c
    with np.errstate(all="ignore"):
        fisher = np.linalg.pinv(cov)
        distance = float(np.sqrt(max(shift @ fisher @ shift, 0.0)))
        largest = float(np.max(np.abs(shift) / np.where(stderr > 0, stderr, np.inf), initial=0.0))
    message += f"; relative residual {rel:.3g} (least squares {rel_unc:.3g})"
    already = projected is not None or rel - rel_unc <= _ROUND_OFF_FIT
    if already:
        message += "; the least-squares estimate is physical" + ("" if projected is not None else " to round-off")
    else:
        message += (f"; the least-squares estimate is not physical ({problem}): the nearest physical robot is "
                    f"{distance:.3g} standard errors from it")
    return IdentificationResult(
        robot=robot, base_parameters=theta_c, base_names=base.names, standard_errors=stderr, condition_number=cond,
        residual_rms=np.sqrt(np.mean(resid_c.reshape(K, n) ** 2, axis=0)), relative_residual=rel, n_samples=K,
        message=message, unconstrained_base_parameters=theta_b, covariance=cov, unconstrained_relative_residual=rel_unc,
        unconstrained_physical=already, physical_distance=distance, largest_shift=largest,
        torque_noise=sigma, unphysical_prior_links=bad_prior, solver_status=status)
