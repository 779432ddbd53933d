"""cubic, quintic, minimum_jerk: boundary conditions, identities, closed forms, optimality."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import torquelab as tl
from torquelab.trajectory import cubic, minimum_jerk, quintic
from traj_checks import (
    EXACT_RTOL,
    assert_derivatives_integrate_back,
    assert_holds,
    grid_with_breaks,
    scale,
)

# Hypothesis examples are bounded so that the whole suite stays fast.
FAST = settings(max_examples=40, deadline=None)

finite = st.floats(-5.0, 5.0, allow_nan=False, allow_subnormal=False)
durations = st.floats(0.05, 20.0, allow_subnormal=False)


@st.composite
def boundary_problem(draw):
    n = draw(st.integers(1, 4))
    vec = st.lists(finite, min_size=n, max_size=n).map(np.array)
    return n, draw(vec), draw(vec), draw(durations), draw(vec), draw(vec), draw(vec), draw(vec)


def _bc_atol(traj):
    # Boundary values come from coefficients divided by powers of T; relative
    # to the trajectory's scale they are met to rounding.
    return EXACT_RTOL * scale(traj, grid_with_breaks(traj))


@FAST
@given(boundary_problem())
def test_cubic_meets_boundary_conditions(problem):
    n, q0, q1, T, v0, v1, _, _ = problem
    traj = cubic(q0, q1, T, qd_start=v0, qd_end=v1)
    atol = _bc_atol(traj)
    assert traj.n == n and traj.duration == T
    start, end = traj(0.0), traj(T)
    np.testing.assert_allclose(start.q, q0, rtol=0, atol=atol)
    np.testing.assert_allclose(start.qd, v0, rtol=0, atol=atol)
    np.testing.assert_allclose(end.q, q1, rtol=0, atol=atol)
    np.testing.assert_allclose(end.qd, v1, rtol=0, atol=atol)
    assert_derivatives_integrate_back(traj, grid_with_breaks(traj))
    assert_holds(traj, q0, q1)


@FAST
@given(boundary_problem())
def test_quintic_meets_boundary_conditions(problem):
    n, q0, q1, T, v0, v1, a0, a1 = problem
    traj = quintic(q0, q1, T, qd_start=v0, qd_end=v1, qdd_start=a0, qdd_end=a1)
    atol = _bc_atol(traj)
    start, end = traj(0.0), traj(T)
    for got, want in ((start.q, q0), (start.qd, v0), (start.qdd, a0), (end.q, q1), (end.qd, v1), (end.qdd, a1)):
        np.testing.assert_allclose(got, want, rtol=0, atol=atol)
    assert_derivatives_integrate_back(traj, grid_with_breaks(traj))
    assert_holds(traj, q0, q1)


def test_rest_to_rest_is_continuous_at_both_ends():
    # Holding at rest continues a rest-to-rest motion with continuous q and qd
    # (and qdd for the quintic): compare just inside and just outside.
    eps = 1e-7
    for traj, orders in ((cubic([0.2, -1.0], [1.0, 2.0], 1.5), (0, 1)), (quintic([0.2, -1.0], [1.0, 2.0], 1.5), (0, 1, 2))):
        for t in (0.0, traj.duration):
            inside, outside = traj(t + (eps if t == 0 else -eps)), traj(t + (-eps if t == 0 else eps))
            for r in orders:
                a, b = (inside.q, inside.qd, inside.qdd)[r], (outside.q, outside.qd, outside.qdd)[r]
                # A C^r function moves by at most O(eps * next derivative) across 2 eps.
                np.testing.assert_allclose(a, b, atol=1e-5)


def test_cubic_rest_to_rest_closed_form():
    # Spong et al., Robot Modeling and Control, sec. 7.5: the rest-to-rest cubic is
    # q0 + h (3 s^2 - 2 s^3), s = t/T; peak velocity 3h / (2T) at the midpoint.
    q0, q1, T = np.array([0.5, -1.0]), np.array([2.0, 1.0]), 3.0
    traj = cubic(q0, q1, T)
    h = q1 - q0
    for s in np.linspace(0, 1, 11):
        ref = traj(s * T)
        np.testing.assert_allclose(ref.q, q0 + h * (3 * s**2 - 2 * s**3), atol=1e-14)
        np.testing.assert_allclose(ref.qd, h * (6 * s - 6 * s**2) / T, atol=1e-14)
        np.testing.assert_allclose(ref.qdd, h * (6 - 12 * s) / T**2, atol=1e-14)
    np.testing.assert_allclose(traj(T / 2).qd, 1.5 * h / T, atol=1e-14)


def test_minimum_jerk_is_the_rest_to_rest_quintic():
    q0, q1, T = np.array([0.1, 0.7, -2.0]), np.array([1.0, 0.7, 3.0]), 2.5
    mj, qu = minimum_jerk(q0, q1, T), quintic(q0, q1, T)
    h = q1 - q0
    for t in np.linspace(-0.5, T + 0.5, 23):
        a, b = mj(t), qu(t)
        np.testing.assert_allclose(a.q, b.q, atol=1e-13)
        np.testing.assert_allclose(a.qd, b.qd, atol=1e-13)
        np.testing.assert_allclose(a.qdd, b.qdd, atol=1e-13)
    # Closed-form peaks (Flash & Hogan 1985): velocity 15 h / (8 T) at the
    # midpoint, acceleration 10 h / (sqrt(3) T^2) at s = 1/2 - sqrt(3)/6.
    np.testing.assert_allclose(mj(T / 2).qd, 15 * h / (8 * T), atol=1e-13)
    s_peak = 0.5 - np.sqrt(3) / 6
    np.testing.assert_allclose(mj(s_peak * T).qdd, 10 * h / (np.sqrt(3) * T**2), atol=1e-12)


def test_minimum_jerk_minimises_squared_jerk():
    # Any admissible perturbation keeps the six boundary conditions:
    # phi(s) = s^3 (1 - s)^3 times a constant. The cost int (j + c j_phi)^2 is
    # minimal at c = 0 exactly when int j j_phi = 0 (first-order optimality).
    # The jerk j of the trajectory is taken by central differences of qdd, an
    # independent path from its coefficients.
    T, h = 2.0, 1.3
    traj = minimum_jerk(0.0, h, T)
    x, w = np.polynomial.legendre.leggauss(20)  # exact for polynomials up to degree 39
    t = 0.5 * T * (x + 1)
    step = 1e-4  # central-difference error ~ step^2 * |q^(5)| ~ 1e-7 relative
    jerk = np.array([(traj(tk + step).qdd[0] - traj(tk - step).qdd[0]) / (2 * step) for tk in t])
    s = t / T
    phi3 = np.polynomial.Polynomial([0, 0, 0, 1, -3, 3, -1]).deriv(3)  # d^3/ds^3 of s^3 (1-s)^3
    j_phi = phi3(s) / T**3
    cross = np.sum(0.5 * T * w * jerk * j_phi)
    norm = np.sqrt(np.sum(0.5 * T * w * jerk**2) * np.sum(0.5 * T * w * j_phi**2))
    assert abs(cross) < 1e-6 * norm
    # so every admissible perturbation costs more
    cost = lambda c: np.sum(0.5 * T * w * (jerk + c * j_phi) ** 2)
    assert all(cost(c) > cost(0.0) for c in (-1.0, -1e-2, 1e-2, 1.0))


def test_joints_are_independent():
    q0, q1, v0, v1 = [0.0, 1.0, -1.0], [2.0, 1.0, 0.5], [0.3, 0.0, -0.2], [0.0, 1.0, 0.0]
    traj = cubic(q0, q1, 1.7, qd_start=v0, qd_end=v1)
    for j in range(3):
        single = cubic(q0[j], q1[j], 1.7, qd_start=[v0[j]], qd_end=[v1[j]])
        for t in np.linspace(0, 1.7, 9):
            np.testing.assert_allclose(traj(t).q[j], single(t).q[0], atol=1e-14)
            np.testing.assert_allclose(traj(t).qd[j], single(t).qd[0], atol=1e-14)


def test_scalar_means_one_joint():
    traj = quintic(0.0, 1.0, 2.0)
    assert traj.n == 1
    ref = traj(1.0)
    assert ref.q.shape == ref.qd.shape == ref.qdd.shape == (1,)
    assert ref.q.dtype == np.float64
    np.testing.assert_allclose(ref.q, [0.5], atol=1e-15)


@pytest.mark.parametrize("make", [cubic, quintic, minimum_jerk])
def test_not_moving_stays_put(make):
    traj = make([0.3, -0.2], [0.3, -0.2], 1.0)
    for t in np.linspace(-1, 2, 13):
        ref = traj(t)
        np.testing.assert_allclose(ref.q, [0.3, -0.2], atol=1e-15)
        np.testing.assert_allclose(ref.qd, 0.0, atol=1e-15)


def test_a_polynomial_gives_its_jerk_and_snap_as_the_derivatives_of_its_acceleration():
    # an independent path: central differences of qdd (error O(h^2) ~ 1e-8 of the scale at h = 1e-4 s)
    traj = tl.trajectory.via_points([[0.0, 0.0], [0.5, -0.2], [0.1, 0.4]], [0.0, 0.6, 1.5])
    h = 1e-4
    for t in (0.1, 0.37, 0.9, 1.2):
        ref = traj(t)
        jerk = (traj(t + h).qdd - traj(t - h).qdd) / (2 * h)
        snap = (traj(t + h).qdd - 2 * ref.qdd + traj(t - h).qdd) / h ** 2
        np.testing.assert_allclose(ref.qddd, jerk, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(ref.qdddd, snap, rtol=1e-4, atol=1e-3)
    qddd, qdddd = traj.higher_derivatives(2.0)  # held at rest after the end
    assert not qddd.any() and not qdddd.any()
