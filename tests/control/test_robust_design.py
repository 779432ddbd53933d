"""Robust gains from an uncertainty set (issue 21.2): the set, the bound on eta, and the promised error bound.

Oracles: the set's extremes against brute force over its vertices and random
points; the model's acceleration error eta computed on the other path
(``plant.forward_dynamics`` under ``model.inverse_dynamics``, no regressor);
closed-loop runs on plants drawn from the set against the bound the design
promises.
"""

import numpy as np
import pytest

import torquelab as tl
from torquelab import control as C
from torquelab.robot import UncertaintySet

T_FINAL = 3.0  # s
KP, KD = 100.0, 20.0
BOUND = 0.02  # rad: the |x| the tests ask for
PERIOD = 1e-4  # s: fine enough that the switching ripple rho T (~0.009 rad/s here) stays below BOUND
ROUND_OFF = 1e-9  # relative: two evaluations of the same norm


@pytest.fixture(scope="module")
def arm():
    return tl.robots.load("planar2")


@pytest.fixture(scope="module")
def ref():
    return tl.trajectory.sinusoid([0.5, 0.4], [1.0, 1.3], offset=[0.3, 0.5])


@pytest.fixture(scope="module")
def uset(arm):
    return UncertaintySet.relative(arm, 0.05, per="link")


@pytest.fixture(scope="module")
def design(arm, uset, ref):
    return C.design_robust_inverse_dynamics(arm, uset, ref, kp=KP, kd=KD, error_bound=BOUND, t_final=T_FINAL,
                                            samples=150)


# -- the set -------------------------------------------------------------------------------------

def test_payload_generator_spans_the_payload_range(arm):
    S = UncertaintySet.exact(arm).with_payload((0.5, 2.0), com=(0.1, 0.0, 0.0))
    lo = arm.with_payload(0.5, com=(0.1, 0.0, 0.0)).parameters
    hi = arm.with_payload(2.0, com=(0.1, 0.0, 0.0)).parameters
    np.testing.assert_allclose(S.vertices(), np.array([lo, hi]), rtol=1e-12, atol=1e-14)


def test_per_link_set_holds_only_physical_plants(arm):
    S = UncertaintySet.relative(arm, 0.3, per="link", which="all")
    for theta in S.vertices():
        arm.with_parameters(theta)  # raises if not a mass distribution
    assert S.k == 2 + np.count_nonzero(arm.parameters[20:])  # two link scales, then each nonzero friction entry


@pytest.mark.parametrize("per", ["parameter", "link"])
def test_max_distance_is_the_brute_force_maximum(arm, per):
    S = UncertaintySet.relative(arm, 0.2, per=per, which="all").with_payload((0.0, 1.0))
    theta0 = arm.perturbed(0.1, seed=3).parameters
    if S.k <= 12:
        brute = np.max(np.linalg.norm(S.vertices() - theta0, axis=1))
        assert S.max_distance(theta0) == pytest.approx(brute, rel=ROUND_OFF)
    inside = np.max(np.linalg.norm(S.sample(2000, seed=0) - theta0, axis=1))
    assert inside <= S.max_distance(theta0) * (1 + ROUND_OFF)


def test_sum_of_sets_adds_their_errors(arm):
    A = UncertaintySet.relative(arm, 0.1, per="link")
    B = UncertaintySet.exact(arm).with_payload((1.0, 1.0))
    both = A + B
    np.testing.assert_allclose(both.center, arm.with_payload(1.0).parameters, rtol=1e-12, atol=1e-14)
    assert both.k == A.k


@pytest.mark.parametrize("call, match", [
    (lambda a: UncertaintySet.relative(a, 1.0), "fraction"),
    (lambda a: UncertaintySet.relative(a, "0.2"), "fraction"),
    (lambda a: UncertaintySet.relative(a, 0.2, per="joint"), "per"),
    (lambda a: UncertaintySet.box(a, np.ones(26), np.zeros(26)), "lower <= upper"),
    (lambda a: UncertaintySet.box(a, np.zeros(3), np.ones(3)), "lower"),
    (lambda a: UncertaintySet.exact(a).with_payload((2.0, 1.0)), "mass"),
    (lambda a: UncertaintySet.exact(a).with_payload(np.nan), "mass"),
])
def test_bad_sets_are_named(arm, call, match):
    with pytest.raises(ValueError, match=match):
        call(arm)


# -- robust inverse dynamics ----------------------------------------------------------------------

def test_rho_bounds_eta_on_the_tube_for_plants_in_the_set(arm, uset, ref, design):
    """eta = qdd_plant - a, with the plant's forward dynamics under the model's inverse dynamics."""
    rng = np.random.default_rng(1)
    K = np.hstack([design.law.kp, design.law.kd])
    plants = [arm.with_parameters(v) for v in uset.vertices()] + [uset.plant(seed=s) for s in range(4)]
    worst = 0.0
    for t in rng.uniform(0.0, T_FINAL, 60):  # times the design did not sample
        s = ref(float(t))
        x = rng.standard_normal(4)
        x *= design.tube * rng.uniform() / np.linalg.norm(x)
        q, qd = s.q + x[:2], s.qd + x[2:]
        delta = rng.standard_normal(2)
        delta *= design.rho / np.linalg.norm(delta)
        a = s.qdd - K @ x + delta
        u = arm.inverse_dynamics(q, qd, a)
        for plant in plants:
            worst = max(worst, np.linalg.norm(plant.forward_dynamics(q, qd, u) - a))
    assert 0.1 * design.rho < worst <= design.rho / 1.1  # the margin's share is not needed at these states


def test_epsilon_gives_the_ultimate_bound_asked_for(design):
    assert design.law.ultimate_bound() == pytest.approx(BOUND, rel=ROUND_OFF)
    assert design.exact_over_set and 0 < design.alpha < 1


def test_designed_law_keeps_the_error_inside_the_bound_on_plants_from_the_set(arm, uset, ref, design):
    r0 = ref(0.0)
    plants = [arm.with_parameters(uset.vertices()[i]) for i in (0, 3)] + [uset.plant(seed=s) for s in range(2)]
    for plant in plants:
        res = tl.simulate(plant, design.law, ref, t_final=T_FINAL, q0=r0.q, qd0=r0.qd, control_period=PERIOD)
        assert res.success, res.message
        qd_ref = np.array([ref(float(t)).qd for t in res.t])
        x = np.hstack([res.error, res.qd - qd_ref])
        assert np.linalg.norm(x, axis=1).max() <= design.error_bound


def test_too_wrong_inertia_is_refused_with_alpha(arm, ref):
    # the model without the payload, the plant with up to 2 kg at the tool: |M^-1 M_hat - I| exceeds 1
    S = UncertaintySet.exact(arm).with_payload((0.0, 2.0))
    with pytest.raises(ValueError, match="too wrong for robust inverse dynamics"):
        C.design_robust_inverse_dynamics(arm, S, ref, kp=KP, kd=KD, error_bound=BOUND, t_final=1.0, samples=10)


def test_non_positive_definite_plants_are_refused(arm, ref):
    with pytest.raises(ValueError, match="not positive definite"):
        C.design_robust_inverse_dynamics(arm, UncertaintySet.relative(arm, 0.5), ref, kp=KP, kd=KD,
                                         error_bound=BOUND, t_final=1.0, samples=10)


@pytest.mark.parametrize("kwargs, match", [
    ({"error_bound": 0.0}, "error_bound"),
    ({"error_bound": "small"}, "error_bound"),
    ({"t_final": np.inf}, "t_final"),
    ({"samples": 1}, "samples"),
    ({"margin": 0.5}, "margin"),
    ({"initial_error": -1.0}, "initial_error"),
    ({"kp": -1.0}, "kp"),
])
def test_bad_design_arguments_are_named(arm, uset, ref, kwargs, match):
    args = dict(kp=KP, kd=KD, error_bound=BOUND, t_final=1.0, samples=5)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        C.design_robust_inverse_dynamics(arm, uset, ref, **args)


def test_foreign_set_and_reference_are_named(arm, uset, ref):
    other = UncertaintySet.exact(tl.robots.load("puma560"))
    with pytest.raises(ValueError, match="uncertainty"):
        C.design_robust_inverse_dynamics(arm, other, ref, kp=KP, kd=KD, error_bound=BOUND, t_final=1.0)
    with pytest.raises(TypeError, match="uncertainty"):
        C.design_robust_inverse_dynamics(arm, "20 %", ref, kp=KP, kd=KD, error_bound=BOUND, t_final=1.0)
    with pytest.raises(TypeError, match="reference"):
        C.design_robust_inverse_dynamics(arm, uset, 3.0, kp=KP, kd=KD, error_bound=BOUND, t_final=1.0)
    circle = tl.trajectory.circle([0.5, 0.0, 0.5], 0.1, [0.0, 0.0, 1.0], 2.0)
    with pytest.raises(TypeError, match="'task' reference"):
        C.design_robust_inverse_dynamics(arm, uset, circle, kp=KP, kd=KD, error_bound=BOUND, t_final=1.0)


def test_torque_bound_covers_the_runs_torque(arm, uset, ref, design):
    r0 = ref(0.0)
    res = tl.simulate(uset.plant(seed=5), design.law, ref, t_final=1.0, q0=r0.q, qd0=r0.qd, control_period=PERIOD)
    assert np.all(np.abs(res.u).max(axis=0) <= design.torque_bound)


# -- passivity-based robust -----------------------------------------------------------------------

def test_passivity_design_rho_is_the_set_distance_and_holds_the_bound(arm, uset, ref):
    d = C.design_passivity_robust(arm, uset, ref, lam=10.0, kd=20.0, error_bound=BOUND, t_final=T_FINAL,
                                  samples=100)
    brute = np.max(np.linalg.norm(uset.vertices() - arm.parameters, axis=1))
    assert d.rho == pytest.approx(brute, rel=ROUND_OFF)
    r0 = ref(0.0)
    for plant in (arm.with_parameters(uset.vertices()[1]), uset.plant(seed=7)):
        assert np.linalg.norm(plant.parameters - arm.parameters) <= d.rho * (1 + ROUND_OFF)
        res = tl.simulate(plant, d.law, ref, t_final=T_FINAL, q0=r0.q, qd0=r0.qd, control_period=PERIOD)
        assert res.success, res.message
        assert np.linalg.norm(res.error, axis=1).max() <= d.error_bound


def test_passivity_design_refuses_asymmetric_lambda_k(arm, uset, ref):
    lam = np.array([[10.0, 2.0], [2.0, 10.0]])
    with pytest.raises(ValueError, match="Lambda K symmetric"):
        C.design_passivity_robust(arm, uset, ref, lam=lam, kd=[20.0, 5.0], error_bound=BOUND, t_final=1.0)


def test_design_text_says_what_was_chosen(design):
    text = design.text()
    assert f"rho = {design.rho:.4g}" in text and "alpha" in text and "vertices" in text
