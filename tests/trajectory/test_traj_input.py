"""The Trajectory contract and bad input: shapes, dtypes, holds, clear ValueErrors."""

import numpy as np
import pytest
from numpy.polynomial import polynomial as P

from torquelab.trajectory import (
    PiecewisePolynomial,
    Reference,
    Setpoint,
    cubic,
    minimum_jerk,
    quintic,
    sinusoid,
    trapezoidal,
    via_points,
)

ALL = {
    "cubic": lambda: cubic([0.0, 1.0], [1.0, -1.0], 2.0, qd_start=[0.1, 0.0]),
    "quintic": lambda: quintic([0.0, 1.0], [1.0, -1.0], 2.0, qdd_end=[0.0, 1.0]),
    "minimum_jerk": lambda: minimum_jerk([0.0, 1.0], [1.0, -1.0], 2.0),
    "trapezoidal": lambda: trapezoidal([0.0, 1.0], [1.0, -1.0], qd_max=1.0, qdd_max=[2.0, 3.0]),
    "via_points": lambda: via_points([[0.0, 1.0], [0.5, 0.0], [1.0, -1.0]], [0.0, 1.0, 2.0]),
    "sinusoid": lambda: sinusoid([0.3, 0.1], [1.0, 2.0]),
    "setpoint": lambda: Setpoint([1.0, -1.0]),
}


@pytest.mark.parametrize("name", sorted(ALL))
def test_contract(name):
    traj = ALL[name]()
    assert traj.n == 2
    ts = np.array([-1.0, 0.0, 0.3, 1.0, 1.999, 2.0, 5.0])
    q, qd, qdd = traj.sample(ts)
    assert q.shape == qd.shape == qdd.shape == (len(ts), 2)
    for k, t in enumerate(ts):
        for t_as in (float(t), np.float64(t), int(t) if t == int(t) else float(t)):
            ref = traj(t_as)
            assert isinstance(ref, Reference)
            for got, row in ((ref.q, q[k]), (ref.qd, qd[k]), (ref.qdd, qdd[k])):
                assert got.shape == (2,) and got.dtype == np.float64
                np.testing.assert_array_equal(got, row)
    # calling is deterministic and does not depend on what was evaluated before
    np.testing.assert_array_equal(traj(0.3).q, q[2])
    assert repr(traj)  # a short description (the simulator stores it)
    assert len(repr(traj)) < 200


@pytest.mark.parametrize("bad", [np.nan, np.inf, [0.1, 0.2], None, True, 1j])
def test_bad_time(bad):
    traj = cubic(0.0, 1.0, 1.0)
    with pytest.raises(ValueError, match=r"^t: expected a"):
        traj(bad)


def test_evaluation_matches_the_coefficients():
    # the evaluator (basis matrix times coefficients) against numpy.polynomial
    traj = ALL["via_points"]()
    rng = np.random.default_rng(0)
    for t in rng.uniform(0.0, 2.0, 50):
        k = min(np.searchsorted(traj.breaks, t, side="right") - 1, len(traj.breaks) - 2)
        c = traj.coefficients[k]
        tau = t - traj.breaks[k]
        ref = traj(t)
        np.testing.assert_allclose(ref.q, P.polyval(tau, c), atol=1e-14)
        np.testing.assert_allclose(ref.qd, P.polyval(tau, P.polyder(c)), atol=1e-13)
        np.testing.assert_allclose(ref.qdd, P.polyval(tau, P.polyder(c, 2)), atol=1e-12)


def test_held_values_cannot_be_changed_by_a_caller():
    """Every evaluation gives new arrays: a caller that writes into one changes nothing the trajectory holds."""
    traj = cubic([0.0], [1.0], 1.0)
    held = traj(2.0).q
    held[0] = 5.0
    np.testing.assert_array_equal(traj(3.0).q, [1.0])
    np.testing.assert_array_equal(traj(2.0).q, [1.0])
    assert not traj.coefficients.flags.writeable and not traj.breaks.flags.writeable


@pytest.mark.parametrize("make", [cubic, quintic, minimum_jerk])
@pytest.mark.parametrize(
    "args, match",
    [
        (([0.0, 0.0], [1.0, 1.0], 0.0), r"duration: expected a number > 0, got 0\.0"),
        (([0.0, 0.0], [1.0, 1.0], -1.0), r"duration: expected a number > 0, got -1\.0"),
        (([0.0, 0.0], [1.0, 1.0], np.nan), r"duration: expected a finite number"),
        (([0.0, 0.0], [1.0, 1.0], [1.0]), r"duration: expected a real number"),
        (([0.0, 0.0], [1.0, 1.0, 1.0], 1.0), r"q_end: expected shape \(2,\), got shape \(3,\)"),
        (([0.0, np.nan], [1.0, 1.0], 1.0), r"q_start: expected finite values"),
        (([[0.0, 0.0]], [1.0, 1.0], 1.0), r"q_start: expected shape \(k,\), got shape \(1, 2\)"),
        (("a", 1.0, 1.0), r"q_start: expected a vector"),
    ],
)
def test_bad_polynomial_input(make, args, match):
    with pytest.raises(ValueError, match=match):
        make(*args)


def test_bad_boundary_values():
    with pytest.raises(ValueError, match=r"qd_start: expected shape \(2,\), got shape \(1,\)"):
        cubic([0.0, 0.0], [1.0, 1.0], 1.0, qd_start=[1.0])
    with pytest.raises(ValueError, match=r"qdd_end: expected finite"):
        quintic([0.0], [1.0], 1.0, qdd_end=[np.inf])
    with pytest.raises(ValueError, match=r"qd_end: expected shape \(3,\), got shape \(\)"):
        quintic([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], 1.0, qd_end=0.0)


def test_bad_trapezoidal_input():
    with pytest.raises(ValueError, match=r"qd_max: expected every entry > 0"):
        trapezoidal([0.0], [1.0], qd_max=0.0, qdd_max=1.0)
    with pytest.raises(ValueError, match=r"qdd_max: expected shape \(2,\), got shape \(3,\)"):
        trapezoidal([0.0, 0.0], [1.0, 1.0], qd_max=1.0, qdd_max=[1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=r"qd_max: expected finite"):
        trapezoidal([0.0], [1.0], qd_max=np.inf, qdd_max=1.0)
    with pytest.raises(ValueError, match=r"duration: expected a number > 0"):
        trapezoidal([0.0], [1.0], qd_max=1.0, qdd_max=1.0, duration=0.0)
    with pytest.raises(TypeError):  # the limits are required
        trapezoidal([0.0], [1.0])


@pytest.mark.parametrize(
    "call",
    [
        lambda: cubic(0.0, 1.0, 1.0, qdd_start=0.0),  # a cubic has no acceleration condition
        lambda: quintic(0.0, 1.0, 1.0, T=1.0),
        lambda: minimum_jerk(0.0, 1.0, 1.0, qd_start=0.0),
        lambda: trapezoidal(0.0, 1.0, qd_max=1.0, qdd_max=1.0, vmax=1.0),
        lambda: via_points([0.0, 1.0], [0.0, 1.0], bc_type="natural"),
    ],
)
def test_unknown_keywords_are_value_errors(call):
    with pytest.raises(ValueError, match=r"unknown keyword argument"):
        call()


def test_piecewise_polynomial_checks_its_input():
    with pytest.raises(ValueError, match=r"breaks: expected strictly increasing"):
        PiecewisePolynomial([0.0, 1.0, 1.0], np.zeros((2, 2, 1)))
    with pytest.raises(ValueError, match=r"coefficients: expected shape \(1, d \+ 1, n\), got shape \(2, 2, 1\)"):
        PiecewisePolynomial([0.0, 1.0], np.zeros((2, 2, 1)))
    with pytest.raises(ValueError, match=r"breaks: expected breaks\[0\] >= 0"):
        PiecewisePolynomial([-1.0, 1.0], np.zeros((1, 2, 1)))


def test_setpoint_refuses_an_empty_vector():
    with pytest.raises(ValueError, match=r"^q_des: expected at least one joint, got an empty vector"):
        Setpoint([])
