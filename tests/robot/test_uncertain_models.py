"""Wrong models on purpose: Y(q, qd, v, a), base parameters, payloads, perturbations, physical checks."""

import pickle

import numpy as np
import pytest

import torquelab as tl
from shared_helpers import ROBOT_NAMES, random_state
from torquelab.robot._uncertain import inertia_problem, is_lumped

EXACT = 1e-9  # relative: the identities below are exact up to round-off in sums of ~100 terms


def _scale(u):
    return EXACT * max(1.0, float(np.abs(u).max()))


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_four_argument_regressor_is_M_a_plus_C_v(name, robot_cache):
    robot = robot_cache(name)
    rng = np.random.default_rng(40)
    theta = robot.parameters
    for _ in range(3):
        q, qd, a = random_state(robot, rng)
        v = rng.uniform(-1, 1, robot.n)
        assert np.abs(v - qd).min() > 0  # v != qd, or the test is the three-argument one
        want = (robot.mass_matrix(q) @ a + robot.coriolis_matrix(q, qd) @ v + robot.damping @ v
                + robot.coulomb * np.sign(qd) + robot.gravity_torque(q))
        got = robot.regressor(q, qd, v, a) @ theta
        np.testing.assert_allclose(got, want, rtol=0, atol=_scale(want))
        # C(q, qd) v is not C(q, v) v: the test would pass with the wrong velocity otherwise
        wrong = robot.mass_matrix(q) @ a + robot.coriolis_matrix(q, v) @ v
        if robot.n > 1:
            assert np.abs(wrong + robot.damping @ v + robot.coulomb * np.sign(qd) + robot.gravity_torque(q)
                          - want).max() > 1e3 * _scale(want)
        # the kernel gives the same numbers; v = qd is the three-argument form
        np.testing.assert_array_equal(robot.kernel().reference_regressor(q, qd, v, a), robot.regressor(q, qd, v, a))
        np.testing.assert_allclose(robot.regressor(q, qd, qd, a), robot.regressor(q, qd, a), rtol=0, atol=EXACT)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_base_regressor_has_full_rank_and_reproduces_torques(name, robot_cache):
    robot = robot_cache(name)
    base = robot.base_parameters()
    theta_b = base.values(robot.parameters)
    rng = np.random.default_rng(41)  # other states than the ones that found the base
    rows, torques = [], []
    for _ in range(3 * 13):  # 39 n rows for at most 13 n unknowns
        q, qd, qdd = random_state(robot, rng)
        v = rng.uniform(-1, 1, robot.n)
        Yb = base.regressor(robot.regressor(q, qd, v, qdd))
        want = robot.regressor(q, qd, v, qdd) @ robot.parameters
        np.testing.assert_allclose(Yb @ theta_b, want, rtol=0, atol=_scale(want))
        rows.append(base.regressor(robot.regressor(q, qd, qdd)))
        torques.append(robot.inverse_dynamics(q, qd, qdd))
    W = np.vstack(rows)
    assert np.linalg.matrix_rank(W) == base.size < 13 * robot.n
    # least squares on exact torques gives back theta_b: the base parameters are identifiable
    est = np.linalg.lstsq(W, np.concatenate(torques), rcond=None)[0]
    np.testing.assert_allclose(est, theta_b, rtol=1e-6, atol=1e-6 * np.abs(theta_b).max())
    # adding one more standard column would lose rank: the set is minimal and complete
    assert np.linalg.matrix_rank(np.vstack([robot.regressor(*random_state(robot, rng)) for _ in range(39)])) \
        == base.size


def test_base_parameter_names_are_the_closed_form_of_the_two_link_arm(robot_cache):
    robot = robot_cache("planar2")
    names = robot.base_parameters().names
    # the first link turns about z only, and carries the second link's mass at a1 = 1 m
    assert "Izz_joint1 + m_joint2 + armature_joint1" in names
    assert "mcx_joint1 + m_joint2" in names
    assert len(names) == 11


def test_base_parameters_are_shared_by_wrong_models(robot_cache):
    robot = robot_cache("puma560")
    other = robot.perturbed(0.3, seed=3).with_payload(2.0)
    np.testing.assert_allclose(other.base_parameters().P, robot.base_parameters().P, atol=1e-8)


# ----------------------------------------------------------------- payloads
def _skew(x):
    return np.array([[0, -x[2], x[1]], [x[2], 0, -x[0]], [-x[1], x[0], 0]])


@pytest.mark.parametrize("name", ["planar2", "puma560", "panda"])
def test_payload_adds_a_rigid_body_at_the_frame(name, robot_cache):
    robot = robot_cache(name)
    m, c, I = 2.5, np.array([0.02, -0.03, 0.05]), np.diag([0.01, 0.02, 0.025])
    heavy = robot.with_payload(m, com=c, inertia=I)
    rng = np.random.default_rng(42)
    for _ in range(3):
        q, qd, qdd = random_state(robot, rng)
        # independent path: the object's kinetic and potential energy through the tool Jacobian
        pose, J = robot.frame_pose(q), robot.jacobian(q)
        R = pose[:3, :3]
        Jp = J[:3] - _skew(R @ c) @ J[3:]  # velocity of the object's centre of mass
        dM = m * Jp.T @ Jp + J[3:].T @ R @ I @ R.T @ J[3:]
        np.testing.assert_allclose(heavy.mass_matrix(q) - robot.mass_matrix(q), dM, rtol=0, atol=_scale(dM))
        dg = -m * Jp.T @ robot.gravity
        np.testing.assert_allclose(heavy.gravity_torque(q) - robot.gravity_torque(q), dg, rtol=0, atol=_scale(dg))
    assert not any(inertia_problem(np.array(heavy.pinocchio_model().inertias[k + 1].inertia)) and
                   not is_lumped(robot.pinocchio_model().inertias[k + 1]) for k in range(robot.n))
    again = tl.Robot.from_spec(heavy.spec())
    np.testing.assert_array_equal(again.parameters, heavy.parameters)
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(heavy)).parameters, heavy.parameters)


def test_payload_at_a_named_frame_and_zero_payload(robot_cache):
    robot = robot_cache("planar2")
    np.testing.assert_array_equal(robot.with_payload(0.0).parameters, robot.parameters)
    at_link1 = robot.with_payload(1.0, frame="link1")
    theta, names = at_link1.parameters - robot.parameters, robot.parameter_names
    changed = {names[i] for i in np.nonzero(theta)[0]}
    assert changed and all(x.endswith("joint1") for x in changed)


@pytest.mark.parametrize("kwargs, needle", [
    ({"mass": -1.0}, "mass"),
    ({"mass": np.nan}, "mass"),
    ({"mass": "heavy"}, "mass"),
    ({"mass": 1.0, "com": [0, 0]}, "com"),
    ({"mass": 1.0, "com": [0, 0, np.inf]}, "com"),
    ({"mass": 1.0, "inertia": [[1, 0, 0], [0, 1, 0], [0, 0, 3]]}, "triangle"),
    ({"mass": 1.0, "inertia": [-1, 1, 1]}, "positive semi-definite"),
    ({"mass": 1.0, "inertia": [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]}, "symmetric"),
    ({"mass": 1.0, "inertia": np.eye(2)}, "inertia"),
    ({"mass": 1.0, "frame": "nowhere"}, "frame"),
    ({"mass": 1.0, "frame": "base"}, "fixed to the base"),
])
def test_bad_payloads_are_refused(kwargs, needle, robot_cache):
    with pytest.raises(ValueError, match=needle):
        robot_cache("planar2").with_payload(**kwargs)


# ----------------------------------------------------------------- perturbations
@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_perturbed_models_stay_physical_and_are_seeded(name, robot_cache):
    robot = robot_cache(name)
    r = 0.3
    wrong = robot.perturbed(r, seed=7)
    np.testing.assert_array_equal(wrong.parameters, robot.perturbed(r, seed=7).parameters)
    assert not np.array_equal(wrong.parameters, robot.perturbed(r, seed=8).parameters)
    n = robot.n
    for k in range(n):
        body, nominal = wrong.pinocchio_model().inertias[k + 1], robot.pinocchio_model().inertias[k + 1]
        assert nominal.mass * (1 - r) - 1e-12 <= body.mass <= nominal.mass * (1 + r) + 1e-12
        lam = np.linalg.eigvalsh(np.array(body.inertia))
        lam0 = np.linalg.eigvalsh(np.array(nominal.inertia))
        assert lam.min() >= -1e-12 * max(1, lam0.max())
        if not is_lumped(nominal):
            assert inertia_problem(np.array(body.inertia)) is None
    # "inertial" leaves friction and armature alone, "all" changes them (where they are not zero)
    np.testing.assert_allclose(wrong.parameters[10 * n:], robot.parameters[10 * n:], rtol=EXACT, atol=0)
    every = robot.perturbed(r, seed=7, which="all")
    tail, tail0 = every.parameters[10 * n:], robot.parameters[10 * n:]
    assert np.all(np.abs(tail - tail0) <= r * tail0 + 1e-12) and np.all(tail >= 0)
    if np.any(tail0 > 0):
        assert not np.array_equal(tail, tail0)
    np.testing.assert_allclose(tl.Robot.from_spec(every.spec()).parameters, every.parameters, rtol=0, atol=1e-12)


@pytest.mark.parametrize("kwargs, needle", [
    ({"relative": 1.0, "seed": 0}, "relative"),
    ({"relative": -0.1, "seed": 0}, "relative"),
    ({"relative": np.nan, "seed": 0}, "relative"),
    ({"relative": "big", "seed": 0}, "relative"),
    ({"relative": 0.1, "seed": -1}, "seed"),
    ({"relative": 0.1, "seed": 1.5}, "seed"),
    ({"relative": 0.1, "seed": 0, "which": "kinematic"}, "which"),
])
def test_bad_perturbations_are_refused(kwargs, needle, robot_cache):
    with pytest.raises(ValueError, match=needle):
        robot_cache("planar2").perturbed(**kwargs)


def test_perturbed_needs_a_seed(robot_cache):
    with pytest.raises(TypeError):
        robot_cache("planar2").perturbed(0.1)


# ----------------------------------------------------------------- physical checks in with_parameters
def test_with_parameters_refuses_impossible_inertias_naming_the_link(robot_cache):
    robot = robot_cache("planar2")
    theta = robot.parameters.copy()
    m = theta[10]
    # link 2 with a centre of mass at its origin's offset kept, but I_c = diag(1, 1, 3): no body has it
    c = theta[11:14] / m
    I_c = np.diag([1.0, 1.0, 3.0])
    I_o = I_c + m * (c @ c * np.eye(3) - np.outer(c, c))
    theta[14:20] = I_o[0, 0], I_o[0, 1], I_o[1, 1], I_o[0, 2], I_o[1, 2], I_o[2, 2]
    with pytest.raises(ValueError, match=r"theta\[14:20\].*'joint2'.*triangle"):
        robot.with_parameters(theta)
    theta[14] = -5.0  # Ixx negative: not positive semi-definite
    with pytest.raises(ValueError, match=r"theta\[14:20\].*'joint2'.*positive semi-definite"):
        robot.with_parameters(theta)
    theta = robot.parameters.copy()
    theta[10] = -1.0
    with pytest.raises(ValueError, match=r"theta\[10\].*m_joint2.*mass"):
        robot.with_parameters(theta)
    with pytest.raises(ValueError, match=r"theta: expected shape \(26,\)"):
        robot.with_parameters(robot.parameters[:-1])


def test_lumped_published_links_keep_their_data(robot_cache):
    # Corke's Puma 560 gives link 1 only I_yy and link 3 I_3 > I_1 + I_2: its own numbers round-trip
    robot = robot_cache("puma560")
    assert [is_lumped(robot.pinocchio_model().inertias[k + 1]) for k in range(6)] == [True, False, True] + [False] * 3
    same = robot.with_parameters(robot.parameters)
    np.testing.assert_allclose(same.parameters, robot.parameters, rtol=EXACT, atol=EXACT)


@pytest.mark.parametrize("bad", [["1"] * 4, [np.nan] * 4])
def test_four_argument_regressor_checks_its_arguments(bad, robot_cache):
    robot = robot_cache("planar2")
    with pytest.raises(ValueError, match="a:"):
        robot.regressor(np.zeros(2), np.zeros(2), np.zeros(2), bad)
    with pytest.raises(ValueError, match="v:"):
        robot.regressor(np.zeros(2), np.zeros(2), bad[:3], np.zeros(2))
