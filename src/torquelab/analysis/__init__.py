"""Analysis of models and runs: the lecture's properties, Lyapunov functions,
steady-state offsets and tracking metrics. Computing only; plotting lives in
``torquelab.plot``.

- :func:`check_properties`: skew symmetry of Mdot - 2C, passivity (energy
  balance), linearity in the parameters, inertia bounds, over random states.
- :func:`pd_equilibrium`: where PD settles under gravity, ``Kp e = -g(q)``.
- :func:`lyapunov`: V(t) along a Result for whichever law ran (the law's own function);
  :func:`pd_lyapunov`, :func:`computed_torque_lyapunov`: V(t) along a Result;
  :func:`slotine_li_lyapunov`, :func:`adaptive_inverse_dynamics_lyapunov` (:func:`adaptive_filter_lag`),
  :func:`robust_inverse_dynamics_lyapunov`, :func:`passivity_robust_lyapunov`
  for the laws of uncertain models.
- :func:`identify`: physically consistent least squares on the base regressor from a run
  (a Result, arrays, or a CSV / Parquet log read by :func:`load_log`).
- :func:`tracking_metrics`: RMS / max error, settling (:func:`settling_time`), overshoot, effort.
- :func:`sampling_stability`: is a PD-type law stable at a control period?
  Per joint, exactly under zero-order hold (``kd T / M_ii < 2``, ``kp T / kd < 2``).
"""

from ._equilibrium import PDEquilibrium, pd_equilibrium
from ._identify import IdentificationResult, identify
from ._log import MAX_LOG_BYTES, load_log
from ._lyapunov import LyapunovTrace, computed_torque_lyapunov, error_system_matrix, lyapunov, pd_lyapunov
from ._lyapunov_adaptive import (adaptive_filter_lag, adaptive_inverse_dynamics_lyapunov, passivity_robust_lyapunov,
                                 robust_inverse_dynamics_lyapunov, slotine_li_lyapunov)
from ._metrics import TrackingMetrics, settling_time, tracking_metrics
from ._properties import PropertiesReport, PropertyCheck, check_properties
from ._sampling import SamplingStability, likely_cause, sampling_stability, with_likely_cause

__all__ = [
    "IdentificationResult",
    "LyapunovTrace",
    "PDEquilibrium",
    "PropertiesReport",
    "PropertyCheck",
    "SamplingStability",
    "TrackingMetrics",
    "adaptive_inverse_dynamics_lyapunov",
    "adaptive_filter_lag",
    "check_properties",
    "computed_torque_lyapunov",
    "error_system_matrix",
    "identify",
    "load_log",
    "MAX_LOG_BYTES",
    "pd_equilibrium",
    "passivity_robust_lyapunov",
    "pd_lyapunov",
    "robust_inverse_dynamics_lyapunov",
    "sampling_stability",
    "likely_cause",
    "lyapunov",
    "with_likely_cause",
    "settling_time",
    "slotine_li_lyapunov",
    "tracking_metrics",
]
