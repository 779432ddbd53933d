"""Adaptive control: adaptive inverse dynamics and Slotine-Li (SHV 8.4-8.5), estimates in the state z.

Both laws estimate the 13 n standard parameters theta of ``Robot.parameters``
(10 inertial parameters per link, then armature, damping and Coulomb per
joint), starting from the controller's model: ``theta_hat(0) = model.parameters``.
The estimate is the controller state ``z`` (named ``theta_hat[<parameter>]``),
so a Result carries it over time: ``result.theta_hat`` (T, 13 n), columns
``result.theta_hat_names``. Only the base combinations ``P theta``
(:meth:`torquelab.Robot.base_parameters`) can converge to the truth, and only
under a persistently exciting reference (e.g. :func:`torquelab.trajectory.fourier`);
under a constant setpoint the tracking error still goes to zero but the
estimate stops wherever it is.

**Slotine-Li.** ``v = qd_des - Lambda e``, ``r = qd - v = edot + Lambda e``,
``u = Y(q, qd, v, vdot) theta_hat - K r``, ``theta_hat' = -Gamma^-1 Y' r``. The
plant gives ``M rdot + C r + B r + K r = Y theta_tilde`` (theta_tilde = theta_hat - theta),
so ``V = 1/2 r'Mr + e' Lambda K e + 1/2 theta_tilde' Gamma theta_tilde`` has
``Vdot = -edot' K edot - e' Lambda K Lambda e - r' B r <= 0`` (Mdot - 2C skew
symmetric; Lambda K symmetric) — :func:`torquelab.analysis.slotine_li_lyapunov`.
It needs no acceleration measurement.

**Projection** (``SlotineLi(..., projection=True, control_period=T)``): the
estimate is kept physically consistent at every sample, as a discrete state
update ``theta_next = Pi(theta_hat + T theta_hat')``. ``Pi`` projects each
link's 10 parameters onto the set of realisable rigid bodies — its 4x4
pseudo-inertia ``J = [[tr(I_o)/2 1 - I_o, m c], [(m c)', m]]`` positive
semi-definite (Wensing, Kim & Slotine 2017: exactly the parameters some
non-negative mass distribution has) — by clipping J's negative eigenvalues,
the nearest such J in the Frobenius norm, and clips the armature, damping and
Coulomb estimates at zero. Both sets are convex, so ``Pi`` never moves an
estimate away from the true parameters in that norm; the Lyapunov argument
holds exactly when Gamma is a multiple of the identity in the same
coordinates, approximately otherwise. A model whose own data is not
realisable (Corke's lumped Puma links 1 and 3) is projected at the first sample.

**Adaptive inverse dynamics.** ``u = M_hat(q) a + N_hat(q, qd) = Y(q, qd, qd, a) theta_hat``,
``a = qdd_des - Kp e - Kd edot``. On the plant ``M_hat (qdd - a) = Y(q, qd, qdd) theta_tilde``,
so with x = [e; edot], ``A' P + P A = -Q``:
``xdot = A x + B M_hat^-1 Y(q, qd, qdd) theta_tilde``, and the update
``theta_hat' = -Gamma^-1 Y(q, qd, qdd)' M_hat^-1 B' P x`` makes
``V = x'Px + theta_tilde' Gamma theta_tilde`` decrease, ``Vdot = -x'Qx``. Unlike
the other laws it needs the **joint acceleration** qdd and the inverse of
the *estimated* inertia matrix. The reference's acceleration is known; only
the error's is measured, by a filtered derivative of the velocity error in
the law's state: ``w' = (edot - w) / tau``, ``qdd_f = qdd_des + (edot - w) /
tau`` (a first-order filter of bandwidth 1 / tau on the error's
acceleration), w(0) = 0, which is edot(0) on a run started on the
reference. With it ``Vdot = -x'Qx + 2 s' M_tilde (qdd - qdd_f)``, s = M_hat^-1
B'P x, ``M_tilde = M(q; theta_tilde)`` (since ``[Y(qdd) - Y(qdd_f)] theta_tilde
= M(q; theta_tilde)(qdd - qdd_f)``): the filter's lag, which
:func:`torquelab.analysis.adaptive_filter_lag` evaluates along a run. Filtering
the whole measured velocity instead (from w(0) = 0) puts the reference's
jerk into the lag (tau qddd_des, a term linear in the error, not quadratic)
and a fake acceleration qd(0) / tau into the first update: at Gamma = 0.05 on
the two-link arm it raised V by 20 % (tau = 5 ms), the estimate left the set
where M_hat is positive definite and the run stopped (issue 21). A singular
``M_hat`` stops the run (the estimate left the physical set); with
``projection=True`` the estimate stays physical at every sample, as
Slotine-Li's, and the filter is discretised exactly (``w_next = w + (1 -
exp(-T / tau)) (edot - w)``, ``qdd_f = qdd_des + (w_next - w) / T``).
"""

from __future__ import annotations

import numpy as np

import math

from .._compiled_linalg import lu_solve, matvec
from .._jit import jit
from .._validation import check_finite_scalar, check_matrix, strict_kwargs
from ..robot import check_robot
from ..robot._compiled_dynamics import _crba
from ..robot._compiled_kinematics import (_inertia_from_parameters, passivity_kinematics, passivity_torque,
                                          passivity_transpose)
from ._compiled import CompiledLaw
from ._compiled_projection import project_physical_into
from ._gains import error_system_P, spd_gain
from .robust import passivity_errors

__all__ = ["AdaptiveInverseDynamics", "SlotineLi", "slotine_li_step", "adaptive_step", "gamma_apply",
           "gamma_rows", "physical_metric"]


def gamma_rows(gamma_inverse: np.ndarray) -> tuple[bool, np.ndarray]:
    """:func:`gamma_apply`'s form of Gamma^-1: (True, its diagonal) when it is diagonal, else (False, the matrix)."""
    G = np.asarray(gamma_inverse, dtype=float)
    if np.count_nonzero(G - np.diag(np.diag(G))) == 0:
        return True, np.ascontiguousarray(np.diag(G)).reshape(1, -1)
    return False, np.ascontiguousarray(G)


@jit
def gamma_apply(diagonal, G, w, out):
    """out = -Gamma^-1 w: G's row 0 the diagonal of a diagonal Gamma^-1 (m products instead of m^2: 91^2 on the
    panda, ~4 us a step), else the (m, m) matrix."""
    m = w.shape[0]
    if diagonal:
        for j in range(m):
            out[j] = -(G[0, j] * w[j])
    else:
        matvec(G.ravel(), 0, m, m, w, out)
        for j in range(m):
            out[j] = -out[j]


@jit
def slotine_li_step(t, q, qd, ref, z, p, K, u, z_out):
    """u = Y(q, qd, v, vdot) theta_hat - K r, theta_hat' = -Gamma^-1 Y' r (with projection: the next estimate
    Pi(theta_hat + T theta_hat'), as a discrete update).

    p = (Lambda (n, n), K (n, n), diagonal Gamma^-1?, Gamma^-1 rows, (projection, T)).
    """
    lam, kd, diagonal, G, proj = p
    n = q.shape[0]
    m = 13 * n
    S = K[5]
    e, ed, vr, vdot, r, tmp = S[0], S[1], S[2], S[3], S[4], S[5]
    passivity_errors(q, qd, ref, lam, e, ed, vr, vdot, r, tmp)
    w = K[6][0]
    passivity_kinematics(K[0], K[1], q, qd, vr, vdot, r)
    passivity_transpose(K[0], K[1], qd, vr, vdot, r, w)
    passivity_torque(K[0], K[1], z, qd, vr, vdot, u)
    gamma_apply(diagonal, G, w, z_out)
    matvec(kd.ravel(), 0, n, n, r, tmp)
    for j in range(n):
        u[j] = u[j] - tmp[j]
    if proj[0] != 0.0:
        T = proj[1]
        finite = True
        for j in range(m):
            z_out[j] = z[j] + T * z_out[j]
            finite = finite and math.isfinite(z_out[j])
        if finite:  # else the run stops and names the entry
            project_physical_into(z_out, n, z_out)


@jit
def adaptive_step(t, q, qd, ref, z, p, K, u, z_out):
    """Adaptive inverse dynamics (see the module docstring); z = [theta_hat (13 n); w (n)].

    u = Y(q, qd, qd, a) theta_hat; s = M_hat^-1 B'P x with M_hat = M(q; theta_hat) (CRBA on the estimate);
    theta_hat' = -Gamma^-1 Y(q, qd, qd, qdd_f)' s, qdd_f = qdd_des + (edot - w) / tau, w' = (edot - w) / tau.
    With projection (a discrete update at period T) tau is the effective T / (1 - exp(-T / tau)) and the next
    state is [Pi(theta_hat + T theta_hat'); w + T w'] (w + (1 - exp(-T / tau)) (edot - w): exact under the hold).
    p = (Kp (n, n), Kd (n, n), B'P (n, 2 n), (tau, projection, T), diagonal Gamma^-1?, Gamma^-1 rows).
    """
    kp, kd, BP, tau_row, diagonal, G = p
    n = q.shape[0]
    m = 13 * n
    S = K[5]
    e, ed, a, tmp, tmp2, bpx, sol, qddf = S[0], S[1], S[2], S[3], S[4], S[5], S[6], S[7]
    for j in range(n):
        e[j], ed[j] = q[j] - ref[0, j], qd[j] - ref[1, j]
    matvec(kp.ravel(), 0, n, n, e, tmp)
    matvec(kd.ravel(), 0, n, n, ed, tmp2)
    for j in range(n):
        a[j] = ref[2, j] - tmp[j] - tmp2[j]
    model, ws = K[0], K[1]
    passivity_kinematics(model, ws, q, qd, qd, a, a)
    passivity_torque(model, ws, z, qd, qd, a, u)
    tau = tau_row[0]  # with projection, the effective T / (1 - exp(-T / tau_filter))
    for j in range(n):  # qdd_f = qdd_des + the filtered derivative of edot (w the filter state, w(0) = 0 = edot(0))
        qddf[j] = ref[2, j] + (ed[j] - z[m + j]) / tau
    # M_hat: the composite-rigid-body algorithm on the estimate's inertias and armature
    frame = model[2]
    est = np.empty((n, 21))
    for i in range(n):
        _inertia_from_parameters(frame, i, z, 10 * i, est[i])
    M = K[2][5]
    _crba(model, ws, q, M, est, z[10 * n: 11 * n])
    for j in range(n):  # B'P [e; edot]
        acc = 0.0
        for c in range(n):
            acc += BP[j, c] * e[c] + BP[j, n + c] * ed[c]
        bpx[j] = acc
    if not lu_solve(M, bpx, sol):
        for j in range(n):
            sol[j] = np.nan  # M_hat singular: the run stops, naming the states
    w = K[6][0]
    passivity_kinematics(model, ws, q, qd, qd, qddf, sol)
    passivity_transpose(model, ws, qd, qd, qddf, sol, w)
    gamma_apply(diagonal, G, w, z_out[:m])
    for j in range(n):
        z_out[m + j] = (ed[j] - z[m + j]) / tau
    if tau_row[1] != 0.0:
        T = tau_row[2]
        finite = True
        for j in range(m + n):
            z_out[j] = z[j] + T * z_out[j]
            finite = finite and math.isfinite(z_out[j])
        if finite:  # else the run stops and names the entry
            project_physical_into(z_out[:m], n, z_out[:m])


def _gamma_inverse(gamma: np.ndarray) -> np.ndarray:
    return np.linalg.inv(gamma)


def physical_metric(n: int) -> np.ndarray:
    """W, shape (13 n, 13 n): the metric in which the physical projection is the nearest point, ``|J(theta)|_F^2 =
    theta' W theta`` per link (J the pseudo-inertia, see the module docstring), the identity on armature, damping
    and Coulomb.

    With ``gamma = c * physical_metric(n)`` (c > 0) the projection is
    non-expansive in the Lyapunov function's ``theta_tilde' Gamma
    theta_tilde``, so the projected laws keep the unprojected law's
    guarantee exactly; with another Gamma only approximately. Per link, in
    ``m, m c (3), Ixx, Ixy, Iyy, Ixz, Iyz, Izz``: ``m`` enters J once (weight
    1); each ``m c_i`` and each product of inertia twice (weight 2); the
    diagonal block ``tr(I_o)/2 1 - I_o`` maps ``(Ixx, Iyy, Izz)`` by
    ``S = [[-1, 1, 1], [1, -1, 1], [1, 1, -1]] / 2``, weight ``S'S``.

    Parameters
    ----------
    n : int
        Number of joints (links).

    Returns
    -------
    ndarray, shape (13 n, 13 n)
        Symmetric positive definite (eigenvalues 1/4 to 2).
    """
    link = np.zeros((10, 10))
    link[0, 0] = 1.0
    for j in (1, 2, 3, 5, 7, 8):  # m c_x, m c_y, m c_z, Ixy, Ixz, Iyz: twice in J
        link[j, j] = 2.0
    S = 0.5 * (np.ones((3, 3)) - 2.0 * np.eye(3))
    diag = [4, 6, 9]  # Ixx, Iyy, Izz
    link[np.ix_(diag, diag)] = S.T @ S
    W = np.eye(13 * int(n))
    for i in range(int(n)):
        W[10 * i:10 * i + 10, 10 * i:10 * i + 10] = link
    return W


def project_physical(theta: np.ndarray, n: int) -> np.ndarray:
    """The nearest physically consistent parameter vector (see the module docstring), shape (13 n,).

    Parameters
    ----------
    theta : ndarray, shape (13 n,)
        As ``Robot.parameters``.
    n : int
        Number of joints.

    Returns
    -------
    ndarray, shape (13 n,)
    """
    out = np.array(theta, dtype=float)
    project_physical_into(np.array(theta, dtype=float), int(n), out)  # the compiled law's own projection
    return out


def _projection_options(law, projection, control_period, what: str) -> None:
    """Set ``law.projection``, ``law.control_period`` (and the discrete ``state_update`` of a projected law, which
    updates ``what`` at each sample), checked."""
    if not isinstance(projection, (bool, np.bool_)):
        raise ValueError(f"projection: expected True or False, got {projection!r}")
    law.projection = bool(projection)
    if law.projection:
        if control_period is None:
            raise ValueError(f"control_period: the projected law updates {what} at each sample; give the run's "
                             "control period")
        law.control_period = check_finite_scalar(control_period, "control_period", positive=True)
        law.state_update = "discrete"
    elif control_period is not None:
        raise ValueError("control_period: only with projection=True (the plain law is continuous)")
    else:
        law.control_period = None


class SlotineLi(CompiledLaw):
    """Slotine and Li's adaptive law: ``u = Y(q, qd, v, vdot) theta_hat - K r``, ``theta_hat' = -Gamma^-1 Y' r``.

    See the module docstring. The state is theta_hat (13 n), starting at
    ``model.parameters``.

    Parameters
    ----------
    model : Robot
        The controller's (possibly wrong) model: the initial estimate.
    lam : float, array_like (n,) or (n, n)
        Lambda [1/s], symmetric positive definite.
    kd : float, array_like (n,) or (n, n)
        K [N m s/rad], symmetric positive definite.
    gamma : float, array_like (13 n,) or (13 n, 13 n)
        Gamma, symmetric positive definite: the adaptation is Gamma^-1, so a
        larger Gamma adapts more slowly.
    projection : bool
        Keep the estimate physically consistent (see the module docstring):
        the state is then updated at the samples (``state_update =
        "discrete"``), so the law needs ``control_period``. Default False.
    control_period : float, optional
        T [s] of the run, required with ``projection``; the simulator refuses
        a run at another period.
    """

    @strict_kwargs
    def __init__(self, model, *, lam, kd, gamma, projection=False, control_period=None) -> None:
        model = check_robot(model, "model")
        n = model.n
        _projection_options(self, projection, control_period, "its estimate")
        self.model = model
        self.n = n
        self.lam = spd_gain(lam, "lam", n)
        self.kd = spd_gain(kd, "kd", n)
        self.gamma = spd_gain(gamma, "gamma", 13 * n)
        self._gamma_inv = _gamma_inverse(self.gamma)
        self.n_states = 13 * n
        self.state_names = tuple(f"theta_hat[{x}]" for x in model.parameter_names)
        for arr in (self.lam, self.kd, self.gamma, self._gamma_inv):
            arr.setflags(write=False)

    @property
    def gamma_inverse(self) -> np.ndarray:
        """Gamma^-1, shape (13 n, 13 n): the matrix the update ``theta_hat' = -Gamma^-1 Y' r`` applies (read-only)."""
        return self._gamma_inv

    def initial_state(self) -> np.ndarray:
        """theta_hat(0) = ``model.parameters`` (projected with ``projection``), shape (13 n,)."""
        theta = self.model.parameters
        return project_physical(theta, self.n) if self.projection else theta

    step = slotine_li_step

    def parameters(self, n: int) -> tuple:
        """``(Lambda, K, diagonal Gamma^-1?, Gamma^-1 rows, (projection, T))``."""
        diagonal, G = gamma_rows(self._gamma_inv)
        proj = np.array([1.0 if self.projection else 0.0, self.control_period or 0.0])
        return (np.ascontiguousarray(self.lam), np.ascontiguousarray(self.kd), diagonal, G, proj)

    def __repr__(self) -> str:
        return f"SlotineLi(model={self.model.name!r}, n={self.n})"


class AdaptiveInverseDynamics(CompiledLaw):
    """Adaptive inverse dynamics: ``u = Y(q, qd, qd, a) theta_hat``, ``a = qdd_des - Kp e - Kd edot``.

    ``theta_hat' = -Gamma^-1 Y(q, qd, qdd_f)' M_hat^-1 B' P x`` with x = [e; edot],
    ``A'P + PA = -Q`` and qdd_f the filtered acceleration (see the module
    docstring: this law needs the acceleration; torquelab takes the
    reference's and filters the error's, ``qdd_f = qdd_des + (edot - w) /
    tau``). State: theta_hat (13 n), then the filter state w (n), w(0) = 0.

    Parameters
    ----------
    model : Robot
        The controller's (possibly wrong) model: the initial estimate.
    kp, kd : float, array_like (n,) or (n, n)
        Outer-loop gains [1/s^2], [1/s], symmetric positive definite.
    gamma : float, array_like (13 n,) or (13 n, 13 n)
        Gamma, symmetric positive definite (adaptation Gamma^-1).
    tau : float
        Time constant of the acceleration filter [s], > 0.
    Q : array_like, shape (2n, 2n), optional
        Symmetric positive definite; default the identity.
    projection : bool
        Keep the estimate physically consistent, as :class:`SlotineLi`'s
        projection (the module docstring), so that ``M_hat`` stays positive
        (semi-)definite whatever the gain; the state is then updated at the
        samples (``state_update = "discrete"``) and the filter is the exact
        discretisation of ``w' = (edot - w) / tau`` under the hold, stable for
        any tau (the plain law's Euler step is unstable for tau < T / 2).
        Needs ``control_period``. Give ``gamma`` as a multiple of
        :func:`physical_metric` for the Lyapunov guarantee to hold exactly.
        Default False.
    control_period : float, optional
        T [s] of the run, required with ``projection``; the simulator refuses
        a run at another period.
    """

    @strict_kwargs
    def __init__(self, model, *, kp, kd, gamma, tau=0.005, Q=None, projection=False, control_period=None) -> None:
        model = check_robot(model, "model")
        n = model.n
        _projection_options(self, projection, control_period, "its estimate and filter")
        self.model = model
        self._kernel = model.kernel()
        self.n = n
        self.kp = spd_gain(kp, "kp", n)
        self.kd = spd_gain(kd, "kd", n)
        self.gamma = spd_gain(gamma, "gamma", 13 * n)
        self.tau = check_finite_scalar(tau, "tau", positive=True)
        self.Q = None if Q is None else spd_gain(check_matrix(Q, "Q", (2 * n, 2 * n)), "Q", 2 * n)
        self.P = error_system_P(self.kp, self.kd, np.eye(2 * n) if self.Q is None else self.Q)
        self._BP = self.P[n:]
        self._gamma_inv = _gamma_inverse(self.gamma)
        self.n_states = 14 * n
        self.state_names = tuple(f"theta_hat[{x}]" for x in model.parameter_names) + tuple(
            f"edot_filtered[{j}]" for j in model.joint_names)
        self._eye = np.eye(n)
        for arr in (self.kp, self.kd, self.gamma, self.P, self._gamma_inv):
            arr.setflags(write=False)

    @property
    def gamma_inverse(self) -> np.ndarray:
        """Gamma^-1, shape (13 n, 13 n): the matrix the update applies (read-only)."""
        return self._gamma_inv

    def initial_state(self) -> np.ndarray:
        """[theta_hat(0) = model.parameters (projected with ``projection``); w(0) = 0], shape (14 n,)."""
        theta = self.model.parameters
        return np.concatenate([project_physical(theta, self.n) if self.projection else theta, np.zeros(self.n)])

    def estimated_mass_matrix(self, q: np.ndarray, theta_hat: np.ndarray) -> np.ndarray:
        """M_hat(q) = M(q; theta_hat), shape (n, n): column j is ``[Y(q, 0, 0, e_j) - Y(q, 0, 0, 0)] theta_hat``.

        Parameters
        ----------
        q : ndarray, shape (n,)
            Joint positions.
        theta_hat : ndarray, shape (13 n,)
            The estimate.
        """
        k, zero = self._kernel, np.zeros(self.n)
        base = k.regressor(q, zero, zero) @ theta_hat
        return np.column_stack([k.regressor(q, zero, self._eye[j]) @ theta_hat - base for j in range(self.n)])

    def filter_time_constant(self) -> float:
        """The filter's time constant as the step uses it [s]: ``tau``, or with projection the discretised
        filter's ``T / (1 - exp(-T / tau))`` (>= T; ``qdd_f = qdd_des + (edot - w) / that``)."""
        return float(self._filter_row()[0])

    step = adaptive_step

    def parameters(self, n: int) -> tuple:
        """``(Kp, Kd, B'P, (tau, projection, T), diagonal Gamma^-1?, Gamma^-1 rows)``: with projection, tau is the
        effective ``T / (1 - exp(-T / tau))`` of the discretised filter."""
        diagonal, G = gamma_rows(self._gamma_inv)
        return (np.ascontiguousarray(self.kp), np.ascontiguousarray(self.kd), np.ascontiguousarray(self._BP),
                self._filter_row(), diagonal, G)

    def _filter_row(self) -> np.ndarray:
        if not self.projection:
            return np.array([self.tau, 0.0, 0.0])
        T = self.control_period
        return np.array([T / -math.expm1(-T / self.tau), 1.0, T])

    def __repr__(self) -> str:
        return f"AdaptiveInverseDynamics(model={self.model.name!r}, n={self.n}, tau={self.tau:g})"
