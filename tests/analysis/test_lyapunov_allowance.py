"""The default tolerance of LyapunovTrace.is_nonincreasing: what the run's numerics and sampling allow.

The theory promises a non-increasing V for the continuous-time law. A sampled
run holds the torque over each period, so V may rise by the hold's term
``int g'(w_k - w_c(t)) dt ~ T/2 g' dw`` (analysis._lyapunov.allowance); the
default allowance ``T |g| |dw|`` covers it, with the jump of the acceleration
``M^-1 du`` exact when the plant is given. These tests check both directions
at three control periods: an exact law's V passes by default where the bare
check (tolerance 0) fails, and a V that is wrong for the run (the book's PD
function without the potential, on PD under gravity; computed torque with a
20 % wrong model) fails by default.
"""

import numpy as np
import pytest

import torquelab as tl
from torquelab.analysis import computed_torque_lyapunov, pd_lyapunov
from torquelab.control import PD, ComputedTorque, PDGravity


@pytest.fixture(scope="module")
def planar2():
    return tl.robots.load("planar2")


@pytest.mark.parametrize("T", [1e-3, 5e-3, 2e-2])
def test_computed_torque_passes_by_default_and_a_wrong_model_fails(planar2, T):
    ct = ComputedTorque.from_bandwidth(planar2, 6.0)
    ref = tl.trajectory.Sinusoid([0.4, 0.4], [1.5, 1.5], [0.2, 0.2], [0.0, 0.0])
    res = tl.simulate(planar2, ct, ref, t_final=2.0, q0=[0.3, 0.3], control_period=T)
    trace = computed_torque_lyapunov(res, ct.kp, ct.kd, plant=planar2)
    assert trace.max_increase() > 0.0 and not trace.is_nonincreasing(0.0)  # the hold makes V rise
    assert trace.is_nonincreasing() and trace.max_excess() == 0.0
    assert f"T = {T:g} s" in trace.allowance_note
    wrong_model = planar2.with_parameters(planar2.parameters * 1.2)
    res_w = tl.simulate(planar2, ComputedTorque(wrong_model, ct.kp, ct.kd), ref, t_final=2.0, q0=[0.3, 0.3],
                        control_period=T)
    wrong = computed_torque_lyapunov(res_w, ct.kp, ct.kd, plant=planar2)
    assert not wrong.is_nonincreasing() and wrong.max_excess() > 1e3 * trace.max_excess() + 1e-6


@pytest.mark.parametrize("T", [1e-3, 2e-2])
def test_pd_passes_by_default_and_the_books_function_fails_under_gravity(planar2, T):
    ref = tl.trajectory.Setpoint([0.6, -0.4])
    opts = dict(t_final=3.0, q0=[0.0, 0.0], qd0=[1.0, -1.0], control_period=T)
    res = tl.simulate(planar2, PDGravity(planar2, 30.0, 5.0), ref, **opts)
    trace = pd_lyapunov(res, planar2, 30.0, compensation=planar2)
    assert trace.is_nonincreasing()
    if T == 2e-2:  # at 20 ms the hold makes V rise (6e-7 J measured): only the allowance lets it pass
        assert trace.max_increase() > 0.0 and not trace.is_nonincreasing(0.0)
    res_pd = tl.simulate(planar2, PD(30.0, 5.0), ref, **opts)
    assert pd_lyapunov(res_pd, planar2, 30.0).is_nonincreasing()
    # the book's V (no potential) on PD under gravity: claims an exact compensation that is not there
    wrong = pd_lyapunov(res_pd, planar2, 30.0, compensation=planar2)
    assert not wrong.is_nonincreasing() and wrong.max_excess() > 1e-3


def test_the_continuous_mode_allows_the_solvers_error(planar2):
    res = tl.simulate(planar2, PD(30.0, 5.0), tl.trajectory.Setpoint([0.6, -0.4]), t_final=1.0, q0=[0.0, 0.0],
                      control_period=None, rtol=1e-8, atol=1e-10)
    trace = pd_lyapunov(res, planar2, 30.0)
    assert "rtol = 1e-08" in trace.allowance_note and trace.is_nonincreasing()
    # the allowance is relative to V: 4 rtol |V| and round-off, far below V's own decrease
    assert np.all(trace.allowance <= 4e-8 * np.abs(trace.V).max() + 1e-12 * np.abs(trace.V).max())


def test_the_law_declared_function_carries_the_allowance(planar2):
    """analysis.lyapunov(result) gives the law's own function with its plant: the exact hold term."""
    ct = ComputedTorque.from_bandwidth(planar2, 6.0)
    ref = tl.trajectory.Sinusoid([0.4, 0.4], [1.5, 1.5], [0.2, 0.2], [0.0, 0.0])
    res = tl.simulate(planar2, ct, ref, t_final=1.0, q0=[0.3, 0.3], control_period=5e-3)
    trace, _units = tl.analysis.lyapunov(res, law=ct, plant=planar2)
    assert trace.is_nonincreasing() and "estimated" not in trace.allowance_note


@pytest.mark.parametrize("bad, message", [("x", "expected a real number"), (np.nan, "expected a finite number"),
                                          (-1.0, "expected a number >= 0"), ([1.0], "expected a real number")])
def test_a_bad_tolerance_is_named(planar2, bad, message):
    res = tl.simulate(planar2, PD(30.0, 5.0), tl.trajectory.Setpoint([0.6, -0.4]), t_final=0.05, q0=[0.0, 0.0])
    with pytest.raises(ValueError, match=f"tolerance: {message}"):
        pd_lyapunov(res, planar2, 30.0).is_nonincreasing(bad)
