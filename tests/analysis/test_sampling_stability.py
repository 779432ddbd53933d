"""Stability of PD-type loops at a control period (issue 14): the closed form of the
discretised second-order loop, the gains at which tl.simulate starts to diverge, and
the panda case that names joint 7.

The test plant is one revolute joint whose body is a pure inertia m about its axis
(no gravity, no Coulomb friction, M constant, no Coriolis term): its loop is exactly
``m e'' + b e' = u`` with u held over each period, and for b = 0 the simulator's RK4
step integrates a constant torque exactly (qd linear, q quadratic in t).
"""

import numpy as np
import pytest

import torquelab as tl
from torquelab.analysis import sampling_stability
from torquelab.control import PD, PID, ComputedTorque, PDGravity
from torquelab.trajectory import Setpoint

# Bisected gains agree with the predicted limits to this relative tolerance. A run of
# N = 2000 periods can only see a growth per period |lambda| - 1 above about
# ln(10)/N ~ 1e-3 over the slow mode's transient; near the limits |lambda| - 1 is
# about 2 eps (kd) and eps/4 (kp, at kd T / m = 0.5) for a relative gain error eps,
# so the finite horizon blurs the limit by at most ~0.5 %; the bisection itself
# stops at 0.1 %. 1 % covers both with margin, and is far below the gaps it must
# tell apart (the damped kp limit sits 45 % above the undamped one).
BISECTION_RTOL = 0.01
PERIODS = 2000
CLOSED_FORM_RTOL = 1e-10  # expm of a 3x3 matrix against the polynomial closed form: round-off only


def inertia_joint(m, b=0.0):
    """One revolute joint, body a pure inertia m [kg m^2] about z, viscous damping b, no gravity."""
    link = tl.DHLink(mass=0.0, inertia=np.diag([0.0, 0.0, m]))
    return tl.robot.from_dh([link], gravity=(0, 0, 0), joint_viscous=[b], name=f"inertia-{m:g}")


def phi_closed_form(m, kp, kd, T):
    """The one-period map of m e'' = u, u_k = -kp e_k - kd e'_k, held over T (b = 0)."""
    return np.array([[1 - kp * T**2 / (2 * m), T - kd * T**2 / (2 * m)],
                     [-kp * T / m, 1 - kd * T / m]])


def test_the_plant_is_the_pure_inertia_it_claims():
    robot = inertia_joint(0.5, b=2.0)
    np.testing.assert_allclose(robot.mass_matrix([0.7]), [[0.5]], rtol=1e-14)
    np.testing.assert_allclose(robot.inverse_dynamics([0.7], [3.0], [0.0]), [6.0], rtol=1e-14)


@pytest.mark.parametrize("m, kp, kd, T", [
    (0.5, 10.0, 40.0, 0.02), (0.5, 10.0, 60.0, 0.02), (2.0, 300.0, 5.0, 0.01),
    (0.0067, 200.0, 20.0, 1e-3), (1.0, 4000.0, 30.0, 1e-3), (3.0, 1.0, 0.1, 0.5),
])
def test_spectral_radius_is_that_of_the_closed_form_map(m, kp, kd, T):
    rep = sampling_stability(PD(kp, kd), T, plant=inertia_joint(m), q=[0.0])
    expected = np.abs(np.linalg.eigvals(phi_closed_form(m, kp, kd, T))).max()
    np.testing.assert_allclose(rep.spectral_radius, [expected], rtol=CLOSED_FORM_RTOL)
    # Jury for z^2 - tr z + det: the two closed-form limits
    np.testing.assert_allclose(rep.kd_limit, [2 * m / T], rtol=CLOSED_FORM_RTOL)
    np.testing.assert_allclose(rep.kp_limit, [2 * kd / T], rtol=CLOSED_FORM_RTOL)
    assert bool(rep.stable[0]) == (kd * T / m < 2 and kp * T / kd < 2)


def test_the_damped_map_is_the_exact_zero_order_hold():
    """Against an independent construction: Phi = exp(A T) - int_0^T exp(A s) ds B K, by quadrature."""
    from scipy.integrate import quad_vec
    from scipy.linalg import expm

    m, b, kp, kd, T = 0.5, 5.0, 1000.0, 12.5, 0.02
    A = np.array([[0.0, 1.0], [0.0, -b / m]])
    B = np.array([0.0, 1.0 / m])
    Bd = quad_vec(lambda s: expm(A * s) @ B, 0.0, T, epsabs=1e-14)[0]
    Phi = expm(A * T) - np.outer(Bd, [kp, kd])
    rep = sampling_stability(PD(kp, kd), T, plant=inertia_joint(m, b), q=[0.0])
    np.testing.assert_allclose(rep.spectral_radius, [np.abs(np.linalg.eigvals(Phi)).max()], rtol=1e-9)


def diverges(robot, law, T, substeps=1):
    """Does tl.simulate's error grow over PERIODS periods from e0 = 0.1 rad at rest?"""
    res = tl.simulate(robot, law, Setpoint([0.0]), t_final=PERIODS * T, q0=[0.1], control_period=T,
                      substeps=substeps)
    if not res.success:
        return True
    x = np.hypot(res.q[:, 0], T * res.qd[:, 0])
    tenth = len(x) // 10
    return x[-tenth:].max() > x[:tenth].max()


def bisect(unstable, lo, hi, rtol=1e-3):
    """The gain in [lo, hi] where unstable(gain) turns True (stable at lo, unstable at hi)."""
    assert not unstable(lo) and unstable(hi)
    while hi - lo > rtol * lo:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return 0.5 * (lo + hi)


def test_simulation_diverges_where_kd_T_over_m_reaches_2():
    m, kp, T = 0.5, 10.0, 0.02
    robot = inertia_joint(m)
    predicted = sampling_stability(PD(kp, 40.0), T, plant=robot, q=[0.0]).kd_limit[0]
    assert predicted == pytest.approx(2 * m / T, rel=CLOSED_FORM_RTOL)  # 50 N m s/rad
    found = bisect(lambda kd: diverges(robot, PD(kp, kd), T), 0.8 * predicted, 1.2 * predicted)
    assert found == pytest.approx(predicted, rel=BISECTION_RTOL)


@pytest.mark.parametrize("b", [0.0, 5.0])
def test_simulation_diverges_where_the_predicted_kp_limit_is(b):
    m, kd, T = 0.5, 12.5, 0.02  # kd T / m = 0.5
    robot = inertia_joint(m, b)
    predicted = sampling_stability(PD(1000.0, kd), T, plant=robot, q=[0.0]).kp_limit[0]
    if b == 0.0:
        assert predicted == pytest.approx(2 * kd / T, rel=CLOSED_FORM_RTOL)  # 1250 N m/rad
    else:
        assert predicted > 1.3 * 2 * kd / T  # damping moves the limit well away from the undamped one
    # with damping RK4 is no longer exact: 5 substeps make its error (h b/m)^5 / 120 ~ 1e-9 per step
    found = bisect(lambda kp: diverges(robot, PD(kp, kd), T, substeps=5 if b else 1),
                   0.8 * predicted, 1.2 * predicted)
    assert found == pytest.approx(predicted, rel=BISECTION_RTOL)


def test_pid_adds_the_integral_as_a_third_state():
    m, kp, ki, kd, T = 0.5, 100.0, 2000.0, 5.0, 0.02
    robot = inertia_joint(m)
    Phi2 = phi_closed_form(m, kp, kd, T)
    Bd = np.array([T**2 / (2 * m), T / m])
    full = np.block([[Phi2, -ki * Bd[:, None]], [np.array([[T, 0.0, 1.0]])]])
    rep = sampling_stability(PID(kp, ki, kd), T, plant=robot, q=[0.0])
    expected = np.abs(np.linalg.eigvals(full)).max()
    np.testing.assert_allclose(rep.spectral_radius, [expected], rtol=CLOSED_FORM_RTOL)
    # and the simulation agrees on which side of the limit it is, for a ki either side
    for k in (0.5 * ki, 3.0 * ki):
        r = sampling_stability(PID(kp, k, kd), T, plant=robot, q=[0.0])
        assert diverges(robot, PID(kp, k, kd), T) == (not r.stable[0]), (k, r.spectral_radius)
    high = sampling_stability(PID(kp, 3.0 * ki, kd), T, plant=robot, q=[0.0])
    assert "integral gain ki = 6e+03 is too high" in high.reasons[0]


def test_computed_torque_is_the_double_integrator_whatever_the_inertia():
    T = 0.01
    for m in (0.01, 10.0):
        robot = inertia_joint(m)
        stable = ComputedTorque(robot, kp=100.0, kd=0.95 * 2 / T)
        unstable = ComputedTorque(robot, kp=100.0, kd=1.05 * 2 / T)
        r_s, r_u = sampling_stability(stable, T), sampling_stability(unstable, T)
        assert r_s.all_stable and not r_u.all_stable
        np.testing.assert_allclose(r_s.spectral_radius,
                                   [np.abs(np.linalg.eigvals(phi_closed_form(1.0, 100.0, 0.95 * 2 / T, T))).max()],
                                   rtol=CLOSED_FORM_RTOL)
        assert r_u.reasons == ("joint 1 (joint1): kd T = 2.1 exceeds 2: lower kd or the control period",)
        assert not diverges(robot, stable, T) and diverges(robot, unstable, T)


def test_panda_under_pd_gravity_at_1_khz_names_joint_7():
    robot = tl.robots.load("panda")
    q0 = robot.poses["ready"]
    M77 = robot.mass_matrix(q0)[6, 6]
    assert M77 == pytest.approx(0.0067, abs=5e-5)  # the number (no rotor in the URDF)
    rep = sampling_stability(PDGravity(robot, kp=200.0, kd=20.0), 1e-3, q=q0)
    assert list(rep.stable) == [True] * 6 + [False]
    assert rep.inertia[6] == M77
    # B_77 = 0.003 N m s/rad from the URDF barely moves the limit kd T / M_77 = 2
    assert rep.reasons == (f"joint 7 (panda_joint7): kd T / M_77 = {20e-3 / M77:.3g} exceeds 2: "
                           "lower kd or the control period",)
    assert "kd T / M_77 = 2.99" in rep.reasons[0]
    # at 2 kHz kd T / M_77 = 1.5: stable
    assert sampling_stability(PDGravity(robot, kp=200.0, kd=20.0), 5e-4, q=q0).all_stable


def test_several_configurations_take_the_worst_inertia():
    robot = tl.robots.load("planar2")
    qs = np.array([[0.0, 0.0], [0.0, np.pi / 2], [0.0, np.pi]])
    M11 = [robot.mass_matrix(q)[0, 0] for q in qs]  # largest stretched out, smallest folded
    T = 0.01
    kd = 1.0 * 2 * min(M11) / T * 1.01 * np.ones(2)  # just unstable where joint 1 is lightest
    rep = sampling_stability(PD(1.0, kd), T, plant=robot, q=qs)
    assert rep.configuration[0] == int(np.argmin(M11)) and rep.inertia[0] == min(M11)
    assert not rep.stable[0]
    assert sampling_stability(PD(1.0, kd), T, plant=robot, q=qs[0]).stable[0]


@pytest.mark.parametrize("call, match", [
    (lambda r: sampling_stability(tl.control.ConstantTorque([0.0]), 1e-3, plant=r, q=[0]),
     "controller: expected a law with a PD-type joint loop .*got ConstantTorque"),
    (lambda r: sampling_stability(PD(1.0, 1.0), 1e-3, q=[0.0]), "plant: PD has no model of the robot"),
    (lambda r: sampling_stability(PD(1.0, 1.0), 1e-3, plant=r), r"q: PD's loop depends on M\(q\)"),
    (lambda r: sampling_stability(PD(1.0, 1.0), 0.0, plant=r, q=[0.0]), "control_period: expected"),
    (lambda r: sampling_stability(PD(1.0, 1.0), 1e-3, plant=r, q=[0.0, 1.0]), r"q: expected shape \(1,\) or \(K, 1\)"),
    (lambda r: sampling_stability(PD([1.0, 2.0], [1.0, 2.0]), 1e-3, plant=r, q=[0.0]), "plant: expected a robot with 2 joints"),
    (lambda r: sampling_stability(PD(1.0, 1.0), 1e-3, plant="arm", q=[0.0]), "plant: expected a torquelab Robot"),
    (lambda r: sampling_stability(PD(1.0, 1.0), 1e-3, plant=r, q=[np.nan]), r"q\[0\]: expected finite"),
    (lambda r: sampling_stability(PD(1.0, 1.0), 1e-3, plant=r, configuration=[0.0]), "unknown keyword"),
])
def test_bad_arguments_are_named(call, match):
    with pytest.raises(ValueError, match=match):
        call(inertia_joint(1.0))


def test_text_lists_every_joint_and_the_reasons():
    robot = inertia_joint(0.5)
    rep = sampling_stability(PD(10.0, 60.0), 0.02, plant=robot, q=[0.0])
    assert rep.text.splitlines() == [
        "PD sampled at T = 0.02 s: 1 joint loop(s) unstable",
        f"  joint 1 (joint1): spectral radius {rep.spectral_radius[0]:.4g}  UNSTABLE",
        "  joint 1 (joint1): kd T / M_11 = 2.4 exceeds 2: lower kd or the control period",
    ]
    assert str(rep) == rep.text
    kp_rep = sampling_stability(PD(3000.0, 12.5), 0.02, plant=robot, q=[0.0])
    assert kp_rep.reasons == ("joint 1 (joint1): kp T / kd = 4.8 exceeds 2: raise kd, or lower kp or the control period",)
