"""trapezoidal (LSPB): limits, synchronisation, time optimality, identities, closed forms."""

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from torquelab.trajectory import trapezoidal, trapezoidal_min_duration
from traj_checks import (
    assert_continuous_at_breaks,
    assert_derivatives_integrate_back,
    assert_holds,
    grid_with_breaks,
)

# Displacements are drawn without subnormal floats: a move of 1e-313 rad has
# no physical meaning and its durations (~1e-156 s) underflow when squared.
FAST = settings(max_examples=60, deadline=None)

# Limits are met up to rounding of the blend-time arithmetic (a few ulps).
LIMIT_RTOL = 1e-12


@st.composite
def move(draw):
    n = draw(st.integers(1, 4))
    pos = st.lists(st.floats(-3.0, 3.0, allow_subnormal=False), min_size=n, max_size=n).map(np.array)
    q0, q1 = draw(pos), draw(pos)
    if draw(st.booleans()):  # some joints do not move
        q1 = np.where(draw(st.lists(st.booleans(), min_size=n, max_size=n)), q0, q1)
    if draw(st.booleans()):  # some joints barely move
        tiny = np.array(draw(st.lists(st.floats(-1e-9, 1e-9, allow_subnormal=False), min_size=n, max_size=n)))
        q1 = np.where(draw(st.lists(st.booleans(), min_size=n, max_size=n)), q0 + tiny, q1)
    vmax = np.array(draw(st.lists(st.floats(0.1, 5.0, allow_subnormal=False), min_size=n, max_size=n)))
    amax = np.array(draw(st.lists(st.floats(0.1, 10.0, allow_subnormal=False), min_size=n, max_size=n)))
    stretch = draw(st.one_of(st.none(), st.floats(1.0, 3.0, allow_subnormal=False)))
    return q0, q1, vmax, amax, stretch


def _dense(traj):
    return grid_with_breaks(traj, points_per_segment=9)


# A move far shorter than the others: its blends last picoseconds and must
# survive (an earlier version merged them away and started it at cruise speed).
TINY_MOVE = (np.zeros(4), np.array([0.0, 0.0, 3.0, 1e-11]), np.ones(4), np.ones(4), None)


@FAST
@given(move())
@example(TINY_MOVE)
def test_limits_boundaries_and_identities(problem):
    q0, q1, vmax, amax, stretch = problem
    T_min = trapezoidal_min_duration(q0, q1, qd_max=vmax, qdd_max=amax)
    duration = None if stretch is None or T_min == 0 else stretch * T_min
    traj = trapezoidal(q0, q1, qd_max=vmax, qdd_max=amax, duration=duration)
    assert traj.duration == (T_min if duration is None else duration)
    assert_holds(traj, q0, q1)
    if traj.duration == 0:
        np.testing.assert_array_equal(q0, q1)
        return
    grid = _dense(traj)
    q, qd, qdd = traj.sample(grid)
    # never exceeds the limits
    assert np.all(np.abs(qd) <= vmax * (1 + LIMIT_RTOL))
    assert np.all(np.abs(qdd) <= amax * (1 + LIMIT_RTOL))
    # starts and ends at rest where asked
    np.testing.assert_allclose(q[0], q0, atol=1e-12)
    np.testing.assert_allclose(q[-1], q1, atol=1e-12)
    np.testing.assert_allclose(qd[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(qd[-1], 0.0, atol=1e-12)
    # q and qd continuous, qd and qdd the derivatives of q and qd
    assert_continuous_at_breaks(traj, orders=(0, 1))
    assert_derivatives_integrate_back(traj, grid)
    # monotone: every joint moves towards q_end only, and stays between the ends
    delta = q1 - q0
    assert np.all(qd * np.sign(delta) >= -1e-12)
    lo, hi = np.minimum(q0, q1), np.maximum(q0, q1)
    assert np.all((q >= lo - 1e-12) & (q <= hi + 1e-12))


@FAST
@given(move())
def test_synchronised_all_joints_start_and_finish_together(problem):
    q0, q1, vmax, amax, stretch = problem
    T_min = trapezoidal_min_duration(q0, q1, qd_max=vmax, qdd_max=amax)
    if T_min == 0:
        return
    traj = trapezoidal(q0, q1, qd_max=vmax, qdd_max=amax, duration=None if stretch is None else stretch * T_min)
    moving = q1 != q0
    T = traj.duration
    for t in (1e-6 * T, 0.5 * T, (1 - 1e-6) * T):
        qd = traj(t).qd
        assert np.all(np.sign(qd[moving]) == np.sign((q1 - q0)[moving])), t  # every moving joint is moving
        np.testing.assert_array_equal(qd[~moving], 0.0)


@FAST
@given(move())
def test_fastest_profile_is_time_optimal_for_the_slowest_joint(problem):
    # Time-optimal rest-to-rest under |qd| <= vmax, |qdd| <= amax (bang-coast-bang):
    # wherever the joint is below its velocity limit it accelerates or brakes
    # at its acceleration limit. The duration is therefore that joint's own
    # optimum, a lower bound for any synchronised motion.
    q0, q1, vmax, amax, _ = problem
    traj = trapezoidal(q0, q1, qd_max=vmax, qdd_max=amax)
    if traj.duration == 0:
        return
    D = np.abs(q1 - q0)
    # independent lower bounds: distance at top speed, and bang-bang time
    assert traj.duration >= np.max(D / vmax) * (1 - LIMIT_RTOL)
    assert traj.duration >= np.max(2 * np.sqrt(D / amax)) * (1 - LIMIT_RTOL)
    grid = _dense(traj)
    _, qd, qdd = traj.sample(grid)
    inside = (grid > 0) & (grid < traj.duration)
    j = None
    for k in range(traj.n):  # the slowest joint is the one that saturates the whole way
        below = np.abs(qd[inside, k]) < vmax[k] * (1 - 1e-9)
        if np.allclose(np.abs(qdd[inside, k][below]), amax[k], rtol=1e-12):
            j = k
    assert j is not None, "no joint moves time-optimally"


def test_long_move_reaches_qd_max_closed_form():
    # Spong et al., sec. 7.5 (LSPB): blend time tb = V / a, total t_f = D / V + V / a.
    D, V, a = 10.0, 1.0, 2.0
    traj = trapezoidal(0.0, D, qd_max=V, qdd_max=a)
    assert traj.duration == pytest.approx(D / V + V / a, rel=1e-15)
    grid = np.linspace(0, traj.duration, 2001)
    _, qd, qdd = traj.sample(grid)
    assert np.max(qd) == pytest.approx(V, rel=1e-15)
    tb = V / a
    cruise = (grid > tb) & (grid < traj.duration - tb)
    np.testing.assert_allclose(qd[cruise], V, rtol=1e-14)
    np.testing.assert_allclose(qdd[grid < tb], a, rtol=1e-15)
    np.testing.assert_allclose(traj(tb).q, 0.5 * a * tb**2, rtol=1e-14)
    np.testing.assert_allclose(traj(traj.duration / 2).q, D / 2, rtol=1e-14)


def test_short_move_is_triangular():
    D, V, a = 0.5, 10.0, 2.0
    traj = trapezoidal([0.0], [-D], qd_max=V, qdd_max=a)
    assert traj.duration == pytest.approx(2 * np.sqrt(D / a), rel=1e-15)
    np.testing.assert_allclose(traj(traj.duration / 2).qd, -np.sqrt(a * D), rtol=1e-14)


def test_given_duration_is_kept_and_symmetric():
    q0, q1 = np.array([0.0, 1.0, -1.0]), np.array([2.0, 1.0, 0.5])
    traj = trapezoidal(q0, q1, qd_max=[1.0, 1.0, 2.0], qdd_max=3.0, duration=4.0)
    assert traj.duration == 4.0
    # point symmetry of each trapezoid about its midpoint
    for t in np.linspace(0, 2, 9):
        a, b = traj(t), traj(4.0 - t)
        np.testing.assert_allclose(a.q - q0, q1 - b.q, atol=1e-13)
        np.testing.assert_allclose(a.qd, b.qd, atol=1e-13)
    # each moving joint blends at full acceleration
    np.testing.assert_allclose(np.abs(traj(1e-9).qdd), [3.0, 0.0, 3.0], rtol=1e-15)


def test_docstring_example_duration():
    # joint 0: D = 2, D a = 4 >= V^2 = 1, so T = D/V + V/a = 2.5; joint 1 (D = 1) is slowed to it.
    traj = trapezoidal([0.0, 0.0], [2.0, 1.0], qd_max=1.0, qdd_max=2.0)
    assert traj.duration == 2.5


def test_minimum_duration_is_accepted_exactly():
    q0, q1 = [0.0, 0.3], [1.0, -2.0]
    fast = trapezoidal(q0, q1, qd_max=[0.7, 1.1], qdd_max=[0.9, 5.0])
    again = trapezoidal(q0, q1, qd_max=[0.7, 1.1], qdd_max=[0.9, 5.0], duration=fast.duration)
    for t in np.linspace(0, fast.duration, 17):
        np.testing.assert_allclose(again(t).q, fast(t).q, atol=1e-13)


def test_too_short_duration_raises_naming_the_minimum():
    T_min = trapezoidal_min_duration(0.0, 1.0, qd_max=1.0, qdd_max=1.0)
    assert T_min == 2.0
    with pytest.raises(ValueError, match=r"duration: expected at least 2\.0 s.*got 1\.9"):
        trapezoidal(0.0, 1.0, qd_max=1.0, qdd_max=1.0, duration=1.9)


def test_nothing_moves():
    traj = trapezoidal([1.0, 2.0], [1.0, 2.0], qd_max=1.0, qdd_max=1.0)
    assert traj.duration == 0.0
    for t in (-1.0, 0.0, 1.0):
        np.testing.assert_array_equal(traj(t).q, [1.0, 2.0])
        np.testing.assert_array_equal(traj(t).qd, [0.0, 0.0])
    held = trapezoidal([1.0, 2.0], [1.0, 2.0], qd_max=1.0, qdd_max=1.0, duration=3.0)
    assert held.duration == 3.0
    np.testing.assert_array_equal(held(1.5).q, [1.0, 2.0])
