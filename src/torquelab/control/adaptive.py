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
the *estimated* inertia matrix. torquelab gives it a filtered derivative of
the measured velocity, part of the law's state: ``w' = (qd - w) / tau``,
``qdd_f = (qd - w) / tau`` (a first-order filter of bandwidth 1 / tau on qdd);
the theory's Vdot = -x'Qx then holds up to the filter's lag. A singular
``M_hat`` stops the run (the estimate left the physical set).
"""

from __future__ import annotations

import numpy as np

from .._validation import check_finite_scalar, check_matrix, strict_kwargs
from ..robot import check_robot
from ._base import Controller
from ._gains import error_system_P, spd_gain

__all__ = ["AdaptiveInverseDynamics", "SlotineLi"]


def _gamma_inverse(gamma: np.ndarray) -> np.ndarray:
    return np.linalg.inv(gamma)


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
    for k in range(n):
        m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = out[10 * k : 10 * k + 10]
        I_o = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        h = np.array([hx, hy, hz])
        J = np.zeros((4, 4))
        J[:3, :3] = 0.5 * np.trace(I_o) * np.eye(3) - I_o
        J[:3, 3] = J[3, :3] = h
        J[3, 3] = m
        w, V = np.linalg.eigh(J)
        if w[0] >= 0.0:
            continue
        J = (V * np.maximum(w, 0.0)) @ V.T
        S = J[:3, :3]
        I_o = np.trace(S) * np.eye(3) - S  # inverts S = tr(I)/2 1 - I, since tr(S) = tr(I)/2
        out[10 * k : 10 * k + 10] = [J[3, 3], *J[:3, 3], I_o[0, 0], I_o[0, 1], I_o[1, 1], I_o[0, 2], I_o[1, 2], I_o[2, 2]]
    np.maximum(out[10 * n :], 0.0, out=out[10 * n :])
    return out


class SlotineLi(Controller):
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
        if not isinstance(projection, (bool, np.bool_)):
            raise ValueError(f"projection: expected True or False, got {projection!r}")
        self.projection = bool(projection)
        if self.projection:
            if control_period is None:
                raise ValueError("control_period: the projected law updates its estimate at each sample; "
                                 "give the run's control period")
            self.control_period = check_finite_scalar(control_period, "control_period", positive=True)
            self.state_update = "discrete"
        elif control_period is not None:
            raise ValueError("control_period: only with projection=True (the plain law is continuous)")
        else:
            self.control_period = None
        self.model = model
        self._kernel = model.kernel()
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

    def controller(self, t, q, qd, ref, z):
        e, ed = q - ref.q, qd - ref.qd
        v = ref.qd - self.lam @ e
        vdot = ref.qdd - self.lam @ ed
        r = ed + self.lam @ e
        Y = self._kernel.reference_regressor(q, qd, v, vdot)
        with np.errstate(over="ignore", invalid="ignore"):  # an estimate that overflows stops the run, named
            u, z_dot = Y @ z - self.kd @ r, -self._gamma_inv @ (Y.T @ r)
        if not self.projection:
            return u, z_dot
        step = z + self.control_period * z_dot
        if not np.all(np.isfinite(step)):
            return u, step  # the run stops and names the entry
        return u, project_physical(step, self.n)

    def __repr__(self) -> str:
        return f"SlotineLi(model={self.model.name!r}, n={self.n})"


class AdaptiveInverseDynamics(Controller):
    """Adaptive inverse dynamics: ``u = Y(q, qd, qd, a) theta_hat``, ``a = qdd_des - Kp e - Kd edot``.

    ``theta_hat' = -Gamma^-1 Y(q, qd, qdd_f)' M_hat^-1 B' P x`` with x = [e; edot],
    ``A'P + PA = -Q`` and qdd_f the filtered acceleration (see the module
    docstring: this law needs the acceleration; torquelab filters the measured
    velocity). State: theta_hat (13 n), then the filter state w (n).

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
    """

    @strict_kwargs
    def __init__(self, model, *, kp, kd, gamma, tau=0.005, Q=None) -> None:
        model = check_robot(model, "model")
        n = model.n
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
            f"qd_filtered[{j}]" for j in model.joint_names)
        self._eye = np.eye(n)
        for arr in (self.kp, self.kd, self.gamma, self.P, self._gamma_inv):
            arr.setflags(write=False)

    @property
    def gamma_inverse(self) -> np.ndarray:
        """Gamma^-1, shape (13 n, 13 n): the matrix the update applies (read-only)."""
        return self._gamma_inv

    def initial_state(self) -> np.ndarray:
        """[theta_hat(0) = model.parameters; w(0) = 0], shape (14 n,)."""
        return np.concatenate([self.model.parameters, np.zeros(self.n)])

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

    def controller(self, t, q, qd, ref, z):
        n = self.n
        theta, w = z[: 13 * n], z[13 * n :]
        e, ed = q - ref.q, qd - ref.qd
        a = ref.qdd - self.kp @ e - self.kd @ ed
        k = self._kernel
        u = k.regressor(q, qd, a) @ theta
        qdd_f = (qd - w) / self.tau
        Y = k.regressor(q, qd, qdd_f)
        M_hat = self.estimated_mass_matrix(q, theta)
        try:
            s = np.linalg.solve(M_hat, self._BP @ np.concatenate([e, ed]))
        except np.linalg.LinAlgError:
            s = np.full(n, np.nan)  # M_hat singular: the run stops, naming the states
        with np.errstate(over="ignore", invalid="ignore"):  # an estimate that overflows stops the run, named
            return u, np.concatenate([-self._gamma_inv @ (Y.T @ s), qdd_f])

    def __repr__(self) -> str:
        return f"AdaptiveInverseDynamics(model={self.model.name!r}, n={self.n}, tau={self.tau:g})"
