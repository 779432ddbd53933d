"""Settling time (issue 19, item 7): 0 for a joint whose error never leaves its band, and a band that is
relative to how far the error went, so a joint pushed about by the others settles when it comes back."""

import numpy as np
import pytest
from scipy.optimize import brentq

from torquelab.analysis import settling_time, tracking_metrics
from torquelab.sim import Result

TOL = 0.02
DT = 1e-3  # s: the sample spacing below; a crossing is found to within one sample
TAU = 0.3  # s


def result(t, e):
    """A run with q_des = 0, so e = q."""
    zeros = np.zeros_like(e)
    return Result(t=t, q=e, qd=np.gradient(e, t, axis=0), u=zeros, u_commanded=zeros, z=np.zeros((t.shape[0], 0)),
                  reference={"q": zeros, "qd": zeros, "qdd": zeros}, success=True, message="")


T = np.arange(0.0, 4.0 + DT / 2, DT)


def test_three_joints_against_closed_forms():
    step = 0.5 * np.exp(-T / TAU)  # a first-order step: within 2 % of the move after tau ln(1/0.02)
    pushed = 2.0 * T * np.exp(-T / TAU)  # no move of its own; peaks at t = tau and dies out
    still = 1e-13 * np.sin(50 * T)  # round-off about a joint that does not move
    res = result(T, np.column_stack([step, pushed, still]))
    got = settling_time(res, tolerance=TOL)
    assert abs(got[0] - TAU * np.log(1 / TOL)) <= DT
    # pushed: distance from its final value, relative to its largest (2 tau e^-1 at t = tau)
    final = pushed[-1]
    peak = np.abs(pushed - final).max()
    crossing = brentq(lambda s: abs(2.0 * s * np.exp(-s / TAU) - final) - TOL * peak, TAU, 4.0)
    assert abs(got[1] - crossing) <= DT
    assert got[1] < T[-1] - 1.0  # not the whole run, as a band of 2 % of its (zero) move gave
    assert got[2] == 0.0  # never left the band
    np.testing.assert_array_equal(tracking_metrics(res, tolerance=TOL).settling_time, got)


def test_a_ringing_joint_settles_only_at_the_end_and_time_counts_from_the_first_sample():
    t = T + 10.0
    period = 1 / 3.0
    ring = np.column_stack([np.sin(2 * np.pi * T / period + 1.0), 0.5 * np.exp(-T / TAU)])
    got = settling_time(result(t, ring), tolerance=TOL)
    assert T[-1] - period / 2 < got[0] <= T[-1]  # the band is about its last value: only the last samples
    assert abs(got[1] - TAU * np.log(1 / TOL)) <= DT


def test_a_non_finite_error_is_not_settled():
    e = np.zeros((T.shape[0], 1))
    res = result(T, e)
    e[-1] = np.inf
    res = Result(**{**res.__dict__, "q": e})
    assert np.isnan(settling_time(res)[0])


def test_bad_tolerance():
    with pytest.raises(ValueError, match="tolerance"):
        settling_time(result(T, np.zeros((T.shape[0], 1))), tolerance=0.0)
