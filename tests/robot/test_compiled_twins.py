"""The compiled Euler kinematics and projection equal independent Python oracles on random inputs.

``torquelab.robot._compiled_euler`` (``euler_motion``, ``euler_rate_matrix``;
also what the public ``torquelab.robot`` functions call) against the oracle
below (atan2 angles, T's columns from the axis rotations, LU solves with
``np.linalg.solve``: the Python torquelab had before the compiled one became
the only definition), for every convention, at random rotations, near the
Euler singularity (down to 1.01 times its threshold) and at it (False where
the public functions raise); and
``torquelab.control._compiled_projection.project_physical_into`` against
``torquelab.control.adaptive.project_physical`` on random, non-physical and
physical parameter vectors, including pseudo-inertias with repeated
eigenvalues (where eigh's basis is arbitrary).
"""

import numpy as np
import pytest

from torquelab.control._compiled_projection import project_physical_into
from torquelab import robot as tl_robot
from torquelab.robot import _rotations
from torquelab.robot._compiled_euler import CONVENTION_CODES, euler_motion, euler_rate_matrix


def project_physical(theta, n):
    """The projection as written in Python before the law's step took it over (the independent oracle)."""
    out = np.array(theta, dtype=float)
    for k in range(n):
        m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = out[10 * k : 10 * k + 10]
        I_o = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        h = np.array([hx, hy, hz])
        J = np.zeros((4, 4))
        J[:3, :3] = 0.5 * np.trace(I_o) * np.eye(3) - I_o
        J[:3, 3] = J[3, :3] = h
        J[3, 3] = m
        w, V = np.linalg.eigh(J)
        if w[0] >= 0.0:
            continue
        J = (V * np.maximum(w, 0.0)) @ V.T
        S = J[:3, :3]
        I_o = np.trace(S) * np.eye(3) - S
        out[10 * k : 10 * k + 10] = [J[3, 3], *J[:3, 3], I_o[0, 0], I_o[0, 1], I_o[1, 1], I_o[0, 2], I_o[1, 2], I_o[2, 2]]
    np.maximum(out[10 * n :], 0.0, out=out[10 * n :])
    return out


# --- the Euler oracle: an independent path (atan2 angles, T from axis rotations, LU solves)
_AX = {"X": 0, "Y": 1, "Z": 2}


def _rot(axis, angle):
    c, s = np.cos(angle), np.sin(angle)
    if axis == 0:
        return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    if axis == 1:
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _oracle_angles(R, convention):
    atan2, hypot = np.arctan2, np.hypot
    if convention == "ZYX":
        c = hypot(R[0, 0], R[1, 0])
        if c > 1e-12:
            return np.array([atan2(R[1, 0], R[0, 0]), atan2(-R[2, 0], c), atan2(R[2, 1], R[2, 2])])
        return np.array([atan2(-R[0, 1], R[1, 1]), atan2(-R[2, 0], c), 0.0])
    if convention == "ZYZ":
        s = hypot(R[0, 2], R[1, 2])
        if s > 1e-12:
            return np.array([atan2(R[1, 2], R[0, 2]), atan2(s, R[2, 2]), atan2(R[2, 1], -R[2, 0])])
        return np.array([atan2(-R[0, 1], R[1, 1]), atan2(s, R[2, 2]), 0.0])
    c = hypot(R[0, 0], R[0, 1])
    if c > 1e-12:
        return np.array([atan2(-R[1, 2], R[2, 2]), atan2(R[0, 2], c), atan2(-R[0, 1], R[0, 0])])
    return np.array([atan2(R[2, 1], R[1, 1]), atan2(R[0, 2], c), 0.0])


def _oracle_columns(a, convention):
    i, j, k = (_AX[c] for c in convention)
    Ri = _rot(i, a[0])
    return np.eye(3)[i], Ri[:, j], (Ri @ _rot(j, a[1]))[:, k]


def _oracle_rate_matrix(a, convention):
    return np.column_stack(_oracle_columns(a, convention))


def _oracle_euler_motion(R, w, wd, convention):
    a = _oracle_angles(R, convention)
    T = _oracle_rate_matrix(a, convention)
    rates = np.linalg.solve(T, w)
    c1, c2, c3 = _oracle_columns(a, convention)
    Tdot_rates = rates[0] * rates[1] * np.cross(c1, c2) + rates[2] * np.cross(rates[0] * c1 + rates[1] * c2, c3)
    return a, rates, np.linalg.solve(T, wd - Tdot_rates), T


def _euler_to_rotation(a, convention):
    i, j, k = (_AX[c] for c in convention)
    return _rot(i, a[0]) @ _rot(j, a[1]) @ _rot(k, a[2])


# Rates and accelerations: Cramer's rule (compiled) against LU (np.linalg.solve), max-norm relative;
# measured <= 6e-14 even at |det T| = 1.01e-6 (<= 4e-15 for |det T| > 0.1).
EULER_REL = 1e-12
# Angles [rad] and T: the same atan2 / hypot / products of the same entries; measured <= 3e-19 (libm's hypot
# against CPython's may differ by an ulp, a 3x3 product with FMA by another).
EXACT_ABS = 1e-15
# Projected link parameters, relative to the link's largest: the same LAPACK syevd, V diag V' summed in
# another order; measured <= 6e-16.
PROJ_REL = 1e-12

CASES = 300
CONVENTIONS = _rotations.EULER_CONVENTIONS
THRESHOLD = _rotations.EULER_SINGULARITY


def _random_rotation(rng) -> np.ndarray:
    """A uniformly random rotation: a normal 4-vector as an (unnormalised) quaternion."""
    w, x, y, z = rng.normal(size=4)
    s = 2.0 / (w * w + x * x + y * y + z * z)
    return np.array([[1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)],
                     [s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x)],
                     [s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y)]])


def _singular_middle(rng, convention) -> float:
    """A middle angle where the convention is singular: +-pi/2 (ZYX, XYZ), 0 or pi (ZYZ)."""
    return float(rng.choice([0.0, np.pi] if convention == "ZYZ" else [-np.pi / 2, np.pi / 2]))


def _near_singular(rng, convention, low, high) -> np.ndarray:
    """Angles whose middle one is 10**U(log10 low, log10 high) rad (either side) from the singularity."""
    a = rng.uniform(-np.pi, np.pi, 3)
    a[1] = _singular_middle(rng, convention) + rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(np.log10(low),
                                                                                           np.log10(high))
    return a


def _rel(x, y) -> float:
    return float(np.abs(x - y).max() / max(np.abs(y).max(), 1e-300))


def _outputs():
    return np.empty(3), np.empty(3), np.empty(3)


@pytest.mark.parametrize("convention", CONVENTIONS)
def test_euler_motion_matches_the_oracle(convention):
    rng = np.random.default_rng(20240 + CONVENTION_CODES[convention])
    code = CONVENTION_CODES[convention]
    phi, phid, phidd = _outputs()
    dets = []
    for case in range(CASES):
        if case % 3 == 0:
            R = _random_rotation(rng)
        else:  # two thirds within 0.1 rad of the singularity, down to 1.01 times its threshold
            R = _euler_to_rotation(_near_singular(rng, convention, 1.01 * THRESHOLD, 0.1), convention)
        w, wd = rng.normal(size=3) * 10 ** rng.uniform(-2, 2), rng.normal(size=3) * 10 ** rng.uniform(-2, 2)
        a, rates, accel, T = _oracle_euler_motion(R, w, wd, convention)
        assert euler_motion(R, w, wd, code, phi, phid, phidd), f"case {case}"
        np.testing.assert_allclose(phi, a, rtol=0, atol=EXACT_ABS, err_msg=f"case {case}")
        assert _rel(phid, rates) <= EULER_REL, f"case {case}: rates {phid} vs {rates}"
        assert _rel(phidd, accel) <= EULER_REL, f"case {case}: accelerations {phidd} vs {accel}"
        dets.append(abs(np.linalg.det(T)))
    assert min(dets) < 2 * THRESHOLD and max(dets) > 0.5  # the sample did reach both regimes


@pytest.mark.parametrize("convention", CONVENTIONS)
def test_euler_rate_matrix_matches_the_oracle(convention):
    rng = np.random.default_rng(30240 + CONVENTION_CODES[convention])
    code = CONVENTION_CODES[convention]
    T = np.empty((3, 3))
    for case in range(CASES):
        if case % 2:
            a = rng.uniform(-2 * np.pi, 2 * np.pi, 3)
        else:
            a = _near_singular(rng, convention, 1.01 * THRESHOLD, 0.1)
        expected = _oracle_rate_matrix(a, convention)
        assert euler_rate_matrix(a, code, T), f"case {case}"
        np.testing.assert_allclose(T, expected, rtol=0, atol=EXACT_ABS, err_msg=f"case {case}")


@pytest.mark.parametrize("convention", CONVENTIONS)
def test_singular_returns_false_where_the_public_functions_raise(convention):
    rng = np.random.default_rng(40240 + CONVENTION_CODES[convention])
    code = CONVENTION_CODES[convention]
    phi, phid, phidd = _outputs()
    T = np.empty((3, 3))
    for case in range(CASES):
        if case % 4 == 0:  # exactly at it: gimbal lock, the last angle recovered as 0
            a = rng.uniform(-np.pi, np.pi, 3)
            a[1] = _singular_middle(rng, convention)
        else:  # within 0.99 times the threshold of it
            a = _near_singular(rng, convention, 1e-12, 0.99 * THRESHOLD)
        R = _euler_to_rotation(a, convention)
        w, wd = rng.normal(size=3), rng.normal(size=3)
        with pytest.raises(ValueError, match="singularity"):  # the public function refuses it
            tl_robot.euler_motion(R, w, wd, convention)
        assert not euler_motion(R, w, wd, code, phi, phid, phidd), f"case {case}"
        np.testing.assert_allclose(phi, _oracle_angles(R, convention), rtol=0, atol=EXACT_ABS)
        assert np.isnan(phid).all() and np.isnan(phidd).all()
        with pytest.raises(ValueError, match="singularity"):
            tl_robot.euler_rate_matrix(a, convention)
        assert not euler_rate_matrix(a, code, T), f"case {case}"
        assert abs(np.linalg.det(_oracle_rate_matrix(a, convention))) < THRESHOLD  # the oracle agrees it is
        np.testing.assert_allclose(T, _oracle_rate_matrix(a, convention), rtol=0, atol=EXACT_ABS)


def test_unknown_convention_code_returns_false():
    phi, phid, phidd = _outputs()
    for code in (-1, 3):
        assert not euler_motion(np.eye(3), np.ones(3), np.ones(3), code, phi, phid, phidd)
        assert not euler_rate_matrix(np.zeros(3), code, np.empty((3, 3)))


# ---------------------------------------------------------------------------------------------------------
# projection


def _link_from_J(J: np.ndarray) -> np.ndarray:
    """The 10 parameters (m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz) of a symmetric pseudo-inertia J."""
    S = J[:3, :3]
    I_o = np.trace(S) * np.eye(3) - S
    return np.array([J[3, 3], *J[:3, 3], I_o[0, 0], I_o[0, 1], I_o[1, 1], I_o[0, 2], I_o[1, 2], I_o[2, 2]])


def _random_orthogonal(rng, size) -> np.ndarray:
    Q, _ = np.linalg.qr(rng.normal(size=(size, size)))
    return Q


def _compare(theta, n, label):
    expected = project_physical(theta, n)
    out = np.full_like(theta, np.nan)
    project_physical_into(theta, n, out)
    for k in range(n):
        b = slice(10 * k, 10 * k + 10)
        scale = max(np.abs(expected[b]).max(), 1e-300)
        assert np.abs(out[b] - expected[b]).max() <= PROJ_REL * scale, f"{label}, link {k}: {out[b]} vs {expected[b]}"
    np.testing.assert_array_equal(out[10 * n :], expected[10 * n :], err_msg=label)  # clipping is exact
    in_place = theta.copy()
    project_physical_into(in_place, n, in_place)
    np.testing.assert_array_equal(in_place, out, err_msg=f"{label} (in place)")
    return out, expected


def test_projection_matches_python_on_random_parameters():
    rng = np.random.default_rng(50240)
    projected = 0
    for case in range(CASES):
        n = int(rng.integers(1, 8))
        theta = rng.normal(size=13 * n) * 10 ** rng.uniform(-3, 2, size=13 * n)  # mostly non-physical
        out, _ = _compare(theta, n, f"case {case}")
        projected += int(np.any(out[: 10 * n] != theta[: 10 * n]))
        for k in range(n):  # the result is physical: J positive semi-definite (to round-off)
            m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = out[10 * k : 10 * k + 10]
            I_o = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
            J = np.block([[0.5 * np.trace(I_o) * np.eye(3) - I_o, np.c_[[hx, hy, hz]]], [np.r_[hx, hy, hz, m][None]]])
            assert np.linalg.eigvalsh(J)[0] >= -1e-12 * max(np.abs(J).max(), 1e-300)
        assert np.all(out[10 * n :] >= 0.0)
    assert projected > CASES // 2


def test_projection_leaves_physical_parameters_unchanged():
    rng = np.random.default_rng(60240)
    for case in range(CASES):
        n = int(rng.integers(1, 8))
        links = []
        for _ in range(n):  # a rigid body of 5 point masses: J = sum m_i [p_i; 1][p_i; 1]' positive definite
            m, p = rng.uniform(0.01, 5.0, 5), rng.normal(size=(5, 3)) * 10 ** rng.uniform(-2, 0)
            P = np.c_[p, np.ones(5)]
            links.append(_link_from_J((P.T * m) @ P))
        theta = np.concatenate(links + [rng.uniform(0.0, 3.0, 3 * n)])
        out = np.empty_like(theta)
        project_physical_into(theta, n, out)
        np.testing.assert_array_equal(out, theta, err_msg=f"case {case}")
        np.testing.assert_array_equal(project_physical(theta, n), theta, err_msg=f"case {case} (Python)")


def test_projection_does_not_depend_on_the_eigenvector_basis():
    """J = Q diag(lam) Q' with repeated eigenvalues: both equal Q diag(max(lam, 0)) Q', whatever basis eigh picks."""
    rng = np.random.default_rng(70240)
    spectra = [(-1.0, -1.0, 2.0, 3.0), (-1.0, 2.0, 2.0, 2.0), (-2.0, -2.0, -2.0, 1.0), (-1.0, -1.0, 1.0, 1.0),
               (-3.0, 0.5, 0.5, 4.0), (-1.0, -1.0, -1.0, -1.0)]
    for case in range(CASES):
        lam = np.array(spectra[case % len(spectra)]) * 10 ** rng.uniform(-2, 2)
        Q = _random_orthogonal(rng, 4)
        J = (Q * lam) @ Q.T
        J = 0.5 * (J + J.T)
        theta = np.concatenate([_link_from_J(J), rng.normal(size=3)])
        out, _ = _compare(theta, 1, f"case {case}")
        exact = _link_from_J((Q * np.maximum(lam, 0.0)) @ Q.T)
        # J itself carries round-off (~1e-16 |lam|): the reference is exact only to that
        assert np.abs(out[:10] - exact).max() <= PROJ_REL * np.abs(lam).max(), f"case {case}"
        # the Python's reconstruction with eigh's eigenvectors sign-flipped at random gives the same J
        w, V = np.linalg.eigh(J)
        flipped = V * rng.choice([-1.0, 1.0], 4)
        np.testing.assert_allclose((flipped * np.maximum(w, 0.0)) @ flipped.T, (V * np.maximum(w, 0.0)) @ V.T,
                                   rtol=0, atol=PROJ_REL * np.abs(lam).max())
