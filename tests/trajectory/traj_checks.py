"""Independent checks shared by the trajectory tests.

They never go through the evaluator they check except where they say so:
derivatives are checked by integrating them back with a quadrature, and
one-sided limits at segment boundaries are computed from the public
coefficients with numpy.polynomial.
"""

import numpy as np
from numpy.polynomial import polynomial as P

# Three-point Gauss-Legendre on [-1, 1]: exact for polynomials of degree <= 5,
# which covers qd and qdd of every piecewise polynomial here (degree <= 5).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(3)

# What is left after an exact quadrature is rounding in the polynomial
# evaluation: a few hundred ulps of the trajectory's scale.
EXACT_RTOL = 1e-10


def scale(traj, grid):
    """A magnitude of q, qd and qdd along grid (to make tolerances relative)."""
    q, qd, qdd = traj.sample(grid)
    return 1.0 + np.max(np.abs(q)) + np.max(np.abs(qd)) + np.max(np.abs(qdd)) * (grid[-1] - grid[0] + 1.0)


def quadrature_increments(traj, grid):
    """Per interval of grid, (int qd dt, int qdd dt), each of shape (len(grid) - 1, n)."""
    a, b = grid[:-1], grid[1:]
    half, mid = 0.5 * (b - a), 0.5 * (a + b)
    iq = np.zeros((len(a), traj.n))
    iqd = np.zeros((len(a), traj.n))
    for x, w in zip(_GL_X, _GL_W):
        _, qd, qdd = traj.sample(mid + half * x)
        iq += (w * half)[:, None] * qd
        iqd += (w * half)[:, None] * qdd
    return iq, iqd


def assert_derivatives_integrate_back(traj, grid, rtol=EXACT_RTOL):
    """q(b) - q(a) == int_a^b qd and qd(b) - qd(a) == int_a^b qdd on every grid interval.

    Exact for piecewise polynomials of degree <= 5 when grid contains every
    segment boundary; it also fails on any jump of q or qd at a grid point.
    """
    q, qd, _ = traj.sample(grid)
    iq, iqd = quadrature_increments(traj, grid)
    s = scale(traj, grid)
    np.testing.assert_allclose(np.diff(q, axis=0), iq, rtol=0, atol=rtol * s)
    np.testing.assert_allclose(np.diff(qd, axis=0), iqd, rtol=0, atol=rtol * s)


def grid_with_breaks(traj, points_per_segment=7):
    """A time grid containing every segment boundary, refined inside each segment."""
    b = np.asarray(traj.breaks)
    inner = [np.linspace(b[k], b[k + 1], points_per_segment + 1)[:-1] for k in range(len(b) - 1)]
    return np.concatenate(inner + [b[-1:]])


def one_sided(traj, k, side):
    """(q, qd, qdd) at breaks[k] from segment k - 1 (side='left') or k ('right'), via numpy.polynomial."""
    b, c = np.asarray(traj.breaks), np.asarray(traj.coefficients)
    seg, tau = (k - 1, b[k] - b[k - 1]) if side == "left" else (k, 0.0)
    coef = c[seg]  # (d + 1, n), ascending powers
    return tuple(P.polyval(tau, P.polyder(coef, r) if r else coef) for r in range(3))


def assert_continuous_at_breaks(traj, orders=(0, 1), rtol=EXACT_RTOL):
    """Left and right limits agree at every interior boundary, for the given derivative orders."""
    grid = grid_with_breaks(traj)
    s = scale(traj, grid)
    for k in range(1, len(traj.breaks) - 1):
        left, right = one_sided(traj, k, "left"), one_sided(traj, k, "right")
        for r in orders:
            np.testing.assert_allclose(left[r], right[r], rtol=0, atol=rtol * s, err_msg=f"order {r} at break {k}")


def assert_holds(traj, q_start, q_end, *, t_before=-1.0):
    """Held start before the start and held end after the end, at rest."""
    zero = np.zeros(traj.n)
    for t, q in ((t_before, q_start), (traj.duration + 1.0, q_end), (traj.duration + 1e6, q_end)):
        ref = traj(t)
        # The held end is the last polynomial evaluated at the end: equal to
        # q_end up to rounding in that evaluation.
        np.testing.assert_allclose(ref.q, q, rtol=EXACT_RTOL, atol=EXACT_RTOL)
        np.testing.assert_array_equal(ref.qd, zero)
        np.testing.assert_array_equal(ref.qdd, zero)
