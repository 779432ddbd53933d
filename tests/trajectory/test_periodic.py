"""sinusoid: derivatives, periodicity, parameters, defined for all t."""

import math

import numpy as np
import pytest

from torquelab.trajectory import sinusoid
from traj_checks import quadrature_increments

# Three-point Gauss-Legendre on steps of h integrates a sinusoid of angular
# frequency w with relative error ~ (w h)^6 / 2e4: below 1e-11 for w h <= 0.05.
SMOOTH_QUAD_ATOL = 1e-10


def test_derivatives_integrate_back():
    traj = sinusoid([0.5, 0.2, 0.0], [1.0, 0.3, 2.0], offset=[0.0, 1.0, -0.5], phase=[0.1, -2.0, 0.0])
    grid = np.linspace(-1.0, 3.0, 2001)  # w h <= 2 pi * 2 * 0.002 = 0.025
    q, qd, _ = traj.sample(grid)
    iq, iqd = quadrature_increments(traj, grid)
    np.testing.assert_allclose(np.diff(q, axis=0), iq, atol=SMOOTH_QUAD_ATOL)
    np.testing.assert_allclose(np.diff(qd, axis=0), iqd, atol=SMOOTH_QUAD_ATOL)


def test_closed_form_and_periodicity():
    A, f, c, p = np.array([0.5, -0.2]), np.array([2.0, 0.25]), np.array([0.1, 1.0]), np.array([0.3, 0.0])
    traj = sinusoid(A, f, offset=c, phase=p)
    assert traj.duration == math.inf
    w = 2 * np.pi * f
    for t in (-3.3, 0.0, 0.7, 12.0):
        ref = traj(t)
        np.testing.assert_allclose(ref.q, c + A * np.sin(w * t + p), atol=1e-14)
        np.testing.assert_allclose(ref.qd, A * w * np.cos(w * t + p), atol=1e-13)
        # qdd = -w^2 (q - offset): the harmonic-oscillator identity
        np.testing.assert_allclose(ref.qdd, -(w**2) * (ref.q - c), atol=1e-12)
        later = traj(t + 4.0)  # 4 s is a whole number of periods of both joints
        np.testing.assert_allclose(later.q, ref.q, atol=1e-12)
        np.testing.assert_allclose(later.qd, ref.qd, atol=1e-11)


def test_scalars_broadcast_frequency_and_phase_but_not_offset():
    traj = sinusoid([1.0, 2.0], 0.5, phase=np.pi / 2)
    np.testing.assert_allclose(traj(0.0).q, [1.0, 2.0], atol=1e-15)
    np.testing.assert_array_equal(traj.frequency, [0.5, 0.5])
    one = sinusoid(1.0, 1.0)
    assert one.n == 1
    with pytest.raises(ValueError, match=r"offset: expected shape \(2,\), got shape \(\)"):
        sinusoid([1.0, 2.0], 1.0, offset=0.0)


def test_bad_parameters():
    with pytest.raises(ValueError, match=r"frequency: expected every entry > 0"):
        sinusoid([1.0], [0.0])
    with pytest.raises(ValueError, match=r"frequency: expected shape \(2,\), got shape \(3,\)"):
        sinusoid([1.0, 2.0], [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=r"amplitude: expected finite"):
        sinusoid([np.nan], 1.0)
    with pytest.raises(ValueError, match=r"phase: expected a finite number"):
        sinusoid([1.0], 1.0, phase=np.inf)
    with pytest.raises(ValueError, match=r"unknown keyword argument\(s\) \['freq'\]"):
        sinusoid([1.0], freq=1.0)
