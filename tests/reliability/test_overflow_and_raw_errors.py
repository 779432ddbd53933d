"""Raw errors and silent wrong answers become one checked ValueError naming the argument (issue 20)."""

import warnings

import numpy as np
import pytest

import torquelab as tl
from torquelab.analysis import identify

HUGE = 1e200  # a joint speed whose square overflows float64 (1e400)


@pytest.fixture(scope="module")
def planar():
    return tl.robots.load("planar2")


Q = [0.3, 0.7]  # a configuration where every Coriolis term is nonzero (sin q2 != 0)


@pytest.mark.parametrize("query, names", [
    (lambda r: r.inverse_dynamics(Q, [HUGE, HUGE], [0.0, 0.0]), "qd, qdd: the torque overflows"),
    (lambda r: r.regressor(Q, [HUGE, HUGE], [0.0, 0.0]), "qd, qdd: the regressor Y overflows"),
    (lambda r: r.regressor(Q, [HUGE, HUGE], [HUGE, HUGE], [0.0, 0.0]), "qd, v, a: the regressor Y overflows"),
    (lambda r: r.coriolis_matrix(Q, [1.7e308, 1.7e308]), "qd: C\\(q, qd\\) overflows"),  # C is linear in qd
    (lambda r: r.state_derivative(0.0, Q + [HUGE, HUGE], [0.0, 0.0]), "u, qd: the acceleration overflows"),
    (lambda r: r.kinetic_energy(Q, [HUGE, HUGE]), "qd: the kinetic energy overflows"),
    (lambda r: r.forward_dynamics(Q, [0.0, 0.0], [1e308, 1e308]), "u, qd: the acceleration overflows"),
])
def test_checked_queries_refuse_an_overflow_naming_the_arguments(planar, query, names):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # refused, not warned about
        with pytest.raises(ValueError, match=names + " float64 for .* up to") as info:
            query(planar)
    assert "\n" not in str(info.value)


def test_checked_queries_at_physical_sizes_agree_with_each_other(planar):
    qd, qdd = np.array([1.0, -2.0]), np.array([0.5, 0.3])
    u = planar.inverse_dynamics(Q, qd, qdd)
    np.testing.assert_allclose(planar.regressor(Q, qd, qdd) @ planar.parameters, u, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(planar.forward_dynamics(Q, qd, u), qdd, rtol=1e-10)


def test_pid_back_calculation_gain_of_a_tiny_ki_is_computed_not_zeroed():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        law = tl.control.PID(1.0, 1e-320, 1.0, n=2, u_max=1.0)
    # 1 / (Ki T_t) with T_t = sqrt(Kd / Ki): 1 / sqrt(Ki Kd) = 1e160 (1e-320 is subnormal: ~6 digits)
    np.testing.assert_allclose(law._back_gain, 1e160, rtol=1e-4)
    np.testing.assert_allclose(law.tracking_time, 1e160, rtol=1e-4)


def test_pid_default_tracking_time_is_sqrt_ti_td():
    law = tl.control.PID(4.0, 2.0, 8.0, u_max=1.0, n=1)
    Ti, Td = 4.0 / 2.0, 8.0 / 4.0
    np.testing.assert_allclose(law.tracking_time, np.sqrt(Ti * Td), rtol=1e-15)
    np.testing.assert_allclose(law._back_gain, 1.0 / (2.0 * np.sqrt(Ti * Td)), rtol=1e-15)


def test_pid_whose_tracking_time_overflows_is_refused():
    with pytest.raises(ValueError, match=r"tracking_time: the default T_t = sqrt\(Kd / Ki\) overflows"):
        tl.control.PID(1.0, 5e-324, 1e300, n=1, u_max=1.0)


def _data(scale_qd=1.0, scale_u=1.0):
    t = np.linspace(0.0, 2.0, 80)
    q = np.c_[np.sin(t), np.cos(2 * t)]
    qd = np.c_[np.cos(t), -2 * np.sin(2 * t)] * scale_qd
    u = np.c_[np.sin(3 * t), np.cos(5 * t)] * scale_u
    return {"t": t, "q": q, "qd": qd, "u": u}


def test_identify_refuses_an_overflowing_regressor_naming_qd(planar):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match=r"data\['qd'\], data\['qdd'\]: the regressor overflows"):
            identify(planar, _data(scale_qd=HUGE))


def test_identify_refuses_torques_whose_squares_overflow(planar):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match=r"data\['u'\]: expected torques of at most MAX_DATA_MAGNITUDE"):
            identify(planar, _data(scale_u=1e300))


def test_identify_refuses_another_robots_result(planar):
    res = tl.simulate(tl.robots.load("pendulum"), tl.control.PD(5.0, 1.0), tl.trajectory.Setpoint([0.2]),
                      t_final=0.05, q0=[0.0])
    with pytest.raises(ValueError, match=r"data: expected a run of a robot with 2 joints \(the model's\), got one "
                                         r"with q of shape \(51, 1\)"):
        identify(planar, res)


def test_identify_on_good_data_is_finite(planar):
    out = identify(planar, _data())
    assert np.isfinite(out.relative_residual) and np.all(np.isfinite(out.base_parameters))
