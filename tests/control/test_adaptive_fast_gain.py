"""Adaptive inverse dynamics at a fast adaptation gain (issue 21.3).

The issue's case: the two-link arm on a 30 % wrong model, Gamma = 0.05 (Gamma^-1 = 20, 20 times the
gain of test_adaptive_laws), a 2 ms (or the default 5 ms) acceleration filter, started on the
reference. Before the fix the filter differentiated the measured velocity from w(0) = 0: a fake
acceleration qd(0) / tau at the start and the filter's lag on the reference's own acceleration drove
the estimate; V rose by 20 % (5 ms) and the estimate left the set where M_hat is positive definite
(lambda_min(M_hat) from 0.089 to 0.001), and the run stopped at t = 2.2 s (sampled, 1 kHz, and
continuous). The law now filters only the error's acceleration (qdd_f = qdd_des + filtered d/dt edot,
the filter starting at edot(0)).
"""

import numpy as np
import pytest

import torquelab as tl
from torquelab import analysis as A
from torquelab import control as C

T = 1e-3  # control period of the sampled runs [s]
GAMMA = 0.05  # the fast adaptation
# round-off of the step's arithmetic against the regressor-based oracle (a few hundred flops on
# numbers of order 1..100)
STEP_RTOL = 1e-9
# the start-up: the filter cannot know the error's acceleration jump at t = 0+ (the model error's
# M^-1 Y theta_tilde); V may rise by what adaptive_filter_lag integrates, twice (the trapezoid rule on
# an output interval comparable to tau)
LAG_MARGIN = 2.0


@pytest.fixture(scope="module")
def setup():
    plant = tl.robots.load("planar2")
    model = plant.perturbed(0.3, seed=1)
    ref = tl.trajectory.sinusoid([0.5, 0.4], [0.5, 0.7], offset=[0.2, 0.3])
    return plant, model, ref


def _run(plant, law, ref, t_final, period):
    r0 = ref(0.0)
    return tl.simulate(plant, law, ref, t_final=t_final, q0=r0.q, qd0=r0.qd, control_period=period)


def _min_eig_M_hat(law, res, every=10):
    return min(np.linalg.eigvalsh(law.estimated_mass_matrix(res.q[k], res.theta_hat[k]))[0]
               for k in range(0, len(res.t), every))


def _check_tracking(res, law, V, plant, model, ref):
    # x'Px <= V: the Lyapunov bound on the error (an oracle from V, not from the run's error)
    x = np.hstack([res.error, res.error_dot])
    lam_P = np.linalg.eigvalsh(law.P)[0]
    assert np.all(np.einsum("ki,ij,kj->k", x, law.P, x) <= V.V * (1 + 1e-12))
    assert np.linalg.norm(x, axis=1).max() <= np.sqrt(V.V[0] * (1 + 1e-3) / lam_P)
    # and better than computed torque on the same wrong model
    ct = _run(plant, C.ComputedTorque(model, 100, 20), ref, res.t[-1], T)
    late = slice(-1000, None)
    assert np.abs(res.error[late]).max() < np.abs(ct.error[late]).max() / 3


@pytest.mark.parametrize("tau", [0.002, 0.005])
def test_fast_adaptation_holds_sampled(setup, tau):
    plant, model, ref = setup
    law = C.AdaptiveInverseDynamics(model, kp=100, kd=20, gamma=GAMMA, tau=tau)
    res = _run(plant, law, ref, 3.0, T)
    assert res.success, res.message
    V = A.adaptive_inverse_dynamics_lyapunov(res, law, plant)
    assert V.is_nonincreasing(), (V.max_excess() / V.V[0], V.allowance_note)
    assert V.V.max() <= V.V[0] * (1 + 2e-3)  # the hold and the explicit step's rises, all told
    assert _min_eig_M_hat(law, res) > 0.5 * np.linalg.eigvalsh(law.estimated_mass_matrix(res.q[0],
                                                                                         res.theta_hat[0]))[0]
    _check_tracking(res, law, V, plant, model, ref)


@pytest.mark.parametrize("tau", [0.002, 0.005])
def test_fast_adaptation_holds_continuous(setup, tau):
    plant, model, ref = setup
    law = C.AdaptiveInverseDynamics(model, kp=100, kd=20, gamma=GAMMA, tau=tau)
    r0 = ref(0.0)
    res = tl.simulate(plant, law, ref, t_final=2.0, q0=r0.q, qd0=r0.qd, control_period=None)
    assert res.success, res.message
    V = A.adaptive_inverse_dynamics_lyapunov(res, law, plant)
    lag = A.adaptive_filter_lag(res, law, plant)
    # the only rise is the filter's, as its term of Vdot (through the plant's forward dynamics) predicts
    rise = np.maximum(np.diff(V.V) - V.allowance, 0.0)
    predicted = np.maximum(0.5 * np.diff(res.t) * (lag[:-1] + lag[1:]), 0.0)
    assert np.all(rise <= LAG_MARGIN * predicted + 1e-15 * V.V[0])
    assert V.V.max() <= V.V[0] * (1 + 3e-4)
    # after the start-up (20 tau), V never rises beyond the solver's error
    late = res.t[:-1] >= 20 * tau
    assert np.all(rise[late] == 0.0)
    assert _min_eig_M_hat(law, res, every=1) > 0.0


def test_the_filter_starts_at_the_reference_and_the_step_matches_the_regressor_form(setup):
    plant, model, ref = setup
    law = C.AdaptiveInverseDynamics(model, kp=100, kd=20, gamma=GAMMA, tau=0.002)
    n, m = 2, 26
    r = ref(0.3)
    # on the reference at t = 0 with w = 0: qdd_f = qdd_des, no spike (the old filter's was qd(0) / tau)
    _, zdot = law.controller(0.3, r.q, r.qd, r, law.initial_state())
    np.testing.assert_array_equal(zdot, np.zeros(14 * n))  # x = 0: no update, and d/dt w = edot - w = 0
    rng = np.random.default_rng(0)
    k = model.kernel()
    for _ in range(5):
        q, qd = r.q + 0.05 * rng.standard_normal(n), r.qd + 0.2 * rng.standard_normal(n)
        z = law.initial_state()
        z[:m] *= 1 + 0.1 * rng.standard_normal(m)
        z[m:] = 0.3 * rng.standard_normal(n)
        u, zdot = law.controller(0.3, q, qd, r, z)
        e, ed = q - r.q, qd - r.qd
        a = r.qdd - law.kp @ e - law.kd @ ed
        qdd_f = r.qdd + (ed - z[m:]) / law.tau
        s = np.linalg.solve(law.estimated_mass_matrix(q, z[:m]), law.P[n:] @ np.r_[e, ed])
        expect = -law.gamma_inverse @ (k.regressor(q, qd, qdd_f).T @ s)
        np.testing.assert_allclose(u, k.regressor(q, qd, a) @ z[:m], rtol=STEP_RTOL)
        np.testing.assert_allclose(zdot[:m], expect, rtol=STEP_RTOL, atol=STEP_RTOL * np.abs(expect).max())
        np.testing.assert_allclose(zdot[m:], (ed - z[m:]) / law.tau, rtol=STEP_RTOL)


def _pseudo_inertia(t):
    """Wensing, Kim & Slotine's J of one link's 10 parameters, written here from the paper."""
    m, mc, I = t[0], t[1:4], t[4:10]
    Io = np.array([[I[0], I[1], I[3]], [I[1], I[2], I[4]], [I[3], I[4], I[5]]])
    J = np.zeros((4, 4))
    J[:3, :3] = 0.5 * np.trace(Io) * np.eye(3) - Io
    J[:3, 3] = J[3, :3] = mc
    J[3, 3] = m
    return J


def test_physical_metric_is_the_frobenius_norm_of_the_pseudo_inertia():
    W = C.physical_metric(2)
    rng = np.random.default_rng(1)
    for _ in range(5):
        th = rng.standard_normal(26)
        norm2 = sum(np.sum(_pseudo_inertia(th[10 * i:10 * i + 10]) ** 2) for i in range(2)) + th[20:] @ th[20:]
        np.testing.assert_allclose(th @ W @ th, norm2, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.eigvalsh(W)[[0, -1]], [0.25, 2.0], rtol=1e-12)


def test_projected_variant_keeps_the_estimate_physical_and_v_exact(setup):
    plant, model, ref = setup
    law = C.AdaptiveInverseDynamics(model, kp=100, kd=20, gamma=GAMMA * C.physical_metric(2), tau=0.002,
                                    projection=True, control_period=T)
    res = _run(plant, law, ref, 3.0, T)
    assert res.success and res.path == "fast", (res.message, res.path)  # the compiled loop runs the variant
    V = A.adaptive_inverse_dynamics_lyapunov(res, law, plant)
    assert V.is_nonincreasing(), (V.max_excess() / V.V[0], V.allowance_note)
    th = res.theta_hat
    # eigenvalue clipping leaves round-off: eigh's, relative to the link's largest entry
    worst = min(np.linalg.eigvalsh(_pseudo_inertia(th[k, 10 * i:10 * i + 10]))[0]
                / np.abs(th[k, 10 * i:10 * i + 10]).max() for k in range(len(res.t)) for i in range(2))
    assert worst > -1e-12 and th[:, 20:].min() >= 0.0
    assert _min_eig_M_hat(law, res) > 0.0
    _check_tracking(res, law, V, plant, model, ref)


def test_projected_filter_is_the_exact_discretisation_and_stable_below_half_a_period(setup):
    plant, model, ref = setup
    n, m = 2, 26
    tau = 2e-4  # T / 5: the plain law's Euler step of the filter has the pole 1 - T / tau = -4
    law = C.AdaptiveInverseDynamics(model, kp=100, kd=20, gamma=GAMMA, tau=tau, projection=True,
                                    control_period=T)
    r = ref(0.0)
    # x = 0 but edot != 0 is impossible; take edot = c with e = 0 on the rows the update ignores: feed
    # the step a constant edot and compare w with the continuous filter's closed form at the samples,
    # w(kT) = c (1 - exp(-k T / tau)) (a zero-order-held input is exact for a first-order filter)
    c = np.array([0.3, -0.2])
    z = law.initial_state()
    for k in range(1, 6):
        _, z_next = law.controller(0.0, r.q, r.qd + c, r, z)
        z = z_next
        np.testing.assert_allclose(z[m:], c * -np.expm1(-k * T / tau), rtol=1e-12)
    assert law.filter_time_constant() == pytest.approx(T / -np.expm1(-T / tau), rel=1e-15)
    res = _run(plant, law, ref, 1.0, T)
    assert res.success, res.message
    plain = _run(plant, C.AdaptiveInverseDynamics(model, kp=100, kd=20, gamma=GAMMA, tau=tau), ref, 1.0, T)
    assert not plain.success  # the reason for the variant: |1 - T/tau| > 1


def test_projected_variant_refuses_what_it_cannot_do(setup):
    plant, model, ref = setup
    with pytest.raises(ValueError, match="control_period"):
        C.AdaptiveInverseDynamics(model, kp=1, kd=1, gamma=1, projection=True)
    with pytest.raises(ValueError, match="control_period"):
        C.AdaptiveInverseDynamics(model, kp=1, kd=1, gamma=1, control_period=T)
    with pytest.raises(ValueError, match="projection"):
        C.AdaptiveInverseDynamics(model, kp=1, kd=1, gamma=1, projection=1)
    law = C.AdaptiveInverseDynamics(model, kp=1, kd=1, gamma=1, projection=True, control_period=T)
    with pytest.raises(ValueError, match="control_period"):
        _run(plant, law, ref, 0.01, 2 * T)
    with pytest.raises(ValueError, match="discrete"):
        _run(plant, law, ref, 0.01, None)
    again = C.Controller.from_spec(law.spec())
    assert again.projection and again.control_period == T
    res = _run(plant, law, ref, 0.05, T)
    assert res.rerun().q.tobytes() == res.q.tobytes()
