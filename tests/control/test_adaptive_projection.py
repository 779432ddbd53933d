"""Slotine-Li with the estimate projected onto physically consistent parameters (issue 10)."""

import numpy as np
import pytest

import torquelab as tl
from torquelab.control.adaptive import project_physical

# eigh of a 4x4 pseudo-inertia of entries ~1 kg m^2 is exact to a few ulps
PSD_TOL = 1e-12


def _pseudo_inertia(p):
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = p
    I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    J = np.zeros((4, 4))
    J[:3, :3] = 0.5 * np.trace(I) * np.eye(3) - I
    J[:3, 3] = J[3, :3] = [hx, hy, hz]
    J[3, 3] = m
    return J


def _min_eig(theta, n):
    return min(np.linalg.eigvalsh(_pseudo_inertia(theta[10 * k : 10 * k + 10]))[0] for k in range(n))


def test_projection_is_the_identity_on_physical_parameters_and_lands_in_the_set():
    robot = tl.robots.load("panda")
    theta = robot.parameters
    np.testing.assert_array_equal(project_physical(theta, robot.n), theta)
    rng = np.random.default_rng(0)
    for _ in range(20):
        x = theta + rng.normal(scale=0.5, size=theta.shape)
        p = project_physical(x, robot.n)
        assert _min_eig(p, robot.n) >= -PSD_TOL and np.all(p[10 * robot.n :] >= 0)
        np.testing.assert_allclose(project_physical(p, robot.n), p, atol=1e-12)  # idempotent


def test_projection_never_moves_an_estimate_away_from_a_physical_truth():
    """Projection onto a convex set is non-expansive: in the pseudo-inertia norm the projected estimate is
    at least as close to any physical theta as the raw one."""
    robot = tl.robots.load("planar2")
    truth = robot.parameters
    rng = np.random.default_rng(1)
    for _ in range(50):
        x = truth + rng.normal(scale=1.0, size=truth.shape)
        p = project_physical(x, robot.n)
        for k in range(robot.n):
            s = slice(10 * k, 10 * k + 10)
            J_true, J_x, J_p = (_pseudo_inertia(v[s]) for v in (truth, x, p))
            assert np.linalg.norm(J_p - J_true) <= np.linalg.norm(J_x - J_true) + 1e-12


def test_projected_slotine_li_keeps_the_estimate_physical_and_tracks():
    plant = tl.robots.load("planar2")
    theta = plant.parameters.copy()
    theta[:20] *= 0.6  # a model 40 % light
    model = plant.with_parameters(theta)
    ref = tl.trajectory.fourier([0.3, -0.2], [0.5, 0.5], harmonics=3, base_frequency=0.3, seed=1)
    r0 = ref(0.0)
    runs = {}
    for proj in (False, True):
        extra = {"projection": True, "control_period": 1e-3} if proj else {}
        law = tl.control.SlotineLi(model, lam=5.0, kd=10.0, gamma=0.05, **extra)
        runs[proj] = tl.simulate(plant, law, ref, t_final=4.0, q0=r0.q, qd0=r0.qd)
    raw, projected = runs[False], runs[True]
    assert raw.success and projected.success
    assert min(_min_eig(z, 2) for z in raw.z[::50]) < -0.01  # the plain estimate leaves the physical set
    assert min(_min_eig(z, 2) for z in projected.z[::50]) >= -PSD_TOL
    assert np.abs(projected.error[-500:]).max() < 5e-3  # and still tracks


def test_projection_needs_the_runs_control_period():
    robot = tl.robots.load("planar2")
    with pytest.raises(ValueError, match="control_period: the projected law updates its estimate"):
        tl.control.SlotineLi(robot, lam=1.0, kd=1.0, gamma=1.0, projection=True)
    with pytest.raises(ValueError, match="control_period: only with projection=True"):
        tl.control.SlotineLi(robot, lam=1.0, kd=1.0, gamma=1.0, control_period=1e-3)
    law = tl.control.SlotineLi(robot, lam=1.0, kd=1.0, gamma=1.0, projection=True, control_period=1e-3)
    assert law.state_update == "discrete"
    with pytest.raises(ValueError, match="control_period: 0.002 s, but SlotineLi was built for control_period = 0.001 s"):
        tl.simulate(robot, law, tl.trajectory.Setpoint([0, 0]), t_final=0.01, q0=[0, 0], control_period=2e-3)
    res = tl.simulate(robot, law, tl.trajectory.Setpoint([0.1, 0]), t_final=0.01, q0=[0, 0])
    np.testing.assert_array_equal(res.rerun().z, res.z)  # the spec keeps projection and the period
