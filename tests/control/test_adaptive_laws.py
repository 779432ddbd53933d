"""Robust, adaptive and passivity-based laws on a wrong model (issue 10)."""

import numpy as np
import pytest

import torquelab as tl
from torquelab import analysis as A
from torquelab import control as C


def _switch(w, rho, epsilon):
    """The robust term of the lecture, written here from the module docstring (an oracle independent of the step)."""
    norm = float(np.sqrt(w @ w))
    if norm > epsilon:
        return (-rho / norm) * w
    if epsilon > 0:
        return (-rho / epsilon) * w
    return np.zeros_like(w)

T = 1e-3  # control period [s] of the sampled runs
# zero-order hold: the held torque differs from the continuous law by O(T |du/dt|), so V may rise by
# O(T^2) per period; 1e-4 V(0) per step is ~100 times what the 1 ms runs below show
V_RISE = 1e-4


@pytest.fixture(scope="module")
def setup():
    plant = tl.robots.load("planar2")
    model = plant.perturbed(0.3, seed=1)
    ref = tl.trajectory.sinusoid([0.5, 0.4], [0.5, 0.7], offset=[0.2, 0.3])
    return plant, model, ref


def _run(plant, law, ref, t_final, period=T):
    r0 = ref(0.0)
    return tl.simulate(plant, law, ref, t_final=t_final, q0=r0.q, qd0=r0.qd, control_period=period)


def test_slotine_li_converges_on_a_wrong_model_where_computed_torque_does_not(setup):
    plant, model, ref = setup
    law = C.SlotineLi(model, lam=5, kd=20, gamma=1.0)
    res = _run(plant, law, ref, 10.0)
    ct = _run(plant, C.ComputedTorque(model, 100, 20), ref, 10.0)
    assert res.success and ct.success
    late = slice(-1000, None)  # the last second
    e_sl, e_ct = np.abs(res.error[late]).max(), np.abs(ct.error[late]).max()
    assert e_sl < 1e-3 and e_ct > 30 * e_sl, (e_sl, e_ct)
    V = A.slotine_li_lyapunov(res, law, plant)
    assert V.is_nonincreasing(V_RISE * V.V[0])
    assert V.V[-1] < V.V[0]
    # the estimate is in the Result, by name, beside the truth
    assert res.theta_hat.shape == (len(res.t), 13 * plant.n)
    assert res.theta_hat_names == plant.parameter_names
    np.testing.assert_array_equal(res.theta_hat[0], model.parameters)


def test_slotine_li_lyapunov_never_rises_in_continuous_time(setup):
    plant, model, ref = setup
    law = C.SlotineLi(model, lam=5, kd=20, gamma=1.0)
    r0 = ref(0.0)
    res = tl.simulate(plant, law, ref, t_final=1.0, q0=r0.q + 0.1, qd0=r0.qd, control_period=None,
                      rtol=1e-9, atol=1e-11)
    V = A.slotine_li_lyapunov(res, law, plant)
    assert res.success and V.is_nonincreasing(1e-9 * V.V[0])  # Vdot = -edot'K edot - e'LKLe <= 0 exactly


def test_estimates_converge_under_persistent_excitation():
    plant = tl.robots.load("planar2")
    model = plant.perturbed(0.3, seed=1)
    P = plant.base_parameters().P
    ref = tl.trajectory.fourier([0.2, 0.3], 1.0, qd_max=2.0, qdd_max=6.0, seed=3, base_frequency=0.25)
    res = _run(plant, C.SlotineLi(model, lam=5, kd=20, gamma=0.05), ref, 24.0, period=2e-3)
    err = np.linalg.norm((res.theta_hat - plant.parameters) @ P.T, axis=1)
    # the base-parameter error falls by half over six periods of the exciting reference
    assert res.success and err[-1] < 0.6 * err[0] and err[-1] < err[len(err) // 2]


def test_robust_inverse_dynamics_stays_in_its_ultimate_bound_and_the_layer_stops_chattering(setup):
    plant, model, ref = setup
    k = plant.kernel()
    runs = {}
    for eps in (0.0, 0.02):
        law = C.RobustInverseDynamics(model, kp=25, kd=10, rho=8.0, epsilon=eps)
        res = _run(plant, law, ref, 4.0)
        x = np.hstack([res.error, res.error_dot])
        # the theory's premise, |eta| <= rho along the run (eta: plant acceleration minus the commanded one)
        eta = [k.forward(res.q[i], res.qd[i], res.u[i])
               - (res.qdd_des[i] - law.kp @ x[i, :2] - law.kd @ x[i, 2:] + _switch(law.P[2:] @ x[i], law.rho, eps))
               for i in range(len(res.t))]
        runs[eps] = res, law, x, np.linalg.norm(eta, axis=1)
    res, law, x, eta = runs[0.02]
    assert eta.max() <= law.rho
    assert np.linalg.norm(x[2000:], axis=1).max() <= law.ultimate_bound()  # after 2 s
    # V = x'Px ends below the level set the bound comes from: lambda_max(P) rho epsilon / (2 lambda_min(Q))
    V = A.robust_inverse_dynamics_lyapunov(res, law)
    assert V.V[2000:].max() <= np.linalg.eigvalsh(law.P)[-1] * law.rho * law.epsilon / 2
    # chattering: total variation of u per second, pure switching against the boundary layer
    tv = {eps: np.abs(np.diff(r.u, axis=0)).sum() / r.t[-1] for eps, (r, *_) in runs.items()}
    assert tv[0.0] > 20 * tv[0.02], tv
    ct = _run(plant, C.ComputedTorque(model, 25, 10), ref, 4.0)
    assert np.linalg.norm(x[2000:], axis=1).max() < np.abs(np.hstack([ct.error, ct.error_dot])[2000:]).max()


def test_passivity_robust_and_adaptive_inverse_dynamics_track_the_wrong_model(setup):
    plant, model, ref = setup
    rho = float(np.linalg.norm(model.parameters - plant.parameters))
    pbr_law = C.PassivityBasedRobust(model, lam=5, kd=20, rho=rho, epsilon=1.0)
    pbr = _run(plant, pbr_law, ref, 6.0)
    aid = _run(plant, C.AdaptiveInverseDynamics(model, kp=100, kd=20, gamma=1.0), ref, 6.0)
    ct = _run(plant, C.ComputedTorque(model, 100, 20), ref, 6.0)
    late = slice(-1000, None)
    e_ct = np.abs(ct.error[late]).max()
    assert pbr.success and aid.success
    assert np.abs(pbr.error[late]).max() < e_ct / 5 and np.abs(aid.error[late]).max() < e_ct / 3
    # started on the reference, V = 1/2 r'Mr + e'LKe stays near the boundary layer's level
    V = A.passivity_robust_lyapunov(pbr, pbr_law, plant)
    assert V.V[0] == 0.0 and V.V.max() < 1e-3


@pytest.mark.parametrize("make", [
    lambda m: C.SlotineLi(m, lam=5, kd=20, gamma=1.0),
    lambda m: C.AdaptiveInverseDynamics(m, kp=100, kd=20, gamma=[1.0] * 26, tau=0.01),
    lambda m: C.RobustInverseDynamics(m, kp=np.diag([25.0, 30.0]), kd=10, rho=1.0, epsilon=0.1),
    lambda m: C.PassivityBasedRobust(m, lam=[5.0, 6.0], kd=20, rho=1.0, epsilon=0.5),
])
def test_laws_conform_rebuild_from_spec_and_save_their_state_names(make, setup, tmp_path):
    plant, model, ref = setup
    law = make(model)
    C.check_controller(law, plant)
    again = C.Controller.from_spec(law.spec())
    assert type(again) is type(law)
    res = _run(plant, law, ref, 0.05)
    assert res.rerun().q.tobytes() == res.q.tobytes()
    path = tmp_path / "run.npz"
    res.save(path)
    back = tl.Result.load(path)
    assert back.state_names == res.state_names
    if law.n_states:
        assert list(back.to_pandas().columns[-law.n_states:]) == list(law.state_names)
        np.testing.assert_array_equal(back.theta_hat, res.theta_hat)
    else:
        with pytest.raises(ValueError, match="theta_hat"):
            res.theta_hat


def test_adaptation_that_blows_up_stops_the_run_naming_the_parameter(setup):
    plant, model, ref = setup
    # Gamma^-1 = 1e308: the first update overflows (an error of 0.5 rad gives |Y'r| > 2)
    r0 = ref(0.0)
    res = tl.simulate(plant, C.SlotineLi(model, lam=5, kd=20, gamma=1e-308), ref, t_final=0.1, q0=r0.q + 0.5,
                      qd0=r0.qd, control_period=T)
    assert not res.success
    assert "theta_hat[" in res.message, res.message


@pytest.mark.parametrize("kwargs, needle", [
    ({"gamma": -1.0}, "gamma"),
    ({"gamma": np.zeros(26)}, "gamma"),
    ({"gamma": np.eye(26) + np.triu(np.ones((26, 26)), 1)}, "gamma: expected a symmetric"),
    ({"gamma": np.diag(np.r_[np.ones(25), -1.0])}, "gamma: expected a positive definite"),
    ({"gamma": np.ones(3)}, "gamma"),
    ({"gamma": "fast"}, "gamma"),
    ({"kd": [[1.0, 2.0], [2.0, 1.0]]}, "kd: expected a positive definite"),
    ({"kd": np.nan}, "kd"),
    ({"lam": 0.0}, "lam"),
])
def test_slotine_li_refuses_bad_gains(kwargs, needle, setup):
    args = {"lam": 5.0, "kd": 20.0, "gamma": 1.0}
    args.update(kwargs)
    with pytest.raises(ValueError, match=needle):
        C.SlotineLi(setup[1], **args)


@pytest.mark.parametrize("cls, kwargs, needle", [
    (C.RobustInverseDynamics, {"kp": 1, "kd": 1, "rho": -1.0}, "rho"),
    (C.RobustInverseDynamics, {"kp": 1, "kd": 1, "rho": 1.0, "epsilon": np.inf}, "epsilon"),
    (C.RobustInverseDynamics, {"kp": 1, "kd": 1, "rho": 1.0, "Q": np.eye(3)}, "Q"),
    (C.PassivityBasedRobust, {"lam": 1, "kd": 1, "rho": -0.1}, "rho"),
    (C.PassivityBasedRobust, {"lam": 1, "kd": 1, "rho": "big"}, "rho"),
    (C.AdaptiveInverseDynamics, {"kp": 1, "kd": 1, "gamma": 1, "tau": 0.0}, "tau"),
    (C.AdaptiveInverseDynamics, {"kp": -1, "kd": 1, "gamma": 1}, "kp"),
])
def test_robust_laws_refuse_bad_design_parameters(cls, kwargs, needle, setup):
    with pytest.raises(ValueError, match=needle):
        cls(setup[1], **kwargs)
    with pytest.raises(ValueError, match="model"):
        cls("planar2", **{k: v for k, v in kwargs.items() if k not in ("rho", "epsilon", "tau", "Q")} | (
            {"rho": 1.0} if "rho" in kwargs else {}))
