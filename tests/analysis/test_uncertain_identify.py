"""Identification on the base regressor, and the exciting Fourier trajectory (issue 10)."""

import numpy as np
import pytest

import torquelab as tl
from torquelab import analysis as A
from torquelab import control as C

NOISE_FREE = 1e-5  # relative: the midpoint rule's O(T^2) error at T = 1 ms, with cond(W) ~ 10
NOISY = 0.03  # relative error with the noise below (measured: 2.1 %), Savitzky-Golay window 51


@pytest.fixture(scope="module")
def run():
    plant = tl.robots.load("planar2")
    model = plant.perturbed(0.3, seed=1)
    ref = tl.trajectory.fourier([0.2, 0.3], 1.0, qd_max=2.0, qdd_max=5.0, seed=3, base_frequency=0.2)
    r0 = ref(0.0)
    res = tl.simulate(plant, C.ComputedTorque(model, 100, 20), ref, t_final=5, q0=r0.q, qd0=r0.qd,
                      control_period=1e-3)
    return plant, model, res


def test_noise_free_identification_recovers_the_base_parameters(run):
    plant, model, res = run
    fit = A.identify(model, res)
    truth = plant.base_parameters().values(plant.parameters)
    assert np.abs(fit.base_parameters - truth).max() <= NOISE_FREE * np.abs(truth).max()
    assert fit.condition_number < 100 and fit.relative_residual < 1e-6
    assert fit.base_names == plant.base_parameters().names
    assert "cond(W)" in fit.message


def test_noisy_identification_is_within_the_stated_error(run):
    plant, model, res = run
    rng = np.random.default_rng(0)
    noisy = {"t": res.t, "q": res.q + 1e-4 * rng.normal(size=res.q.shape),
             "qd": res.qd + 1e-3 * rng.normal(size=res.q.shape), "u": res.u + 0.05 * rng.normal(size=res.q.shape)}
    fit = A.identify(model, noisy, smoothing=51)
    truth = plant.base_parameters().values(plant.parameters)
    assert np.abs(fit.base_parameters - truth).max() <= NOISY * np.abs(truth).max()
    # the residual is the torque noise (0.05 N m) to within a factor 2
    assert np.all((0.025 < fit.residual_rms) & (fit.residual_rms < 0.1))


def test_an_unphysical_estimate_is_reported_not_returned():
    # least squares knows nothing of physics: on a short puma run the fitted base parameters
    # need an impossible link 4 inertia near the model's values, and identify(physical=False) says so
    plant = tl.robots.load("puma560")
    model = plant.perturbed(0.2, seed=2)
    ref = tl.trajectory.fourier(np.zeros(6), 0.6, qd_max=1.5, qdd_max=4.0, seed=1, base_frequency=0.3, harmonics=4)
    r0 = ref(0.0)
    res = tl.simulate(plant, C.ComputedTorque(model, 100, 20), ref, t_final=2.0, q0=r0.q, qd0=r0.qd,
                      control_period=1e-3)
    fit = A.identify(model, res, physical=False)
    truth = plant.base_parameters().values(plant.parameters)
    assert np.abs(fit.base_parameters - truth).max() <= 1e-3 * np.abs(truth).max()
    assert fit.robot is None and "no physical robot" in fit.message and "joint4" in fit.message
    # the physically consistent fit (the default, issue 21) returns the nearest physical robot and says so
    phys = A.identify(model, res)
    assert phys.robot is not None and not phys.unconstrained_physical and "not physical" in phys.message


@pytest.mark.parametrize("data, needle", [
    ({"t": [0, 1, 2]}, "missing"),
    ({"t": np.arange(5.0), "q": np.zeros((5, 3)), "qd": np.zeros((5, 2)), "u": np.zeros((5, 2))}, r"data\['q'\]"),
    ({"t": np.arange(5.0)[::-1], "q": np.zeros((5, 2)), "qd": np.zeros((5, 2)), "u": np.zeros((5, 2))}, "increasing"),
    ({"t": np.arange(5.0), "q": [["a"] * 2] * 5, "qd": np.zeros((5, 2)), "u": np.zeros((5, 2))}, r"data\['q'\]"),
    ({"t": np.arange(5.0), "q": np.zeros((5, 2)), "qd": np.zeros((5, 2)), "u": np.zeros((5, 2))}, "equations"),
    ("result.npz", "log file ending in .csv"),  # a string is the path of a log (issue 21)
])
def test_identify_refuses_bad_data(data, needle):
    with pytest.raises(ValueError, match=needle):
        A.identify(tl.robots.load("planar2"), data)


def test_fourier_keeps_its_bounds_and_rebuilds_from_its_spec():
    traj = tl.trajectory.fourier([0.0, 1.0, -0.5], [0.5, 0.2, 1.0], harmonics=4, base_frequency=0.2,
                                 qd_max=[1.0, 5.0, 0.7], qdd_max=2.0, seed=5)
    t = np.linspace(0, 5, 20001)  # one period
    q, qd, qdd = (np.array(x) for x in zip(*(traj.evaluate(s) for s in t)))
    margin = 1 + 1e-9
    assert np.all(np.abs(q - traj.center).max(0) <= traj.amplitude * margin)
    assert np.all(np.abs(qd).max(0) <= traj.qd_max * margin)
    assert np.all(np.abs(qdd).max(0) <= 2.0 * margin)
    # the tightest bound is nearly reached on every joint
    ratio = np.max([np.abs(q - traj.center).max(0) / traj.amplitude, np.abs(qd).max(0) / traj.qd_max,
                    np.abs(qdd).max(0) / 2.0], axis=0)
    assert np.all(ratio > 0.97)
    # qd and qdd are the derivatives of q (central differences, h = 1e-5 s)
    h = 1e-5
    for s in (0.3, 2.7):
        np.testing.assert_allclose((traj(s + h).q - traj(s - h).q) / (2 * h), traj(s).qd, atol=1e-6)
        np.testing.assert_allclose((traj(s + h).qd - traj(s - h).qd) / (2 * h), traj(s).qdd, atol=1e-5)
    np.testing.assert_allclose(traj(12.3).q, traj(2.3).q, atol=1e-12)  # period 1 / f0 = 5 s
    again = tl.trajectory.Trajectory.from_spec(traj.spec())
    assert again(1.7).q.tolist() == traj(1.7).q.tolist()
    assert not np.array_equal(tl.trajectory.fourier([0.0], 0.5, seed=6)(1.0).q, tl.trajectory.fourier([0.0], 0.5,
                                                                                                       seed=5)(1.0).q)


@pytest.mark.parametrize("kwargs, needle", [
    ({"amplitude": 0.0}, "amplitude"),
    ({"amplitude": [0.1, 0.2]}, "amplitude"),
    ({"harmonics": 0}, "harmonics"),
    ({"harmonics": 2.5}, "harmonics"),
    ({"base_frequency": -1.0}, "base_frequency"),
    ({"base_frequency": 1e300}, "base_frequency"),
    ({"qd_max": 0.0}, "qd_max"),
    ({"qdd_max": np.nan}, "qdd_max"),
    ({"seed": -3}, "seed"),
    ({"amplitude": "wide"}, "amplitude"),
])
def test_fourier_refuses_bad_input(kwargs, needle):
    args = {"amplitude": 0.5}
    args.update(kwargs)
    with pytest.raises(ValueError, match=needle):
        tl.trajectory.fourier([0.0], **args)
