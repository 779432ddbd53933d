"""Euler-Lagrange from DH equals the Pinocchio path on the same table; structural identities."""

import numpy as np
import sympy as sp
import pytest

from torquelab.robot import DHLink, from_dh, library
from torquelab.symbolic import lagrange

# Both paths are exact up to float64 round-off in sums of O(10) terms of size O(10).
MATCH_TOL = 1e-10


def random_link(rng, joint):
    A = rng.normal(size=(3, 3))
    alpha = rng.choice([0.0, np.pi / 2, -np.pi / 2, np.pi, rng.uniform(-3, 3)])
    return DHLink(a=rng.uniform(-0.8, 0.8), alpha=alpha, d=rng.uniform(-0.5, 0.5), offset=rng.uniform(-1, 1),
                  joint=joint, mass=rng.uniform(0.5, 3.0), com=rng.uniform(-0.4, 0.4, 3), inertia=0.1 * A @ A.T)


ARMS = [  # (joints, convention, seed)
    (("revolute",), "standard", 0),
    (("prismatic",), "modified", 1),
    (("revolute", "revolute"), "standard", 2),
    (("revolute", "prismatic"), "modified", 3),
    (("revolute", "revolute", "revolute"), "standard", 4),
    (("prismatic", "revolute", "revolute"), "modified", 5),
]


@pytest.mark.parametrize("joints, convention, seed", ARMS)
def test_lagrange_equals_pinocchio_on_random_arms(joints, convention, seed):
    rng = np.random.default_rng(seed)
    links = [random_link(rng, j) for j in joints]
    gravity = rng.uniform(-1, 1, 3) + np.array([0, 0, -9.81])
    model = lagrange(links, convention=convention, gravity=gravity)
    fast = model.lambdify()
    robot = from_dh(links, convention=convention, gravity=gravity)
    n = len(joints)
    for _ in range(4):
        q, qd = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)
        np.testing.assert_allclose(fast.mass_matrix(q), robot.mass_matrix(q), rtol=0, atol=MATCH_TOL)
        np.testing.assert_allclose(fast.coriolis_matrix(q, qd), robot.coriolis_matrix(q, qd), rtol=0, atol=MATCH_TOL)
        np.testing.assert_allclose(fast.gravity_torque(q), robot.gravity_torque(q), rtol=0, atol=MATCH_TOL)
        # the potential is defined up to a constant: compare differences
        q2 = rng.uniform(-2, 2, n)
        assert fast.potential_energy(q) - fast.potential_energy(q2) == pytest.approx(
            robot.potential_energy(q) - robot.potential_energy(q2), abs=MATCH_TOL)


def test_symbolic_identities_on_a_three_link_arm():
    rng = np.random.default_rng(11)
    links = [random_link(rng, j) for j in ("revolute", "revolute", "prismatic")]
    m = lagrange(links)
    n = m.n
    # Ddot - 2C is skew-symmetric, symbolically
    Ddot = sp.Matrix(n, n, lambda i, j: sum(sp.diff(m.D[i, j], q) * qd for q, qd in zip(m.q, m.qd)))
    S = Ddot - 2 * m.C
    fast = sp.lambdify([m.q, m.qd], (S + S.T).tolist())
    for _ in range(3):
        assert np.abs(np.array(fast(rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)))).max() < MATCH_TOL
    # D symmetric, Christoffel symmetric in its last two indices, g = dP/dq
    assert m.D == m.D.T
    assert all(m.christoffel[i, j, k] == m.christoffel[i, k, j] for i in range(n) for j in range(n) for k in range(n))
    assert all(sp.expand(m.g[i] - sp.diff(m.P, m.q[i])) == 0 for i in range(n))


def test_two_link_planar_arm_closed_form():
    # SHV's two-link planar arm (uniform rods, lc = l/2, I = m l^2 / 12): d11 = m1 lc1^2 + m2 (l1^2 + lc2^2
    # + 2 l1 lc2 cos q2) + I1 + I2, d12 = m2 (lc2^2 + l1 lc2 cos q2) + I2, d22 = m2 lc2^2 + I2
    l1, l2, m1, m2 = 1.0, 0.8, 2.0, 1.5
    links = [DHLink(a=l, mass=mm, com=(-l / 2, 0, 0), inertia=np.diag([0, mm * l * l / 12, mm * l * l / 12]))
             for l, mm in ((l1, m1), (l2, m2))]
    m = lagrange(links, gravity=(0, -9.81, 0))
    q2 = m.q[1]
    lc1, lc2, I1, I2 = l1 / 2, l2 / 2, m1 * l1**2 / 12, m2 * l2**2 / 12
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * sp.cos(q2)) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * sp.cos(q2)) + I2
    d22 = m2 * lc2**2 + I2
    g1 = (m1 * lc1 + m2 * l1) * 9.81 * sp.cos(m.q[0]) + m2 * lc2 * 9.81 * sp.cos(m.q[0] + q2)
    rng = np.random.default_rng(5)
    for _ in range(5):
        at = dict(zip(m.q, rng.uniform(-3, 3, 2)))
        for got, want in ((m.D[0, 0], d11), (m.D[0, 1], d12), (m.D[1, 1], d22), (m.g[0], g1)):
            assert float(got.subs(at)) == pytest.approx(float(sp.sympify(want).subs(at)), abs=MATCH_TOL)


def test_lagrange_validation():
    with pytest.raises(ValueError, match="dh_table"):
        lagrange([])
    with pytest.raises(ValueError, match="dh_table"):
        lagrange([DHLink()] * 13)
    with pytest.raises(ValueError, match="method='exact'"):
        lagrange([DHLink()] * 4, method="exact")
    with pytest.raises(ValueError, match="method"):
        lagrange([DHLink()], method="fast")
    with pytest.raises(ValueError, match="as_system"):
        lagrange([DHLink(mass=1.0, a=0.5)] * 4).as_system()
    with pytest.raises(ValueError, match="convention"):
        lagrange([DHLink()], convention="craig")
    with pytest.raises(ValueError, match="gravity"):
        lagrange([DHLink()], gravity=(0, 0))
    with pytest.raises(ValueError, match="colour"):
        lagrange([DHLink()], colour=1)


# Larger arms: the Jacobian path against Pinocchio, relative to the size of each matrix (the entries
# of a 6-joint M span 1e-4 .. 10; round-off in sums of O(100) products stays near 1e-14 relative).
REL_TOL = 1e-10
# Central differences with step 1e-5 of entries of size O(10): truncation ~h^2 * 10, round-off ~1e-15 / h
FD_TOL = 1e-6


def rel_err(got, want):
    return np.abs(np.asarray(got) - want).max() / max(np.abs(want).max(), 1.0)


@pytest.mark.parametrize("joints, convention, seed", [
    (("revolute",) * 4, "standard", 7),
    (("revolute", "prismatic", "revolute", "revolute"), "modified", 8),
])
def test_four_joint_arms_equal_pinocchio(joints, convention, seed):
    rng = np.random.default_rng(seed)
    links = [random_link(rng, j) for j in joints]
    gravity = rng.uniform(-1, 1, 3) + np.array([0, 0, -9.81])
    model = lagrange(links, convention=convention, gravity=gravity)
    assert not model.simplified and model.definitions
    fast = model.lambdify()
    robot = from_dh(links, convention=convention, gravity=gravity)
    for _ in range(4):
        q, qd = rng.uniform(-2, 2, 4), rng.uniform(-2, 2, 4)
        assert rel_err(fast.mass_matrix(q), robot.mass_matrix(q)) < REL_TOL
        assert rel_err(fast.coriolis_matrix(q, qd), robot.coriolis_matrix(q, qd)) < REL_TOL
        assert rel_err(fast.gravity_torque(q), robot.gravity_torque(q)) < REL_TOL
    # Ddot - 2C skew-symmetric, with Ddot from central differences of D along qd
    h = 1e-5
    q, qd = rng.uniform(-2, 2, 4), rng.uniform(-2, 2, 4)
    Ddot = (fast.mass_matrix(q + h * qd) - fast.mass_matrix(q - h * qd)) / (2 * h)
    S = Ddot - 2 * fast.coriolis_matrix(q, qd)
    assert np.abs(S + S.T).max() < FD_TOL


def test_both_paths_agree_on_a_three_joint_arm():
    rng = np.random.default_rng(12)
    links = [random_link(rng, j) for j in ("revolute", "prismatic", "revolute")]
    exact, tree = lagrange(links, method="exact").lambdify(), lagrange(links, method="jacobian").lambdify()
    for _ in range(3):
        q, qd = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
        assert rel_err(tree.mass_matrix(q), exact.mass_matrix(q)) < REL_TOL
        assert rel_err(tree.coriolis_matrix(q, qd), exact.coriolis_matrix(q, qd)) < REL_TOL
        assert rel_err(tree.gravity_torque(q), exact.gravity_torque(q)) < REL_TOL
        q2 = rng.uniform(-2, 2, 3)
        assert tree.potential_energy(q) - tree.potential_energy(q2) == pytest.approx(
            exact.potential_energy(q) - exact.potential_energy(q2), abs=MATCH_TOL)


def test_puma_560_six_joints_equal_pinocchio():
    # ~10 s on a loaded 2-core machine (benchmarks/symbolic_lagrange.py times it)
    robot = library.puma560(actuators=False)  # the bare arm: M is D, without reflected rotor inertia
    model = lagrange(robot.spec()["source"]["dh"])
    fast = model.lambdify()
    rng = np.random.default_rng(560)
    for _ in range(3):
        q, qd = rng.uniform(-np.pi, np.pi, 6), rng.uniform(-2, 2, 6)
        assert rel_err(fast.mass_matrix(q), robot.mass_matrix(q)) < REL_TOL
        assert rel_err(fast.coriolis_matrix(q, qd), robot.coriolis_matrix(q, qd)) < REL_TOL
        assert rel_err(fast.gravity_torque(q), robot.gravity_torque(q)) < REL_TOL
