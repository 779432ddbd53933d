"""check_properties (with robots that break each property) and tracking_metrics on known signals."""

import numpy as np
import pytest

import torquelab as tl
from torquelab.analysis import check_properties, tracking_metrics
from torquelab.sim import Result


@pytest.mark.parametrize("name", ["planar2", "puma560"])
def test_properties_hold_on_the_library_robots(robot_cache, name):
    report = check_properties(robot_cache(name), n_samples=10, seed=2)
    assert report.all_hold, report.text
    for check in report.checks:
        assert check.available and check.holds and check.residual <= check.tolerance
    assert 0 < report.lambda_min <= report.lambda_max
    assert "skew symmetry" in report.text and "lambda_min" in report.text


def test_inertia_bounds_are_the_sampled_eigenvalue_extremes(robot_cache):
    robot = robot_cache("planar2")
    report = check_properties(robot, n_samples=5, seed=7)
    # planar2 (Spong): M depends on q2 only, so a fine grid in q2 gives the true bounds
    eig = np.array([np.linalg.eigvalsh(robot.mass_matrix([0.0, q2])) for q2 in np.linspace(-np.pi, np.pi, 2001)])
    lo, hi = eig[:, 0].min(), eig[:, -1].max()
    assert lo * (1 - 1e-9) <= report.lambda_min <= report.lambda_max <= hi * (1 + 1e-9)
    assert report.lambda_min < 1.5 * lo and report.lambda_max > hi / 1.5  # 5 samples get near them
    assert report.inertia_bounds.figures["lambda_min [kg m^2]"] == report.lambda_min


class _HalfCoriolis(tl.Robot):
    """C scaled by 1/2: Mdot - 2C = Mdot - C = C', not skew."""

    def kernel(self):
        k = super().kernel()
        full = k.coriolis
        k.coriolis = lambda q, qd: 0.5 * full(q, qd)
        return k


class _WrongPotential(tl.Robot):
    """Potential energy 10 % off its gravity torque: the energy balance fails."""

    def kernel(self):
        k = super().kernel()
        full = k.potential
        k.potential = lambda q: 1.1 * full(q)
        return k


class _WrongRegressor(tl.Robot):
    """A regressor missing the rotor-inertia columns: Y theta no longer gives u."""

    def kernel(self):
        k = super().kernel()
        full = k.regressor

        def regressor(q, qd, qdd):
            Y = full(q, qd, qdd)
            Y[:, 10 * self.n : 11 * self.n] = 0.0
            return Y

        k.regressor = regressor
        return k


@pytest.mark.parametrize("cls, broken", [(_HalfCoriolis, "skew_symmetry"), (_WrongPotential, "passivity"),
                                         (_WrongRegressor, "linearity")])
def test_a_broken_model_fails_its_property(robot_cache, cls, broken):
    base = robot_cache("planar2", actuators=True)
    robot = cls(base.pinocchio_model(), name="broken", actuators=base.actuators)
    report = check_properties(robot, n_samples=5, seed=0)
    assert not getattr(report, broken).holds
    assert getattr(report, broken).residual > 1e3 * getattr(report, broken).tolerance
    assert not report.all_hold
    assert "FAILS" in report.text


def test_check_properties_is_deterministic_and_validates(robot_cache):
    robot = robot_cache("planar2")
    a, b = check_properties(robot, n_samples=3, seed=5), check_properties(robot, n_samples=3, seed=5)
    assert a.text == b.text
    for bad in ({"n_samples": 0}, {"n_samples": 2.5}, {"seed": "x"}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            check_properties(robot, **bad)
    with pytest.raises(ValueError, match="samples"):
        check_properties(robot, samples=3)


def _result(t, q, q_des, u, mode):
    n = q.shape[1]
    zeros = np.zeros_like(q)
    qd = np.gradient(q, t, axis=0)
    return Result(t=t, q=q, qd=qd, u=u, u_commanded=u, z=np.zeros((t.shape[0], 0)),
                  reference={"q": q_des, "qd": zeros, "qdd": zeros}, success=True, message="", mode=mode)


def test_metrics_on_a_known_signal():
    """A step response q = 1 - exp(-t)(cos 3t + sin 3t / 3) ... with overshoot exp(-pi/3)."""
    t = np.linspace(0.0, 8.0, 80001)
    wd = 3.0
    q = 1.0 - np.exp(-t) * (np.cos(wd * t) + np.sin(wd * t) / wd)
    q_des = np.ones_like(t)
    u = np.full((t.shape[0], 1), 2.0)
    res = _result(t, q[:, None], q_des[:, None], u, "sampled")
    m = tracking_metrics(res)
    # first peak at t = pi / wd: overshoot exp(-pi / wd) of the unit move
    np.testing.assert_allclose(m.overshoot, np.exp(-np.pi / wd), rtol=1e-6)
    np.testing.assert_allclose(m.overshoot_ratio, np.exp(-np.pi / wd), rtol=1e-6)
    # held u = 2 over 8 s: integral of u^2 is 32, a plain sum for the zero-order hold
    np.testing.assert_allclose(m.effort, 32.0, rtol=1e-12)
    np.testing.assert_allclose(m.rms_error, np.sqrt(np.mean((q - 1.0) ** 2)), rtol=1e-12)
    np.testing.assert_allclose(m.max_error, 1.0)
    np.testing.assert_allclose(m.peak_torque, 2.0)
    assert m.duration == 8.0
    assert 3.0 < m.settling_time[0] < 5.0  # envelope e^-t below 2 % after ~3.9 s
    assert "overshoot" in m.text


def test_metrics_of_a_joint_that_does_not_move():
    t = np.linspace(0.0, 1.0, 11)
    q = np.zeros((11, 2))
    q[:, 1] = t
    res = _result(t, q, np.column_stack([np.zeros(11), np.ones(11)]), np.ones((11, 2)), "continuous")
    m = tracking_metrics(res)
    assert m.overshoot[0] == 0.0 and np.isnan(m.overshoot_ratio[0])
    np.testing.assert_allclose(m.effort, 1.0)  # trapezoid of 1 over 1 s
    with pytest.raises(ValueError, match="tolerance"):
        tracking_metrics(res, tolerance=0.0)
    with pytest.raises(ValueError, match="result"):
        tracking_metrics("not a result")
