"""Physically consistent identification (issue 21): the SDP over the pseudo-inertia LMIs.

Oracles: the plant itself (its torques on fresh random states, by its own
inverse dynamics), a physical-consistency check written here from the
definition (the pseudo-inertia ``integral [x; 1][x; 1]' dm`` from the link's
mass, centre of mass and inertia), and the least-squares covariance's
prediction of the error.
"""

import numpy as np
import pytest

import torquelab as tl
from torquelab import analysis as A
from torquelab import control as C

EXACT = 1e-6  # the bound on fresh torques from noise-free data (measured: 2e-13 puma, 1e-7 planar2)
ROUND_OFF = 1e-9  # relative: eigenvalue round-off of a physical link's pseudo-inertia after the polish
BAND = 5.0  # standard deviations: a Gaussian error passes 200 x 2 such checks with probability > 0.999
STATES = 200  # fresh random states per check


def _simulate(plant, model, t_final, seed):
    ref = tl.trajectory.fourier(np.zeros(plant.n), 0.6, qd_max=1.5, qdd_max=4.0, seed=seed, base_frequency=0.3,
                                harmonics=4)
    r0 = ref(0.0)
    return tl.simulate(plant, C.ComputedTorque(model, 100, 20), ref, t_final=t_final, q0=r0.q, qd0=r0.qd,
                       control_period=1e-3)


def _exact(plant, res, u=None):
    """Noise-free data: the samples with the plant's own acceleration under each held torque."""
    u = res.u if u is None else u
    qdd = np.array([plant.forward_dynamics(q, qd, v) for q, qd, v in zip(res.q, res.qd, res.u)])
    return {"t": res.t, "q": res.q, "qd": res.qd, "u": u, "qdd": qdd}


def _states(n, seed=9):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-np.pi, np.pi, n), rng.normal(size=n), rng.normal(size=n)) for _ in range(STATES)]


def _relative_torque_error(plant, robot):
    pairs = [(plant.inverse_dynamics(*s), robot.inverse_dynamics(*s)) for s in _states(plant.n)]
    a, b = np.array(pairs).transpose(1, 0, 2)
    return np.linalg.norm(a - b) / np.linalg.norm(a)


def _pseudo_inertia(m, c, I_c):
    """From the definition: integral [x; 1][x; 1]' dm = [[Sigma_c + m c c', m c], [m c', m]].

    Sigma_c = tr(I_c) / 2 - I_c is the second moment about the centre of mass.
    """
    S = 0.5 * np.trace(I_c) * np.eye(3) - I_c + m * np.outer(c, c)
    return np.block([[S, m * c[:, None]], [m * c[None, :], np.array([[m]])]])


def _assert_physical(robot, margin=0.0):
    theta = robot.parameters
    n = robot.n
    for k in range(n):
        p = theta[10 * k : 10 * k + 10]
        m = p[0]
        c = p[1:4] / m if m > 0 else np.zeros(3)
        I_o = np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])
        I_c = I_o - m * (c @ c * np.eye(3) - np.outer(c, c))  # parallel axis, back to the centre of mass
        J = _pseudo_inertia(m, c, I_c)
        scale = max(np.abs(J).max(), 1e-300)
        assert np.linalg.eigvalsh(J).min() >= -ROUND_OFF * scale, (k, np.linalg.eigvalsh(J))
        if margin:
            s = np.linalg.eigvalsh(0.5 * np.trace(I_c) * np.eye(3) - I_c)  # central second moments
            assert s.min() >= margin * (1 - 1e-6), (k, s)
    assert np.all(theta[10 * n :] >= 0)


@pytest.fixture(scope="module")
def planar():
    plant = tl.robots.load("planar2")  # thin rods, no friction: on the physical set's boundary
    return plant, _simulate(plant, plant.perturbed(0.3, seed=1), 5.0, seed=3)


@pytest.fixture(scope="module")
def corke_puma():
    plant = tl.robots.load("puma560").with_payload(2.5)  # links 1 and 3 not physical as published
    res = _simulate(plant, plant, 4.0, seed=1)
    return plant, res, A.identify(plant, res)


def test_noise_free_planar_returns_the_plant(planar):
    # the issue: round-off of ~1e-7 broke the triangle inequality or Coulomb >= 0, and robot was None
    plant, res = planar
    fit = A.identify(plant.perturbed(0.3, seed=1), res)
    assert fit.robot is not None and fit.solver_status.startswith("optimal")
    _assert_physical(fit.robot)
    assert _relative_torque_error(plant, fit.robot) <= EXACT
    # the midpoint rule's error (1.2e-8) pushes least squares just out of the physical set; the physical fit
    # gives up less than that error again (measured: 1.42e-8)
    assert fit.unconstrained_relative_residual <= fit.relative_residual <= 2 * fit.unconstrained_relative_residual
    np.testing.assert_allclose(fit.base_parameters, plant.base_parameters().P @ fit.robot.parameters, rtol=1e-12,
                               atol=1e-14)


def test_corke_puma_is_said_to_be_unphysical_and_the_nearest_physical_robot_given(corke_puma):
    plant, res, fit = corke_puma
    assert not fit.unconstrained_physical and "not physical" in fit.message and "nearest physical" in fit.message
    _assert_physical(fit.robot)
    # the midpoint rule's error puts least squares outside the physical set; the physical fit gives up a
    # little of the fit for it (measured: 3.07e-7 -> 3.17e-7)
    assert fit.unconstrained_relative_residual <= fit.relative_residual <= 1e-4
    assert fit.physical_distance > 0 and fit.largest_shift > 0


def test_a_physical_puma_is_reproduced_from_noise_free_data(corke_puma):
    corke, _, first = corke_puma
    plant = first.robot  # a physical robot (checked above): the plant of a second run
    res = _simulate(plant, corke, 4.0, seed=4)
    prior = tl.robots.load("puma560").perturbed(0.2, seed=2)
    fit = A.identify(prior, _exact(plant, res))
    _assert_physical(fit.robot)
    assert _relative_torque_error(plant, fit.robot) <= EXACT


def test_noisy_torques_stay_in_the_predicted_band(planar):
    plant, res = planar
    sigma = np.array([0.05, 0.02])  # N m
    rng = np.random.default_rng(0)
    data = _exact(plant, res, u=res.u + sigma * rng.normal(size=res.u.shape))
    truth = plant.base_parameters().values(plant.parameters)
    for noise in ("estimate", sigma):
        fit = A.identify(plant.perturbed(0.3, seed=1), data, torque_noise=noise)
        _assert_physical(fit.robot)
        np.testing.assert_allclose(fit.torque_noise, sigma, rtol=0.05)  # estimated from 5000 samples, or given
        base = plant.base_parameters()
        for q, qd, qdd in _states(plant.n):
            Yb = base.regressor(plant.regressor(q, qd, qdd))
            band = np.sqrt(np.einsum("ij,jk,ik->i", Yb, fit.covariance, Yb))
            err = Yb @ (fit.base_parameters - truth)  # = identified torque - plant torque
            assert np.all(np.abs(err) <= BAND * band), (noise, err, band)
        assert fit.physical_distance < 10  # the truth is physical: the estimate is within its noise of the set


def test_weights_follow_the_noise_per_joint(planar):
    # weighted least squares with sigma_j: the same as ordinary least squares on the rows scaled by 1/sigma_j
    plant, res = planar
    sigma = np.array([0.5, 0.01])
    fit = A.identify(plant, res, torque_noise=sigma, physical=False)
    base = plant.base_parameters()
    q, qd, qdd, u = _midpoint(res)
    rows = np.vstack([base.regressor(plant.regressor(*s)) / sigma[:, None] for s in zip(q, qd, qdd)])
    rhs = (u / sigma).reshape(-1)
    oracle = np.linalg.lstsq(rows, rhs, rcond=None)[0]
    np.testing.assert_allclose(fit.unconstrained_base_parameters, oracle, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(fit.covariance, np.linalg.inv(rows.T @ rows), rtol=1e-6)


def _midpoint(res):
    dt = np.diff(res.t)[:, None]
    return (0.5 * (res.q[1:] + res.q[:-1]), 0.5 * (res.qd[1:] + res.qd[:-1]), np.diff(res.qd, axis=0) / dt, res.u[:-1])


def test_margin_bounds_every_central_second_moment(planar):
    plant, res = planar
    fit = A.identify(plant, res, margin=1e-3)
    _assert_physical(fit.robot, margin=1e-3)


def test_unconstrained_mode_keeps_the_old_answer(planar):
    plant, res = planar
    old = A.identify(plant, res, physical=False)
    assert old.solver_status == "none" and old.physical_distance == 0.0
    np.testing.assert_array_equal(old.base_parameters, old.unconstrained_base_parameters)


def test_a_solver_that_stops_early_is_a_clear_error(planar, monkeypatch):
    from torquelab.analysis import _identify_physical

    monkeypatch.setattr(_identify_physical, "_MAX_ITER", 1)
    plant, res = planar
    with pytest.raises(RuntimeError, match="did not converge.*physical=False"):
        A.identify(plant, res)


@pytest.mark.parametrize("kwargs, needle", [
    ({"torque_noise": "guess"}, "torque_noise"),
    ({"torque_noise": [1.0]}, "torque_noise"),
    ({"torque_noise": [1.0, -1.0]}, "torque_noise"),
    ({"torque_noise": [1.0, np.nan]}, "torque_noise"),
    ({"margin": -1.0}, "margin"),
    ({"margin": 1e9}, "margin"),
    ({"margin": "big"}, "margin"),
    ({"physical": "yes"}, "physical"),
    ({"physicl": True}, "physicl"),
])
def test_bad_options_are_named(planar, kwargs, needle):
    plant, res = planar
    with pytest.raises((ValueError, TypeError), match=needle):
        A.identify(plant, res, **kwargs)


def test_exact_data_of_a_physical_plant_is_found_physical_as_it_is(planar):
    # the acceleration exact: least squares is the plant to round-off, and the physical fit keeps it
    plant, res = planar
    fit = A.identify(plant.perturbed(0.3, seed=1), _exact(plant, res))
    assert fit.unconstrained_physical and "estimate is physical" in fit.message
    np.testing.assert_allclose(fit.base_parameters, fit.unconstrained_base_parameters, rtol=1e-9, atol=1e-12)
    assert _relative_torque_error(plant, fit.robot) <= EXACT


def test_the_result_pickles(planar):
    import pickle

    plant, res = planar
    fit = A.identify(plant, res)
    again = pickle.loads(pickle.dumps(fit))
    np.testing.assert_array_equal(again.robot.parameters, fit.robot.parameters)
    np.testing.assert_array_equal(again.covariance, fit.covariance)
    assert again.message == fit.message


def test_the_prior_s_unphysical_links_are_named(corke_puma, planar):
    _, _, fit = corke_puma
    assert fit.unphysical_prior_links == ("joint1", "joint3")
    assert "joint1, joint3 are not physical" in fit.message
    plant, res = planar
    assert A.identify(plant, res).unphysical_prior_links == ()


def test_estimated_noise_of_an_exact_fit_falls_back_to_ordinary_least_squares():
    # u = Y theta exactly (the regressor's own torques): every residual is round-off or zero
    plant = tl.robots.load("planar2")
    rng = np.random.default_rng(2)
    q, qd, qdd = rng.normal(size=(3, 50, 2))
    u = np.array([plant.inverse_dynamics(*s) for s in zip(q, qd, qdd)])
    fit = A.identify(plant, {"t": np.arange(50.0), "q": q, "qd": qd, "qdd": qdd, "u": u}, torque_noise="estimate")
    assert np.all(np.isfinite(fit.torque_noise)) and np.all(np.isfinite(fit.base_parameters))
    assert _relative_torque_error(plant, fit.robot) <= EXACT


@pytest.mark.parametrize("name", tl.robots.names())
def test_every_built_in_robot_is_identified_from_exact_random_states(name):
    # u from the plant's own inverse dynamics at random states: a physical robot with these base parameters
    # exists for each (for Corke's Puma too: its unphysical links 1 and 3 change no base parameter beyond reach)
    plant = tl.robots.load(name)
    rng = np.random.default_rng(2)
    q, qd, qdd = rng.uniform(-1.5, 1.5, size=(3, 400, plant.n))
    u = np.array([plant.inverse_dynamics(*s) for s in zip(q, qd, qdd)])
    fit = A.identify(plant.perturbed(0.2, seed=1), {"t": np.arange(400.0), "q": q, "qd": qd, "qdd": qdd, "u": u})
    _assert_physical(fit.robot)
    assert fit.unconstrained_physical
    assert _relative_torque_error(plant, fit.robot) <= EXACT


def test_a_failed_pull_toward_the_prior_keeps_the_best_fit(planar, monkeypatch):
    from torquelab.analysis import _identify_physical

    solve = _identify_physical._solve

    def failing_pull(problem, what, status=False):
        if what == "the prior's pull":
            raise RuntimeError("stopped")
        return solve(problem, what, status)

    monkeypatch.setattr(_identify_physical, "_solve", failing_pull)
    plant, res = planar
    fit = A.identify(plant.perturbed(0.3, seed=1), res)
    assert "did not converge" in fit.solver_status
    _assert_physical(fit.robot)
    assert _relative_torque_error(plant, fit.robot) <= EXACT
