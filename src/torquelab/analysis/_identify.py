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

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .._validation import check_int, strict_kwargs
from ..robot import check_robot

__all__ = ["IdentificationResult", "identify"]

_FLOOR = 1e-3  # relative weight of a parameter that is zero in the model (it may still have to move)


@dataclass(frozen=True, eq=False)
class IdentificationResult:
    """What :func:`identify` estimated, and how well the data determined it.

    Attributes
    ----------
    robot : Robot or None
        The model with the estimated base parameters: the smallest change
        of the model's theta that gives ``P theta = theta_b`` (absolute, or
        else relative to each parameter's size), the unidentifiable
        directions kept from the prior model; None when neither is a
        physical robot (``message`` says which check failed).
    base_parameters : ndarray, shape (p,)
        theta_b, the least-squares estimate.
    base_names : tuple of str
        Their names (combinations of the standard parameters).
    standard_errors : ndarray, shape (p,)
        ``sigma sqrt(diag((W'W)^-1))``, sigma the residual's standard deviation.
    condition_number : float
        cond(W) of the column-normalised stacked regressor (scale free): large
        means a poorly exciting trajectory.
    residual_rms : ndarray, shape (n,)
        RMS of ``u - W theta_b`` per joint [N m].
    relative_residual : float
        ``|U - W theta_b| / |U|``.
    n_samples : int
        Samples used.
    message : str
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


@strict_kwargs
def identify(model, data, *, smoothing=None, seed=0) -> IdentificationResult:
    """Estimate the base parameters of ``model``'s kinematics from a run by least squares.

    Parameters
    ----------
    model : Robot
        The kinematics (and the prior for the unidentifiable directions).
    data : Result or mapping
        A Result of a run on the real (or simulated) robot, or a mapping with
        ``"t"`` (T,) [s], ``"q"``, ``"qd"``, ``"u"`` (T, n) and optionally
        ``"qdd"`` (T, n) (then used as it is).
    smoothing : int, optional
        Savitzky-Golay window (odd, >= 5 samples) for qd and qdd from noisy
        data on a uniform time grid; default none (see the module docstring).
    seed : int
        For :meth:`Robot.base_parameters`, >= 0.

    Returns
    -------
    IdentificationResult

    Raises
    ------
    ValueError
        For data of another robot (q not (T, n)), too few usable samples,
        or data whose regressor or torques exceed ``MAX_DATA_MAGNITUDE``
        (1e150: the least squares square them) or whose solution leaves
        float64, naming the field.
    """
    model = check_robot(model, "model")
    n = model.n
    t, q, qd, u, qdd, sampled = _arrays(data, n)
    if t.shape[0] < 3:
        raise ValueError(f"data: expected at least 3 samples, got {t.shape[0]}")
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
    q, qd, qdd, u = q[finite], qd[finite], qdd[finite], u[finite]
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
    norms = np.linalg.norm(W, axis=0)
    Wn = W / np.where(norms > 0, norms, 1.0)
    sv = np.linalg.svd(Wn, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
    with np.errstate(all="ignore"):  # a result that leaves float64 is refused below
        sol = np.linalg.lstsq(Wn, U, rcond=None)[0]
        theta_b = sol / np.where(norms > 0, norms, 1.0)
        resid = U - W @ theta_b
        dof = max(K * n - p, 1)
        sigma2 = float(resid @ resid) / dof
        cov_diag = np.diag(np.linalg.pinv(Wn.T @ Wn)) / np.where(norms > 0, norms, 1.0) ** 2
        stderr = np.sqrt(sigma2 * cov_diag)
        rms = np.sqrt(np.mean(resid.reshape(K, n) ** 2, axis=0))
        rel = float(np.linalg.norm(resid) / max(np.linalg.norm(U), np.finfo(float).tiny))
    if not (np.isfinite(rel) and np.all(np.isfinite(theta_b)) and np.isfinite(sigma2)):
        raise ValueError(f"data: the least squares do not stay finite in float64 (|u| up to {np.abs(u).max():.3g} N m, "
                         f"|qd| up to {np.abs(qd).max():.3g}, |qdd| up to {np.abs(qdd).max():.3g}); expected data of "
                         "physical size")
    theta0 = model.parameters
    message = f"{p} base parameters from {K} samples; cond(W) = {cond:.3g}; relative residual {rel:.3g}"
    robot, problems = None, []
    # the smallest change of theta with P theta = theta_b: first in absolute terms, then relative to
    # the model's own values (each parameter moves in proportion to its size, zeros stay zero)
    for weight in (np.ones(theta0.size), theta0**2 + (_FLOOR * np.abs(theta0).max()) ** 2):
        PD = base.P * weight
        try:
            theta = theta0 + PD.T @ np.linalg.solve(PD @ base.P.T, theta_b - base.P @ theta0)
            robot = model.with_parameters(theta)
            break
        except (ValueError, np.linalg.LinAlgError) as exc:
            problems.append(str(exc))
    if robot is None:
        message += f"; no physical robot has these base parameters near the model's other values ({problems[-1]})"
    return IdentificationResult(robot=robot, base_parameters=theta_b, base_names=base.names, standard_errors=stderr,
                                condition_number=cond, residual_rms=rms, relative_residual=rel, n_samples=K,
                                message=message)
