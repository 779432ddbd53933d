"""Feedback linearization of the flexible-joint arm (Spong's reduced model, SHV's relative-degree-4 example).

The plant (:class:`torquelab.robot.FlexibleRobot`, no spring damping)::

    ID(q1, q1d, q1dd) + K (q1 - q2) = 0,      J q2dd + B_m q2d - K (q1 - q2) = u

with ``ID(q, qd, qdd) = M(q) qdd + C(q, qd) qd + B_l qd + g(q)`` the link
side's inverse dynamics. The output y = q1 has relative degree 4 per joint:
differentiating the link equation twice along the motion,

    d^2/dt^2 ID = K (q2dd - q1dd),     d^2/dt^2 ID = G(x) + M(q1) q1dddd,

where ``G`` is the second derivative of ``ID(q(s), q'(s), q''(s))`` along the
cubic ``q(s) = q1 + s q1d + s^2/2 q1dd + s^3/6 q1ddd`` (whose fourth derivative
is zero, so G is everything but the ``M q1dddd`` term). q1dd and q1ddd are
functions of the state x = (q1, q2, q1d, q2d):

    M q1dd   = -K (q1 - q2) - C q1d - B_l q1d - g
    M q1ddd  = K (q2d - q1d) - dID/dq q1d - dID/dqd q1dd

so q1dddd = M^-1 (K q2dd - K q1dd - G) with ``q2dd = J^-1 (u + K (q1 - q2) - B_m q2d)``.
Asking q1dddd = v gives the law

    u = J (q1dd + K^-1 (M v + G)) - K (q1 - q2) + B_m q2d,
    v = r'''' - k3 (q1ddd - r''') - k2 (q1dd - r'') - k1 (q1d - r') - k0 (q1 - r),

and the tracking error e = q1 - r obeys e'''' + k3 e''' + k2 e'' + k1 e' + k0 e = 0
per joint, exactly. For one link (``I q1dd + MgL sin q1 + k (q1 - q2) = 0``,
``J q2dd - k (q1 - q2) = u``) this is the book's closed form
``u = (I J / k) (v - a(x))`` with
``a(x) = (MgL sin q1 q1d^2 - (MgL cos q1 + k) q1dd + k^2 (q1 - q2) / J) / I``
(written out independently in the tests as their oracle).

dID/dq and dID/dqd are Pinocchio's analytic RNEA derivatives; G is their
central difference along the cubic (a step ``h = 1e-4 / w``, w the motion's
rate), so its relative error is about (w h)^2 / 6 ~ 2e-9 from truncation and
1e-16 / (w h) ~ 1e-12 from round-off: far below what a sampled loop resolves.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import check_finite_scalar, strict_kwargs
from ._base import Controller

__all__ = ["FlexibleFeedbackLinearization"]

_STEP = 1e-4  # the central difference's step times the motion's rate (see the module docstring)


def _hurwitz(k: np.ndarray) -> bool:
    """Is s^4 + k3 s^3 + k2 s^2 + k1 s + k0 Hurwitz (Routh: all k > 0, k3 k2 > k1, k3 k2 k1 > k1^2 + k3^2 k0)?"""
    k0, k1, k2, k3 = k
    return bool(np.all(k > 0) and k3 * k2 > k1 and k3 * k2 * k1 > k1 * k1 + k3 * k3 * k0)


class FlexibleFeedbackLinearization(Controller):
    """Exact linearization of a flexible-joint arm's link motion: e'''' + k3 e''' + k2 e'' + k1 e' + k0 e = 0.

    A full-state law (``measures = "state"``): the simulator gives it
    ``q = [q1; q2]`` and ``qd = [q1d; q2d]`` (2n each) of a
    :class:`~torquelab.robot.FlexibleRobot` plant. The reference's third
    and fourth derivatives are read from ``ref.qddd`` and ``ref.qdddd``:
    the polynomial references (cubic, quintic, minimum jerk, trapezoidal,
    via points: :class:`~torquelab.trajectory.PiecewisePolynomial`) give
    them; where a reference does not (a setpoint, where they are zero; a
    sinusoid, a user's reference without them) they are taken as zero.

    Parameters
    ----------
    model : FlexibleRobot
        The law's model of the arm, with no spring damping (D = 0: with it the
        relative degree is 3) and no Coulomb friction (not differentiable).
    gains : array_like, shape (4,) or (4, n), optional
        ``(k0, k1, k2, k3)``, each a scalar or one per joint; every joint's
        polynomial ``s^4 + k3 s^3 + k2 s^2 + k1 s + k0`` must be Hurwitz.
        Default from ``pole``.
    pole : float
        With no ``gains``: all four error poles at ``-pole`` [rad/s], > 0,
        i.e. ``(s + pole)^4``. Default 20.
    """

    measures = "state"

    @strict_kwargs
    def __init__(self, model, *, gains=None, pole=20.0) -> None:
        from ..robot import FlexibleRobot

        if not isinstance(model, FlexibleRobot):
            raise ValueError(f"model: expected a FlexibleRobot (Robot.with_elasticity), got {type(model).__name__}")
        n = model.n
        if np.any(model.damping != 0):
            raise ValueError(f"model: spring damping D = {model.damping.tolist()} makes the motor velocity appear in "
                             "the link's jerk (relative degree 3, not 4); this law needs D = 0")
        if np.any(model.links.coulomb != 0):
            raise ValueError(f"model: Coulomb friction {model.links.coulomb.tolist()} is not differentiable; "
                             "this law needs a model without it")
        self.pole = check_finite_scalar(pole, "pole", positive=True)
        if gains is None:
            p = self.pole
            k = np.array([p ** 4, 4 * p ** 3, 6 * p ** 2, 4 * p])[:, None] * np.ones((4, n))
        else:
            try:
                raw = np.array(gains, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"gains: expected 4 numbers (k0, k1, k2, k3) or a (4, {n}) array, "
                                 f"got {gains!r:.60}") from None
            if raw.shape == (4,):
                raw = raw[:, None] * np.ones((4, n))
            if raw.shape != (4, n) or not np.all(np.isfinite(raw)):
                raise ValueError(f"gains: expected 4 finite numbers (k0, k1, k2, k3) or a (4, {n}) array, "
                                 f"got shape {raw.shape}")
            for j in range(n):
                if not _hurwitz(raw[:, j]):
                    raise ValueError(f"gains: joint {j}'s s^4 + {raw[3, j]:g} s^3 + {raw[2, j]:g} s^2 + "
                                     f"{raw[1, j]:g} s + {raw[0, j]:g} is not Hurwitz (the error would not decay)")
            k = raw
        k.setflags(write=False)
        self.model = model
        self.gains = k
        self.n = n
        self._pin = model.links.pinocchio_model()
        self._b = np.diag(model.links.damping).copy()

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("_pin")
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._pin = self.model.links.pinocchio_model()

    # ------------------------------------------------------------------ the link's derivatives
    def output_derivatives(self, q1, q2, v1, v2) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(q1dd, q1ddd, G, M)`` at the state: the link's acceleration and jerk, the drift of
        d^2/dt^2 ID (see the module docstring) and M(q1).

        Parameters
        ----------
        q1, q2, v1, v2 : ndarray, shape (n,)
            Link and motor positions [rad] and velocities [rad/s].

        Returns
        -------
        q1dd : ndarray, shape (n,)
            [rad/s^2]
        q1ddd : ndarray, shape (n,)
            [rad/s^3]
        G : ndarray, shape (n,)
            [N m/s^2]
        M : ndarray, shape (n, n)
            [kg m^2]
        """
        m = self._pin
        data = m.createData()
        K, b = self.model.stiffness, self._b
        tau_s = K * (q1 - q2)
        a = pin.aba(m, data, q1, v1, -tau_s - b * v1)
        dq, dv, M = (np.array(x) for x in pin.computeRNEADerivatives(m, data, q1, v1, a))
        M = np.triu(M) + np.triu(M, 1).T
        j = np.linalg.solve(M, K * (v2 - v1) - dq @ v1 - (dv + np.diag(b)) @ a)

        def rate(s: float) -> np.ndarray:
            """d/ds ID(q(s), q'(s), q''(s)) along the cubic."""
            qs = q1 + s * v1 + 0.5 * s * s * a + s ** 3 / 6.0 * j
            vs = v1 + s * a + 0.5 * s * s * j
            acc = a + s * j
            dq_s, dv_s, M_s = (np.array(x) for x in pin.computeRNEADerivatives(m, data, qs, vs, acc))
            M_s = np.triu(M_s) + np.triu(M_s, 1).T
            return dq_s @ vs + (dv_s + np.diag(b)) @ acc + M_s @ j

        w = 1.0 + np.abs(v1).max() + np.sqrt(np.abs(a).max()) + np.cbrt(np.abs(j).max())
        h = _STEP / w
        G = (rate(h) - rate(-h)) / (2.0 * h)
        return a, j, G, M

    def controller(self, t: float, q: np.ndarray, qd: np.ndarray, ref: Any, z: np.ndarray):
        """u from the full state: ``q = [q1; q2]``, ``qd = [q1d; q2d]``, each (2n,).

        Parameters
        ----------
        t : float
            Time [s].
        q, qd : ndarray, shape (2n,)
            Link and motor positions [rad], velocities [rad/s].
        ref : Reference
            ``.q, .qd, .qdd`` (and ``.qddd``, ``.qdddd`` where it has them).
        z : ndarray, shape (0,)
            No state.

        Returns
        -------
        u : ndarray, shape (n,)
            Motor torques [N m].
        z_dot : ndarray, shape (0,)
        """
        n = self.n
        q1, q2, v1, v2 = q[:n], q[n:], qd[:n], qd[n:]
        a, j, G, M = self.output_derivatives(q1, q2, v1, v2)
        zero = np.zeros(n)
        r3 = getattr(ref, "qddd", None)
        r4 = getattr(ref, "qdddd", None)
        r3 = zero if r3 is None else np.asarray(r3, dtype=float)
        r4 = zero if r4 is None else np.asarray(r4, dtype=float)
        k0, k1, k2, k3 = self.gains
        v = r4 - k3 * (j - r3) - k2 * (a - ref.qdd) - k1 * (v1 - ref.qd) - k0 * (q1 - ref.q)
        model = self.model
        K = model.stiffness
        u = model.motor_inertia * (a + (M @ v + G) / K) - K * (q1 - q2) + model.motor_damping * v2
        return u, np.zeros(0)
