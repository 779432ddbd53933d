"""Multi-input input-state linearizability: known examples, and found outputs checked by their Lie chains."""

import numpy as np
import pytest
import sympy as sp

from torquelab.symbolic import ControlAffineSystem, examples, input_state_linearizability, lie_derivative

# Decoupling matrices are compared at random rational points exactly; this is the floor for "nonsingular"
# when a parameter-valued determinant is evaluated in floating point (entries are O(1) there).
NONSINGULAR_TOL = 1e-9


def two_flexible_joints() -> ControlAffineSystem:
    """Two of Spong's single-link flexible joints side by side (link angles x1, x5; motor torques u1, u2)."""
    f = ["x2", "-a1*sin(x1) - k1*(x1 - x3)", "x4", "c1*(x1 - x3)",
         "x6", "-a2*sin(x5) - k2*(x5 - x7)", "x8", "c2*(x5 - x7)"]
    G = [["0", "0"], ["0", "0"], ["0", "0"], ["b1", "0"], ["0", "0"], ["0", "0"], ["0", "0"], ["0", "b2"]]
    return ControlAffineSystem.from_strings(
        states=[f"x{i}" for i in range(1, 9)], inputs=["u1", "u2"], f=f, g=G, h=["x3", "x7"],
        params=dict(a1=1.0, k1=2.0, c1=3.0, b1=2.0, a2=0.5, k2=1.5, c2=4.0, b2=1.0))


def unicycle() -> ControlAffineSystem:
    return ControlAffineSystem.from_strings(states=["px", "py", "th"], inputs=["v", "w"], f=["0", "0", "0"],
                                            g=[["cos(th)", "0"], ["sin(th)", "0"], ["0", "1"]], h=["px", "py"])


def unicycle_with_acceleration() -> ControlAffineSystem:
    # px' = v cos th, py' = v sin th, th' = w, v' = a: outputs (px, py) give px'' = a cos th - v w sin th
    return ControlAffineSystem.from_strings(
        states=["px", "py", "th", "v"], inputs=["a", "w"], f=["v*cos(th)", "v*sin(th)", "0", "0"],
        g=[["0", "0"], ["0", "0"], ["0", "1"], ["1", "0"]], h=["th", "v"])


def bent_brunovsky() -> ControlAffineSystem:
    # z1 = x1 + x3^2, z2 = x2, z3 = x3 turns z1'' = v1, z3' = v2 into this system: its linearizing output
    # x1 + x3^2 is no state and not h, only an exact form of the annihilator of G_0 finds it
    return ControlAffineSystem.from_strings(states=["x1", "x2", "x3"], inputs=["u1", "u2"], f=["x2", "0", "0"],
                                            g=[["0", "-2*x3"], ["1", "0"], ["0", "1"]], h=["x2", "x3"])


def check_chain(system, outputs, indices):
    """Independent check: L_g L_f^k h_j = 0 for k < kappa_j - 1, decoupling matrix nonsingular at random points."""
    rows = []
    for h, kappa in zip(outputs, indices):
        for k in range(kappa - 1):
            for j in range(system.m):
                assert sp.simplify(lie_derivative(lie_derivative(h, system.f, system.states, order=k),
                                                  list(system.G[:, j]), system.states)) == 0
        top = lie_derivative(h, system.f, system.states, order=kappa - 1)
        rows.append([lie_derivative(top, list(system.G[:, j]), system.states) for j in range(system.m)])
    A = sp.Matrix(rows)
    rng = np.random.default_rng(3)
    values = system.param_values()
    for _ in range(3):
        at = {**values, **{s: float(v) for s, v in zip(system.states, rng.uniform(0.2, 1.5, system.n))}}
        assert abs(float(A.subs(at).det())) > NONSINGULAR_TOL
    assert sum(indices) == system.n


def test_two_flexible_joints_are_linearizable_with_indices_four_four():
    s = two_flexible_joints()
    test = input_state_linearizability(s)
    assert test.linearizable and test.involutive
    assert test.indices == (4, 4)
    assert test.dimensions == (2, 4, 6, 8, 8, 8, 8, 8)
    assert set(test.outputs) == {s.states[0], s.states[4]}  # the link angles (the given h, the motors, fail)
    check_chain(s, test.outputs, test.indices)


def test_unicycle_is_not_linearizable_and_g0_is_not_involutive():
    test = input_state_linearizability(unicycle())
    assert not test.linearizable
    assert test.involutive_each[0] is False  # [g1, g2] = (sin th, -cos th, 0) leaves span{g1, g2}
    assert test.rank == 2 and test.outputs is None
    assert "not involutive" in test.reason and "dimension 2" in test.reason


def test_full_rank_but_not_involutive_fails():
    # x1' = u1, x2' = u2, x3' = x1 + x2 u1: G_1 is all of R^3 but [g1, g2] = -(0, 0, 1) is not in G_0
    s = ControlAffineSystem.from_strings(states=["x1", "x2", "x3"], inputs=["u1", "u2"], f=["0", "0", "x1"],
                                         g=[["1", "0"], ["0", "1"], ["x2", "0"]], h=["x1", "x2"])
    test = input_state_linearizability(s)
    assert test.rank == 3 and test.involutive_each == (False, True)
    assert not test.linearizable and "static feedback" in test.reason


def test_unicycle_with_acceleration_linearizes_away_from_standstill():
    s = unicycle_with_acceleration()
    test = input_state_linearizability(s)
    assert test.linearizable and test.indices == (2, 2)
    assert set(test.outputs) == {s.states[0], s.states[1]}
    check_chain(s, test.outputs, test.indices)
    v = s.states[3]
    assert test.rank_condition.has(v)  # the dimension of G_1 drops at v = 0
    assert input_state_linearizability(s, at=[0.1, 0.2, 0.3, 1.0]).linearizable
    at_rest = input_state_linearizability(s, at=[0.1, 0.2, 0.3, 0.0])
    assert not at_rest.linearizable and at_rest.dimensions_at[1] == 3
    assert "not constant" in at_rest.reason


def test_an_output_that_is_no_state_is_found_from_an_exact_form():
    s = bent_brunovsky()
    test = input_state_linearizability(s)
    assert test.linearizable and test.indices == (2, 1)
    x1, _, x3 = s.states
    assert sp.expand(test.outputs[0] - (x1 + x3**2)) == 0
    assert test.outputs[1] == x3  # preferred to x1, whose decoupling matrix is singular at x3 = 0
    assert test.decoupling.det() == 1
    check_chain(s, test.outputs, test.indices)
    assert "h_1" in test.text and "(2, 1)" in test.text


def test_single_input_results_keep_their_meaning():
    fj = examples.flexible_joint(I=1.3, J=0.4, k=5.0, MgL=2.0)
    test = input_state_linearizability(fj)
    assert test.linearizable and test.indices == (4,) and test.outputs == (test.output,)
    check_chain(fj, test.outputs, test.indices)
    assert len(test.distribution) == 4 and "single input" in test.text


def test_a_repeated_input_adds_nothing():
    # the flexible joint driven twice through the same motor: indices (4, 0), one linearizing output
    fj = examples.flexible_joint()
    g = list(fj.G[:, 0])
    s = ControlAffineSystem(fj.states, ("u1", "u2"), fj.f, [[e, e] for e in g], fj.h, params=fj.params)
    test = input_state_linearizability(s)
    assert test.linearizable and test.indices == (4, 0)
    assert test.outputs == (fj.states[0],) and test.decoupling.shape == (1, 2)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="system"):
        input_state_linearizability("x1' = u")
    with pytest.raises(ValueError, match="at"):
        input_state_linearizability(unicycle(), at=[0.0, 1.0])
    with pytest.raises(ValueError, match="at"):
        input_state_linearizability(unicycle(), at=[0.0, 1.0, float("nan")])
    with pytest.raises(ValueError, match="time_budget"):
        input_state_linearizability(unicycle(), time_budget=-1.0)
    with pytest.raises(TypeError):
        input_state_linearizability(unicycle(), [0, 0, 0])


def test_result_pickles():
    import pickle

    test = input_state_linearizability(bent_brunovsky())
    back = pickle.loads(pickle.dumps(test))
    assert back.outputs == test.outputs and back.indices == test.indices


def test_single_input_output_beyond_the_states():
    # z1 = x1 + x2^2, z2 = x2 turns z1'' = u into x1' = x2 - 2 x2 u, x2' = u: lambda = x1 + x2^2, no state works
    s = ControlAffineSystem.from_strings(states=["x1", "x2"], inputs=["u"], f=["x2", "0"], g=["-2*x2", "1"],
                                         h=["x2"])
    test = input_state_linearizability(s)
    x1, x2 = s.states
    assert test.linearizable and sp.expand(test.output - (x1 + x2**2)) == 0
    check_chain(s, test.outputs, test.indices)
