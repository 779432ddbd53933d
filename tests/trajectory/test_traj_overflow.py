"""Bad input and float64's range: every builder names the user's argument, none returns inf or NaN.

Issue 8, section 5: ``cubic(0, 1, 1e300)`` raised a raw OverflowError and
``cubic(0, 1, 1e-300)`` named the internal ``coefficients``. Every builder now
either refuses its input with a ``ValueError`` that starts with the name of
the argument at fault, or returns a reference that is finite at every time.
"""

import math

import numpy as np
import pytest

from torquelab.trajectory import (
    PiecewisePolynomial,
    Setpoint,
    Sinusoid,
    cubic,
    minimum_jerk,
    quintic,
    sinusoid,
    trapezoidal,
    trapezoidal_min_duration,
    via_points,
)

# Every warning is an error here: an overflow that only warns (RuntimeWarning
# from NumPy or SciPy) before being refused is still a leak of internals.
pytestmark = pytest.mark.filterwarnings("error")

BIG = float(np.finfo(np.float64).max)
TINY = 5e-324  # the smallest subnormal

# Durations from the smallest subnormal to the largest float, two per decade.
DURATIONS = [TINY, 1e-320, *np.logspace(-300, 308, 1217).tolist(), BIG]

POLYNOMIALS = {"cubic": cubic, "quintic": quintic, "minimum_jerk": minimum_jerk}


def all_finite(traj, times):
    for t in times:
        ref = traj(float(t))
        if not all(np.all(np.isfinite(x)) for x in (ref.q, ref.qd, ref.qdd)):
            return False
    return True


def probe_times(traj):
    """Times where an overflow shows first: segment ends (largest powers of tau), just inside them, beyond."""
    b = np.asarray(traj.breaks, dtype=float)
    if b.size < 2:
        return [0.0, 1.0]
    inside = np.concatenate([np.nextafter(b[1:], -np.inf), b[:-1] + 0.5 * np.diff(b)])
    return np.concatenate([b, inside, [-1.0, b[-1] * 2.0 if b[-1] < BIG / 2 else BIG]])


@pytest.mark.parametrize("name", sorted(POLYNOMIALS))
def test_polynomial_durations_across_the_whole_float_range(name):
    make = POLYNOMIALS[name]
    for T in DURATIONS:
        try:
            traj = make([0.0, -2.0], [1.0, 3.0], T)
        except ValueError as exc:
            assert str(exc).startswith("duration: expected a duration"), (T, str(exc))
            assert repr(T) in str(exc)  # what came
            # only durations far beyond any physical motion are refused
            assert not 1e-50 <= T <= 1e50, T
            continue
        assert all_finite(traj, probe_times(traj)), T


@pytest.mark.parametrize("name", sorted(POLYNOMIALS))
@pytest.mark.parametrize("T, expected", [(1e300, r"of at most [0-9.e+]+ s"), (1e-300, r"for which q, qd and qdd stay")])
def test_issue_cases_name_the_duration(name, T, expected):
    with pytest.raises(ValueError, match=r"^duration: expected a duration " + expected) as info:
        POLYNOMIALS[name](0, 1, T)
    assert "coefficients" not in str(info.value)
    assert repr(T) in str(info.value)


def test_large_boundary_velocities_with_a_short_duration_name_the_duration():
    with pytest.raises(ValueError, match=r"^duration: .* (q|qd|qdd) of joint 0 (reaching|overflowing)"):
        cubic(0.0, 1.0, 1e-3, qd_start=1e306)


@pytest.mark.parametrize("make", [cubic, quintic, minimum_jerk])
@pytest.mark.parametrize(
    "bad, match",
    [
        ("1", r"^duration: expected a real number, got '1'"),
        (True, r"^duration: expected a real number, got True"),
        (np.nan, r"^duration: expected a finite number"),
        (-np.inf, r"^duration: expected a finite number"),
        (np.array([1.0, 2.0]), r"^duration: expected a real number"),
        (None, r"^duration: expected a real number"),
    ],
)
def test_polynomial_bad_duration(make, bad, match):
    with pytest.raises(ValueError, match=match):
        make(0.0, 1.0, bad)


BUILDERS_WITH_Q_START = {
    "cubic": lambda q0, q1: cubic(q0, q1, 1.0),
    "quintic": lambda q0, q1: quintic(q0, q1, 1.0),
    "minimum_jerk": lambda q0, q1: minimum_jerk(q0, q1, 1.0),
    "trapezoidal": lambda q0, q1: trapezoidal(q0, q1, qd_max=1.0, qdd_max=1.0),
    "trapezoidal_min_duration": lambda q0, q1: trapezoidal_min_duration(q0, q1, qd_max=1.0, qdd_max=1.0),
}


@pytest.mark.parametrize("name", sorted(BUILDERS_WITH_Q_START))
@pytest.mark.parametrize(
    "q0, q1, match",
    [
        ([], [], r"^q_start: expected at least one joint, got an empty vector"),
        ([-1e308], [1e308], r"^q_start: expected entries of magnitude at most"),  # q_end - q_start overflowed
        ([0.0], [BIG], r"^q_end: expected entries of magnitude at most"),
        ([True], [1.0], r"^q_start: expected a vector"),
        (["0"], [1.0], r"^q_start: expected a vector"),
        ([0.0], [np.nan], r"^q_end: expected finite values"),
        ([0.0, 0.0], [1.0], r"^q_end: expected shape \(2,\), got shape \(1,\)"),
    ],
)
def test_endpoints(name, q0, q1, match):
    with pytest.raises(ValueError, match=match):
        BUILDERS_WITH_Q_START[name](q0, q1)


def test_trapezoidal_limits_and_durations():
    # limits so small the move takes longer than a float can count
    with pytest.raises(ValueError, match=r"^qd_max, qdd_max: expected limits under which every joint arrives"):
        trapezoidal_min_duration([0.0], [1e300], qd_max=1e-300, qdd_max=1.0)
    with pytest.raises(ValueError, match=r"^qd_max, qdd_max: expected limits under which every joint arrives"):
        trapezoidal([0.0], [1e300], qd_max=1e-300, qdd_max=1.0)
    # a finite move too long for t**2 in float64
    with pytest.raises(ValueError, match=r"^qd_max, qdd_max: expected limits giving a move of at most"):
        trapezoidal(0.0, 1.0, qd_max=1e-300, qdd_max=1e-300)
    with pytest.raises(ValueError, match=r"^duration: expected a duration of at most .* got 1e\+300"):
        trapezoidal(0.0, 1.0, qd_max=1.0, qdd_max=1.0, duration=1e300)
    for bad, match in (("3", r"expected a real number, got '3'"), (True, r"expected a real number"),
                       (np.inf, r"expected a finite number")):
        with pytest.raises(ValueError, match=r"^duration: " + match):
            trapezoidal(0.0, 1.0, qd_max=1.0, qdd_max=1.0, duration=bad)
    for bad in (True, "1", [np.nan], [1.0, 1.0]):
        with pytest.raises(ValueError, match=r"^qd_max: "):
            trapezoidal([0.0], [1.0], qd_max=bad, qdd_max=1.0)


def test_trapezoidal_limits_across_scales_are_finite_or_refused():
    # limits far apart in scale overflowed v**2 / a with a warning
    scales = [1e-300, 1e-150, 1e-20, 1.0, 1e20, 1e150, 1e300]
    for vmax in scales:
        for amax in scales:
            for distance in (1e-300, 1.0, 1e300):
                try:
                    traj = trapezoidal([0.0, 0.0], [distance, -0.5 * distance], qd_max=vmax, qdd_max=amax)
                except ValueError as exc:
                    assert str(exc).startswith("qd_max, qdd_max: expected limits"), str(exc)
                    continue
                assert math.isfinite(traj.duration)
                assert all_finite(traj, probe_times(traj)), (vmax, amax, distance)
                if distance >= 1.0:  # (moves of 1e-300 lose their end to underflow, finite but inexact)
                    np.testing.assert_allclose(traj(traj.duration).q, [distance, -0.5 * distance], rtol=1e-9)


def test_via_points_times_and_points():
    with pytest.raises(ValueError, match=r"^times: expected intervals of at most .* got \[0\.0, 1e\+300\]"):
        via_points([0.0, 1.0], [0.0, 1e300])
    with pytest.raises(ValueError, match=r"^times: expected intervals for which q, qd and qdd stay"):
        via_points([0.0, 1.0, 2.0], [0.0, 1e-300, 1.0])
    with pytest.raises(ValueError, match=r"^times: expected intervals long enough for the slopes .* times\[1\] = 5e-324"):
        via_points([0.0, 1.0, 2.0], [0.0, 5e-324, 1.0])
    with pytest.raises(ValueError, match=r"^points: expected entries of magnitude at most"):
        via_points([-1e308, 1e308], [0.0, 1.0])
    with pytest.raises(ValueError, match=r"^points: expected an \(m, n\) array of real numbers"):
        via_points([True, False], [0.0, 1.0])
    with pytest.raises(ValueError, match=r"^points: expected shape \(m, n\)"):
        via_points(np.zeros((2, 0)), [0.0, 1.0])
    for bad, match in (("ab", r"expected a vector of 2 real numbers"), ([False, True], r"expected a vector"),
                       ([0.0, np.inf], r"expected finite values"), ([0.0, 1.0, 2.0], r"expected shape \(2,\)")):
        with pytest.raises(ValueError, match=r"^times: " + match):
            via_points([0.0, 1.0], bad)


def test_via_points_spacings_across_the_float_range():
    for step in DURATIONS[::8]:
        times = [0.0, step, 2.0 * step] if step < BIG / 2 else [0.0, step]
        points = [[0.0, 1.0], [1.0, -1.0], [0.5, 0.0]][: len(times)]
        try:
            traj = via_points(points, times)
        except ValueError as exc:
            assert str(exc).startswith("times: expected intervals"), (step, str(exc))
            continue
        assert all_finite(traj, probe_times(traj)), step


def test_sinusoid():
    with pytest.raises(ValueError, match=r"^amplitude: expected at least one joint, got an empty vector"):
        sinusoid([], 1.0)
    with pytest.raises(ValueError, match=r"^frequency: expected frequencies for which qd .* got 1e\+300 Hz"):
        sinusoid(1.0, 1e300)
    with pytest.raises(ValueError, match=r"^frequency: expected frequencies .* amplitude 1e\+300"):
        sinusoid(1e300, 1e10)
    with pytest.raises(ValueError, match=r"^amplitude: expected entries of magnitude at most"):
        sinusoid(BIG, 1.0)
    for bad in ("1", True, [1.0, 2.0]):
        with pytest.raises(ValueError, match=r"^frequency: "):
            sinusoid([1.0], bad)
    # the public class checks its arguments as the builder does
    with pytest.raises(ValueError, match=r"^frequency: expected every entry > 0"):
        Sinusoid(np.ones(1), np.zeros(1), np.zeros(1), np.zeros(1))
    with pytest.raises(ValueError, match=r"^phase: expected shape \(2,\)"):
        Sinusoid(np.ones(2), np.ones(2), np.zeros(2), np.zeros(3))


def test_sinusoid_is_finite_at_every_finite_time():
    # omega t overflowed to inf for |t| > ~3e307 (sin(inf) is NaN); a huge
    # phase made omega t + phase overflow
    traj = sinusoid([1.0, 2.0], [1.0, 3.0], phase=[0.0, 1e308])
    times = [1e300, 1e307, 1e308, -BIG, BIG, np.nextafter(BIG, 0)]
    assert all_finite(traj, times)
    # the reduction is exact where t is a whole number of periods
    np.testing.assert_array_equal(sinusoid(1.0, 1.0)(1e308).q, sinusoid(1.0, 1.0)(0.0).q)
    fast = sinusoid(1e-3, 1e150)  # qdd = (2 pi 1e150)^2 1e-3 ~ 4e299, within range
    assert all_finite(fast, [0.1, 1e100, 1e200, BIG])


def test_piecewise_polynomial_refuses_what_would_evaluate_to_nan():
    # zero coefficients over a segment so long that tau**3 overflows: 0 * inf
    with pytest.raises(ValueError, match=r"^coefficients: expected segments of at most"):
        PiecewisePolynomial([0.0, 1e300], np.zeros((1, 4, 1)))
    # finite coefficients whose polynomial overflows on its segment
    with pytest.raises(ValueError, match=r"^coefficients: expected segments for which q, qd and qdd stay"):
        PiecewisePolynomial([0.0, 10.0], np.full((1, 4, 1), 1e307))
    with pytest.raises(ValueError, match=r"^coefficients: expected a \(K, d \+ 1, n\) array of real numbers"):
        PiecewisePolynomial([0.0, 1.0], np.ones((1, 2, 1), dtype=bool))
    with pytest.raises(ValueError, match=r"^coefficients: expected a \(K, d \+ 1, n\) array of real numbers"):
        PiecewisePolynomial([0.0, 1.0], "abc")
    with pytest.raises(ValueError, match=r"^coefficients: expected finite values"):
        PiecewisePolynomial([0.0, 1.0], [[[np.inf]]])
    with pytest.raises(ValueError, match=r"^label: expected a str or None"):
        PiecewisePolynomial([0.0, 1.0], np.zeros((1, 2, 1)), label=3)
    # degree 0 has no power of tau to overflow: any segment length is fine
    hold = PiecewisePolynomial([0.0, BIG], np.ones((1, 1, 1)))
    assert all_finite(hold, [0.0, 1e308, BIG])


def test_setpoint_bad_input():
    for bad, match in (([], r"expected at least one joint"), ([True], r"expected a vector"),
                       ([np.nan], r"expected finite"), ("a", r"expected a vector")):
        with pytest.raises(ValueError, match=r"^q_des: " + match):
            Setpoint(bad)
