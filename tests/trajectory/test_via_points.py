"""via_points: interpolation, C2 continuity at the via points, clamped ends, identities."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from torquelab.trajectory import cubic, via_points
from traj_checks import (
    EXACT_RTOL,
    assert_continuous_at_breaks,
    assert_derivatives_integrate_back,
    assert_holds,
    grid_with_breaks,
    scale,
)

FAST = settings(max_examples=40, deadline=None)


@st.composite
def spline_problem(draw):
    m = draw(st.integers(2, 6))
    n = draw(st.integers(1, 3))
    points = np.array(draw(st.lists(st.lists(st.floats(-3.0, 3.0, allow_subnormal=False), min_size=n, max_size=n), min_size=m, max_size=m)))
    start = draw(st.floats(0.0, 2.0, allow_subnormal=False))
    steps = draw(st.lists(st.floats(0.1, 3.0, allow_subnormal=False), min_size=m - 1, max_size=m - 1))
    times = start + np.concatenate([[0.0], np.cumsum(steps)])
    vel = st.lists(st.floats(-2.0, 2.0, allow_subnormal=False), min_size=n, max_size=n).map(np.array)
    return points, times, draw(vel), draw(vel)


@FAST
@given(spline_problem())
def test_interpolates_and_is_c2(problem):
    points, times, v0, v1 = problem
    traj = via_points(points, times, qd_start=v0, qd_end=v1)
    assert traj.n == points.shape[1] and traj.duration == times[-1]
    atol = EXACT_RTOL * scale(traj, grid_with_breaks(traj))
    for p, t in zip(points, times):
        np.testing.assert_allclose(traj(t).q, p, rtol=0, atol=atol)
    np.testing.assert_allclose(traj(times[0]).qd, v0, rtol=0, atol=atol)
    np.testing.assert_allclose(traj(times[-1]).qd, v1, rtol=0, atol=atol)
    # position, velocity and acceleration continuous at every interior via point
    assert_continuous_at_breaks(traj, orders=(0, 1, 2))
    assert_derivatives_integrate_back(traj, grid_with_breaks(traj))
    assert_holds(traj, points[0], points[-1], t_before=times[0] - 1.0)


def test_two_points_is_the_cubic():
    # An independent implementation of the same boundary-value problem.
    q0, q1, v0, v1 = [0.0, 1.0], [1.5, -0.5], [0.2, 0.0], [-0.4, 1.0]
    spline = via_points([q0, q1], [0.0, 2.0], qd_start=v0, qd_end=v1)
    poly = cubic(q0, q1, 2.0, qd_start=v0, qd_end=v1)
    for t in np.linspace(-0.5, 2.5, 25):
        a, b = spline(t), poly(t)
        np.testing.assert_allclose(a.q, b.q, atol=1e-13)
        np.testing.assert_allclose(a.qd, b.qd, atol=1e-13)
        np.testing.assert_allclose(a.qdd, b.qdd, atol=1e-13)


def test_starts_late_and_holds_before():
    traj = via_points([0.5, 1.0, 0.0], [1.0, 2.0, 4.0])
    assert traj.n == 1
    np.testing.assert_array_equal(traj(0.0).q, [0.5])
    np.testing.assert_array_equal(traj(0.5).qd, [0.0])
    np.testing.assert_allclose(traj(2.0).q, [1.0], atol=1e-14)
    # starting at rest (default), the hold joins with continuous velocity
    np.testing.assert_allclose(traj(1.0).qd, [0.0], atol=1e-14)


def test_straight_line_data_gives_a_straight_line():
    # Collinear points equally spaced in time with matching end velocities:
    # the clamped spline reproduces the line exactly (it is a cubic of degree 1).
    times = np.array([0.0, 0.5, 1.5, 2.0])
    slope = np.array([1.0, -2.0])
    points = np.outer(times, slope) + [0.3, 0.1]
    traj = via_points(points, times, qd_start=slope, qd_end=slope)
    for t in np.linspace(0, 2, 17):
        np.testing.assert_allclose(traj(t).q, 0.3 * np.array([1, 0]) + [0, 0.1] + slope * t, atol=1e-13)
        np.testing.assert_allclose(traj(t).qdd, 0.0, atol=1e-12)


@pytest.mark.parametrize(
    "times, match",
    [
        ([0.0, 1.0, 1.0], r"times: expected strictly increasing times, got times\[1\] = 1\.0 and times\[2\] = 1\.0"),
        ([0.0, 2.0, 1.0], r"times: expected strictly increasing"),
        ([-1.0, 0.0, 1.0], r"times: expected times\[0\] >= 0"),
        ([0.0, 1.0], r"times: expected shape \(3,\), got shape \(2,\)"),
        ([0.0, np.nan, 1.0], r"times: expected finite values"),
    ],
)
def test_bad_times(times, match):
    with pytest.raises(ValueError, match=match):
        via_points([[0.0], [1.0], [2.0]], times)


def test_bad_points():
    with pytest.raises(ValueError, match=r"points: expected shape \(m, n\) with m >= 2"):
        via_points([[0.0, 1.0]], [0.0])
    with pytest.raises(ValueError, match=r"points: expected finite"):
        via_points([[0.0], [np.inf]], [0.0, 1.0])
    with pytest.raises(ValueError, match=r"points: expected an \(m, n\) array"):
        via_points([[0.0, 1.0], [2.0]], [0.0, 1.0])
    with pytest.raises(ValueError, match=r"qd_end: expected shape \(2,\), got shape \(3,\)"):
        via_points([[0.0, 1.0], [2.0, 3.0]], [0.0, 1.0], qd_end=[0.0, 0.0, 0.0])
