"""Physically consistent identification: least squares over the physical parameter set, an SDP.

The data fix the base parameters ``theta_b = P theta`` only. Over the full
standard vector theta (13 n: 10 per link, then armature, damping, Coulomb)
this solves, in two semidefinite programs,

    1.  r* = min | L (W_b P theta - U) |
        subject to  J_k(theta) - diag(margin, margin, margin, 0)  PSD   for each link k,
                    armature, damping, Coulomb >= 0;
    2.  min | D^-1 (theta - theta_0) |  subject to the same and
        | L (W_b P theta - U) | <= r* (1 + 1e-6) + 1e-9 |U|,

with L the per-joint weights (1 / sigma_j), W_b the stacked base regressor, D
the prior's size of each parameter and J_k the link's pseudo-inertia
(Wensing, Kim and Slotine 2017; Sousa and Cortesao 2014):

    J = [[Sigma, h], [h', m]],   Sigma = 0.5 tr(I) 1 - I,   h = m c,

I the inertia about the joint origin: J is the second-moment matrix
``integral of [x; 1][x; 1]' dm`` of the body, PSD exactly when some mass
distribution (a density, possibly on a plane, a line or points) has these ten
numbers; its Schur complement ``Sigma - h h' / m`` is the second moment about
the centre of mass, so ``margin`` is a lower bound [kg m^2] on each body's
central second moments ``s_i``. The first program is the best physical fit;
the second picks, among the robots that fit as well, the one nearest the
prior (the directions the data cannot see stay at the prior where they can).

The data term is compressed by a QR factorisation (``L W_b / cn = Q R``, cn the
column norms), so the programs have p rows in their objective, whatever the
number of samples; the variables are scaled by D and each J_k by a congruence
``T J T`` (T = diag(1/(l sqrt m), ..., 1/sqrt m) from the prior's mass m and
radius l). Clarabel's interior point meets the active constraints only to
its tolerance (~1e-9): a last least squares on the face of the physical set
the solution lies on (:func:`_polish`) gives the remaining digits.
"""

from __future__ import annotations

import warnings

import numpy as np

__all__ = ["physical_fit", "pseudo_inertia", "link_from_pseudo_inertia", "unphysical_links"]

_MASS_FLOOR = 1e-3  # a massless link in the prior is scaled as 1e-3 of the heaviest link
_TAIL_FLOOR = 1e-3  # a zero armature / damping / Coulomb prior is scaled to explain 1e-3 of the torque
_SOLVER_TOL = 1e-10  # Clarabel's gap and feasibility tolerances (scaled problem)
_MAX_ITER = 500  # Clarabel iterations per program (it needs ~30-60 here)
# a scaled eigenvalue (relative) or tail below this is a constraint met exactly; each is tried, the best fit kept
_ACTIVE = (1e-3, 1e-4, 1e-5, 1e-6, 1e-8, 1e-10)
_PHYSICAL_ROUNDOFF = 1e-12  # eigenvalue round-off of a polished J (relative)
_KEEP_PULL = 2e-6  # the pulled solution is kept while it fits within this (relative) of the best
_KEEP_PULL_ABS = 1e-13  # ... or this much of |z| = 1 (round-off of a perfect fit)
_PRIOR_ROUNDOFF = 1e-9  # as the robot's own triangle check (robot/_uncertain.py)
_MASSLESS = 1e-12  # a mass this small against the link's scale is zero
_FIT_SLACK = 1e-9  # the second solve may give up this much (of |z| = 1) of the best fit ...
_FIT_SLACK_RELATIVE = 1e-6  # ... and this much of it (a rise of 2e-6 in chi^2: nothing against noise)


def pseudo_inertia(p: np.ndarray) -> np.ndarray:
    """The 4 x 4 pseudo-inertia of a link's 10 dynamic parameters (m, h, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)."""
    m, h = p[0], p[1:4]
    I = np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])
    J = np.empty((4, 4))
    J[:3, :3] = 0.5 * np.trace(I) * np.eye(3) - I
    J[:3, 3] = J[3, :3] = h
    J[3, 3] = m
    return J


def unphysical_links(theta: np.ndarray, n: int) -> list[int]:
    """Indices of the links whose pseudo-inertia has an eigenvalue below -1e-9 of its largest (round-off)."""
    bad = []
    for k in range(n):
        lam = np.linalg.eigvalsh(pseudo_inertia(theta[10 * k : 10 * k + 10]))
        if lam[0] < -_PRIOR_ROUNDOFF * max(float(np.abs(lam).max()), np.finfo(float).tiny):
            bad.append(k)
    return bad


def link_from_pseudo_inertia(J: np.ndarray) -> np.ndarray:
    """The 10 dynamic parameters of a pseudo-inertia (inverse of :func:`pseudo_inertia`): I = tr(Sigma) 1 - Sigma."""
    S = 0.5 * (J[:3, :3] + J[:3, :3].T)
    I = np.trace(S) * np.eye(3) - S
    return np.array([J[3, 3], *J[:3, 3], I[0, 0], I[0, 1], I[1, 1], I[0, 2], I[1, 2], I[2, 2]])


def _scales(theta0: np.ndarray, n: int, tail_rms: np.ndarray,
            U: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """D (13 n,) the size of each parameter, and per link the congruence factors (a, b) of T = diag(a, a, a, b)."""
    masses = theta0[0 : 10 * n : 10]
    m_ref = np.maximum(masses, _MASS_FLOOR * max(float(masses.max(initial=0.0)), 1.0))
    ell = np.empty(n)
    for k in range(n):
        tr = float(np.trace(pseudo_inertia(theta0[10 * k : 10 * k + 10])[:3, :3]))
        ell[k] = np.sqrt(tr / masses[k]) if masses[k] > 0 and tr > 0 else np.nan
    typical = float(np.nanmedian(ell)) if np.isfinite(ell).any() else 1.0
    ell = np.where(np.isfinite(ell) & (ell > 1e-3 * typical), ell, typical)
    D = np.empty(13 * n)
    for k in range(n):
        D[10 * k] = m_ref[k]
        D[10 * k + 1 : 10 * k + 4] = m_ref[k] * ell[k]
        D[10 * k + 4 : 10 * k + 10] = m_ref[k] * ell[k] ** 2
    tails = theta0[10 * n :]
    rms_u = float(np.sqrt(np.mean(U**2))) if U.size else 1.0
    col_rms = tail_rms
    for block in range(3):
        sl = slice(block * n, (block + 1) * n)
        size = np.abs(tails[sl])
        biggest = float(size.max(initial=0.0))
        data = np.where(col_rms[sl] > 0, _TAIL_FLOOR * rms_u / np.where(col_rms[sl] > 0, col_rms[sl], 1.0), 1.0)
        D[10 * n + block * n : 10 * n + (block + 1) * n] = np.where(size > 0, size, _TAIL_FLOOR * biggest if biggest > 0
                                                                    else data)
    D = np.where(D > 0, D, 1.0)
    return D, 1.0 / (ell * np.sqrt(m_ref)), 1.0 / np.sqrt(m_ref)


def physical_fit(Wb: np.ndarray, U: np.ndarray, P: np.ndarray, theta0: np.ndarray, n: int, *,
                 margin: float, tail_rms: np.ndarray) -> tuple[np.ndarray, str]:
    """theta (13 n,) of the SDP in the module docstring; ``Wb``, ``U`` already weighted. Returns (theta, status).

    Raises ``RuntimeError`` when Clarabel reports anything but an optimal (or
    almost optimal) solution: the problem is always feasible (theta = 0 with
    margin 0, or a point mass with second moments ``margin``), so that is a
    numerical failure, said with the solver's status.
    """
    import cvxpy as cp

    p_all = 13 * n
    D, a, b = _scales(theta0, n, tail_rms, U)
    cn = np.linalg.norm(Wb, axis=0)
    cn = np.where(cn > 0, cn, 1.0)
    Wn = Wb / cn
    R = np.linalg.qr(Wn, mode="r")
    Q_U = np.linalg.lstsq(R.T, Wn.T @ U, rcond=None)[0]  # Q' U without forming Q
    scale = max(float(np.linalg.norm(Q_U)), np.finfo(float).tiny)
    A = (R * cn) @ P * D / scale  # W_b x = Q R (cn * x)
    z = Q_U / scale
    xi0 = theta0 / D

    xi = cp.Variable(p_all)
    theta = cp.multiply(D, xi)
    constraints = [xi[10 * n :] >= 0]
    for k in range(n):
        t = theta[10 * k : 10 * k + 10]
        m, hx, hy, hz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz = (t[i] for i in range(10))
        aa, ab, bb = a[k] ** 2, a[k] * b[k], b[k] ** 2
        ma = aa * margin
        J = cp.bmat([
            [aa * 0.5 * (-Ixx + Iyy + Izz) - ma, -aa * Ixy, -aa * Ixz, ab * hx],
            [-aa * Ixy, aa * 0.5 * (Ixx - Iyy + Izz) - ma, -aa * Iyz, ab * hy],
            [-aa * Ixz, -aa * Iyz, aa * 0.5 * (Ixx + Iyy - Izz) - ma, ab * hz],
            [ab * hx, ab * hy, ab * hz, bb * m],
        ])
        S = cp.Variable((4, 4), PSD=True)
        constraints.append(S == J)
    # the norm, not its square: the solver's tolerance is then on the residual itself
    fit = cp.norm(A @ xi - z, 2)
    first = cp.Problem(cp.Minimize(fit), constraints)
    best = _solve(first, "the fit")
    status_1 = str(first.status)
    # the interior point ends in the relative interior of the optimal set: its face is the one to polish on
    xi_1, face = _polish(_clip(D * np.asarray(xi.value, dtype=float), n, a, b, margin) / D, A, z, D, n, a, b, margin)
    # among the physical robots that fit as well (to the solver's tolerance), the one nearest the prior
    bound = best * (1.0 + _FIT_SLACK_RELATIVE) + _FIT_SLACK
    try:
        status = _solve(cp.Problem(cp.Minimize(cp.norm(xi - xi0, 2)), constraints + [fit <= bound]),
                        "the prior's pull", status=True)
    except RuntimeError:  # the best fit stands; the prior's pull is then made on its face alone
        status, xi_2 = f"{status_1} (the prior's pull did not converge: made on the best fit's face)", None
    else:
        xi_2, _ = _polish(_clip(D * np.asarray(xi.value, dtype=float), n, a, b, margin) / D, A, z, D, n, a, b,
                          margin)
    fit_1 = float(np.linalg.norm(A @ xi_1 - z))
    if xi_2 is not None and float(np.linalg.norm(A @ xi_2 - z)) <= fit_1 * (1.0 + _KEEP_PULL) + _KEEP_PULL_ABS:
        xi_c = xi_2
    else:  # the pull's slack let it leave the best fit's face: pull toward the prior on that face instead
        xi_c = _pull_on_face(xi_1, face, A, xi0, D, n, a, b, margin)
    theta_p = D * xi_c
    for k in range(n):  # a (numerically) massless link: its first moment is round-off too (|h|^2 <= m tr Sigma)
        if theta_p[10 * k] <= _MASSLESS * D[10 * k]:
            theta_p[10 * k : 10 * k + 4] = 0.0
    return theta_p, status


def _scaled_J(xi: np.ndarray, D: np.ndarray, k: int, a: np.ndarray, b: np.ndarray, margin: float) -> np.ndarray:
    J = pseudo_inertia(D[10 * k : 10 * k + 10] * xi[10 * k : 10 * k + 10])
    J[:3, :3] -= margin * np.eye(3)
    T = np.array([a[k], a[k], a[k], b[k]])
    return J * np.outer(T, T)


def _J_map(D: np.ndarray, k: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The linear map xi[10k:10k+10] -> vec(scaled J_k) (margin aside), shape (16, 10)."""
    G = np.empty((16, 10))
    T = np.array([a[k], a[k], a[k], b[k]])
    for i in range(10):
        e = np.zeros(10)
        e[i] = D[10 * k + i]
        J = pseudo_inertia(e)
        J[3, 3] = e[0]
        G[:, i] = (J * np.outer(T, T)).reshape(-1)
    return G


def _polish(xi: np.ndarray, A: np.ndarray, z: np.ndarray, D: np.ndarray, n: int, a: np.ndarray, b: np.ndarray,
            margin: float) -> np.ndarray:
    """Least squares on the face of the physical set the SDP's solution lies on: the solver's last digits.

    An interior-point solution meets the active constraints only to its
    tolerance. Here each link's scaled J keeps its (numerically) zero
    eigenvectors V_0 as exact constraints ``J V_0 = 0`` and each zero tail
    stays 0: a linear subspace, on which the data term is an ordinary least
    squares, solved with the smallest step (the unidentifiable directions
    stay where the SDP put them). The step is kept, shortened by halves if
    needed, only where it stays physical and fits better; else the SDP's
    solution is returned as it is. Returns the point and its face's basis
    (None when no step was kept).
    """
    best, best_fit, best_face = xi, float(np.linalg.norm(A @ xi - z)), None
    for active in _ACTIVE:
        rows = []
        for k in range(n):
            lam, V = np.linalg.eigh(_scaled_J(xi, D, k, a, b, margin))
            V0 = V[:, lam <= active * max(float(lam.max()), 1.0)]
            if V0.shape[1]:
                G = _J_map(D, k, a, b).reshape(4, 4, 10)
                block = np.einsum("ijp,jr->irp", G, V0).reshape(-1, 10)  # (J V0) as a function of xi_k
                E = np.zeros((block.shape[0], 13 * n))
                E[:, 10 * k : 10 * k + 10] = block
                rows.append(E)
        tails = np.nonzero(xi[10 * n :] <= active)[0] + 10 * n
        if tails.size:
            E = np.zeros((tails.size, 13 * n))
            E[np.arange(tails.size), tails] = 1.0
            rows.append(E)
        if rows:
            E = np.vstack(rows)
            _, sv, Vt = np.linalg.svd(E)
            rank = int(np.sum(sv > 1e-12 * sv[0]))
            N = Vt[rank:].T
            start = N @ (N.T @ xi)  # xi moved onto the face
        else:
            N, start = np.eye(13 * n), xi
        if N.shape[1] == 0:
            continue
        y = np.linalg.lstsq(A @ N, z - A @ start, rcond=None)[0]
        step = start + N @ y - xi
        for _ in range(30):
            trial = xi + step
            fit = float(np.linalg.norm(A @ trial - z))
            if fit < best_fit and _physical(trial, D, n, a, b, margin):
                best, best_fit, best_face = trial, fit, N
                break
            step = 0.5 * step
    return best, best_face


def _pull_on_face(xi: np.ndarray, face, A: np.ndarray, xi0: np.ndarray, D: np.ndarray, n: int, a: np.ndarray,
                  b: np.ndarray, margin: float) -> np.ndarray:
    """Move ``xi`` toward the prior along its face without changing the fit (A xi), as far as it stays physical."""
    if face is None:
        return xi
    AN = A @ face
    _, sv, Vt = np.linalg.svd(AN)
    rank = int(np.sum(sv > 1e-12 * sv[0])) if sv.size else 0
    M = face @ Vt[rank:].T  # directions on the face the data do not see
    if M.shape[1] == 0:
        return xi
    step = M @ np.linalg.lstsq(M, xi0 - xi, rcond=None)[0]
    for _ in range(30):
        if _physical(xi + step, D, n, a, b, margin):
            return xi + step
        step = 0.5 * step
    return xi


def _physical(xi: np.ndarray, D: np.ndarray, n: int, a: np.ndarray, b: np.ndarray, margin: float) -> bool:
    if np.any(xi[10 * n :] < 0):
        return False
    for k in range(n):
        lam = np.linalg.eigvalsh(_scaled_J(xi, D, k, a, b, margin))
        if lam[0] < -_PHYSICAL_ROUNDOFF * max(float(lam[-1]), 1.0):
            return False
    return True


def _solve(problem, what: str, status: bool = False):
    """Solve with Clarabel; the optimal value (or the status); RuntimeError when it fails."""
    import cvxpy as cp

    try:
        with warnings.catch_warnings():  # "may be inaccurate": the status says so, and the fit is polished after
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=cp.CLARABEL, tol_gap_abs=_SOLVER_TOL, tol_gap_rel=_SOLVER_TOL,
                          tol_feas=_SOLVER_TOL, max_iter=_MAX_ITER)
    except cp.error.SolverError as exc:
        raise RuntimeError(f"the physically consistent fit failed in Clarabel at {what} ({exc}); physical=False "
                           "gives the unconstrained fit") from None
    if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or problem.value is None:
        raise RuntimeError(f"the physically consistent fit did not converge at {what} (Clarabel: {problem.status}); "
                           "expected an optimal solution of a feasible SDP: physical=False gives the unconstrained fit")
    return str(problem.status) if status else float(problem.value)


def _clip(theta: np.ndarray, n: int, a: np.ndarray, b: np.ndarray, margin: float) -> np.ndarray:
    """Remove the solver's round-off from the constraints: clip each scaled J_k's eigenvalues and the tails at 0."""
    theta = theta.copy()
    for k in range(n):
        J = pseudo_inertia(theta[10 * k : 10 * k + 10])
        J[:3, :3] -= margin * np.eye(3)
        T = np.array([a[k], a[k], a[k], b[k]])
        lam, V = np.linalg.eigh(J * np.outer(T, T))
        lam = np.maximum(lam, 0.0)
        J = (V * lam) @ V.T / np.outer(T, T)
        J[:3, :3] += margin * np.eye(3)
        theta[10 * k : 10 * k + 10] = link_from_pseudo_inertia(J)
    theta[10 * n :] = np.maximum(theta[10 * n :], 0.0)
    return theta
