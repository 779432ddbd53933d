"""Numerical checks of the four properties of the manipulator equation (SHV ch. 6, 8).

For ``M(q) qdd + C(q, qd) qd + B qd + f_c(qd) + g(q) = u``:

1. Skew symmetry: ``N = Mdot - 2C`` is skew-symmetric (C from the Christoffel
   symbols). Checked with Mdot by central differences along qd,
   ``Mdot ~ (M(q + h qd) - M(q - h qd)) / 2h``, independent of C.
2. Passivity, through the energy balance ``d/dt (K + P) = qd'u - qd'B qd -
   qd'f_c`` with B >= 0 and ``qd'f_c >= 0``, so ``int qd'u dt >= -(K + P)(0)``
   up to a constant. dH/dt is taken by central differences of
   ``H = 1/2 qd'M qd + P(q)`` along ``(qd, forward_dynamics(q, qd, u))``.
3. Linearity in the parameters: ``Y(q, qd, qdd) theta = u``, where the robot
   has ``regressor`` and ``parameters``.
4. Bounds on the inertia: ``lambda_min I <= M(q) <= lambda_max I`` over the
   configurations sampled (an inner estimate of the true bounds).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validation import check_int, strict_kwargs
from ..robot import check_robot

__all__ = ["PropertyCheck", "PropertiesReport", "check_properties"]

_FD_STEP = 1e-6  # s: central differences, truncation ~h^2, round-off ~eps/h ~ 2e-10 relative
_FD_TOL = 1e-6  # relative: passes FD truncation + round-off (~1e-9) with margin
_ID_TOL = 1e-9  # relative: Y theta vs RNEA, both exact up to round-off
_QD_RANGE = 2.0  # rad/s: |qd| sampled up to this
_U_RANGE = 2.0  # u sampled up to this many times max(|g(q)|, 1 N m)


@dataclass(frozen=True)
class PropertyCheck:
    """One property over the samples.

    Attributes
    ----------
    name : str
    available : bool
        False when the robot cannot be checked for it (e.g. no regressor).
    holds : bool or None
        Whether every sample passed (None when not available).
    residual : float
        Worst relative residual over the samples (nan when not available).
    tolerance : float
        The relative residual allowed, and why is in ``detail``.
    detail : str
        What was computed.
    figures : dict
        Other numbers the check measured.
    """

    name: str
    available: bool
    holds: bool | None
    residual: float
    tolerance: float
    detail: str
    figures: dict[str, Any] = field(default_factory=dict)

    @property
    def text(self) -> str:
        """One line (plus figures) for reports."""
        if not self.available:
            return f"{self.name}: not available ({self.detail})"
        verdict = "holds" if self.holds else "FAILS"
        figs = ", ".join(f"{k} = {_fmt(v)}" for k, v in self.figures.items())
        return (f"{self.name}: {verdict} (worst relative residual {self.residual:.2e}, tolerance "
                f"{self.tolerance:.0e}){'; ' + figs if figs else ''}\n    {self.detail}")


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


@dataclass(frozen=True)
class PropertiesReport:
    """What :func:`check_properties` found.

    Attributes
    ----------
    robot : str
    n_samples : int
    seed : int
    skew_symmetry, passivity, linearity, inertia_bounds : PropertyCheck
    lambda_min, lambda_max : float
        Extreme eigenvalues of M(q) over the configurations sampled [kg m^2].
    """

    robot: str
    n_samples: int
    seed: int
    skew_symmetry: PropertyCheck
    passivity: PropertyCheck
    linearity: PropertyCheck
    inertia_bounds: PropertyCheck
    lambda_min: float
    lambda_max: float

    @property
    def checks(self) -> tuple[PropertyCheck, ...]:
        """The four checks, in the lecture's order."""
        return (self.skew_symmetry, self.passivity, self.linearity, self.inertia_bounds)

    @property
    def all_hold(self) -> bool:
        """Every available property holds."""
        return all(c.holds for c in self.checks if c.available)

    @property
    def text(self) -> str:
        """A readable report."""
        head = f"Properties of {self.robot!r} over {self.n_samples} random states (seed {self.seed}):"
        return "\n".join([head] + ["  " + c.text for c in self.checks])

    def __str__(self) -> str:
        return self.text


def _sample_q(robot, rng: np.random.Generator) -> np.ndarray:
    lo, hi = robot.position_limits
    lo = np.where(np.isfinite(lo), lo, -np.pi)
    hi = np.where(np.isfinite(hi), hi, np.pi)
    return rng.uniform(lo, hi)


def _skew(kernel, q, qd) -> tuple[float, float]:
    h = _FD_STEP
    Mdot = (kernel.mass(q + h * qd) - kernel.mass(q - h * qd)) / (2 * h)
    N = Mdot - 2.0 * kernel.coriolis(q, qd)
    scale = max(np.abs(Mdot).max(), np.abs(kernel.mass(q)).max() * np.abs(qd).max(), 1e-300)
    return float(np.abs(N + N.T).max() / scale), float(abs(qd @ N @ qd) / (scale * (qd @ qd)))


def _energy(kernel, q, qd) -> float:
    return 0.5 * float(qd @ kernel.mass(q) @ qd) + kernel.potential(q)


def _energy_balance(robot, kernel, q, qd, u) -> tuple[float, float]:
    h = _FD_STEP
    qdd = kernel.forward(q, qd, u)
    dH = (_energy(kernel, q + h * qd, qd + h * qdd) - _energy(kernel, q - h * qd, qd - h * qdd)) / (2 * h)
    b = np.diag(robot.damping)
    friction = robot.friction_torque(qd)
    supplied = float(qd @ u)
    dissipated = float(qd @ (b * qd) + qd @ friction)
    scale = max(abs(supplied), abs(dissipated), abs(float(qd @ kernel.gravity(q))), 1e-300)
    return abs(dH - (supplied - dissipated)) / scale, dissipated


@strict_kwargs
def check_properties(robot, n_samples: int = 20, seed: int = 0) -> PropertiesReport:
    """Check skew symmetry, passivity, linearity in the parameters and inertia bounds.

    Parameters
    ----------
    robot : Robot
    n_samples : int
        Random states (q within the joint limits, ``|qd| <= 2`` rad/s, u up
        to twice the gravity torque), >= 1.
    seed : int
        For ``numpy.random.default_rng``.

    Returns
    -------
    PropertiesReport
        The figures per property and a readable ``text``.
    """
    check_robot(robot)
    n_samples = check_int(n_samples, "n_samples", minimum=1)
    seed = check_int(seed, "seed", minimum=0)
    kernel = robot.kernel()
    rng = np.random.default_rng(seed)
    n = robot.n
    theta = robot.parameters
    skew_res, quad_res, bal_res, lin_res, sym_res = [], [], [], [], []
    min_dissipation = np.inf
    lam_min, lam_max, cond_max = np.inf, 0.0, 0.0
    for _ in range(int(n_samples)):
        q = _sample_q(robot, rng)
        qd = rng.uniform(-_QD_RANGE, _QD_RANGE, n)
        qdd = rng.uniform(-_QD_RANGE, _QD_RANGE, n)
        u = _U_RANGE * max(np.abs(kernel.gravity(q)).max(), 1.0) * rng.uniform(-1.0, 1.0, n)
        r1, r2 = _skew(kernel, q, qd)
        skew_res.append(r1)
        quad_res.append(r2)
        r, diss = _energy_balance(robot, kernel, q, qd, u)
        bal_res.append(r)
        min_dissipation = min(min_dissipation, diss)
        M = kernel.mass(q)
        sym_res.append(np.abs(M - M.T).max() / np.abs(M).max())
        eig = np.linalg.eigvalsh(0.5 * (M + M.T))
        lam_min, lam_max = min(lam_min, eig[0]), max(lam_max, eig[-1])
        cond_max = max(cond_max, eig[-1] / eig[0] if eig[0] > 0 else np.inf)
        Y = kernel.regressor(q, qd, qdd)
        tau = kernel.inverse(q, qd, qdd)
        lin_res.append(np.abs(Y @ theta - tau).max() / max(np.abs(tau).max(), 1e-300))

    skew = PropertyCheck(
        "skew symmetry of Mdot - 2C", True, bool(max(skew_res) <= _FD_TOL), max(skew_res), _FD_TOL,
        "max|N + N'| / max|Mdot|, N = Mdot - 2C, Mdot by central differences along qd (h = 1e-6 s)",
        {"max |qd'N qd| (relative)": max(quad_res)},
    )
    b_min = float(np.min(np.diag(robot.damping)))
    passive = bool(max(bal_res) <= _FD_TOL and b_min >= 0 and min_dissipation >= 0)
    passivity = PropertyCheck(
        "passivity (energy balance)", True, passive, max(bal_res), _FD_TOL,
        "|dH/dt - qd'(u - B qd - f_c)| / scale, H = 1/2 qd'M qd + P(q), dH/dt by central "
        "differences along the motion; passive when also B >= 0 and qd'(B qd + f_c) >= 0",
        {"min B_ii": b_min, "min dissipation qd'(B qd + f_c) [W]": float(min_dissipation)},
    )
    linearity = PropertyCheck(
        "linearity in the parameters", True, bool(max(lin_res) <= _ID_TOL), max(lin_res), _ID_TOL,
        "max|Y(q, qd, qdd) theta - inverse_dynamics(q, qd, qdd)| / max|u|",
        {"parameters": int(theta.shape[0])},
    )
    bounds_ok = bool(lam_min > 0 and max(sym_res) <= _ID_TOL)
    bounds = PropertyCheck(
        "inertia bounds lambda_min I <= M(q) <= lambda_max I", True, bounds_ok, max(sym_res), _ID_TOL,
        "eigenvalues of M(q) over the configurations sampled (an inner estimate of the bounds); "
        "residual = max|M - M'| / max|M|",
        {"lambda_min [kg m^2]": float(lam_min), "lambda_max [kg m^2]": float(lam_max),
         "max condition number": float(cond_max)},
    )
    return PropertiesReport(
        robot=robot.name, n_samples=int(n_samples), seed=int(seed), skew_symmetry=skew, passivity=passivity,
        linearity=linearity, inertia_bounds=bounds, lambda_min=float(lam_min), lambda_max=float(lam_max),
    )
