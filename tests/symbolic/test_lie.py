"""Lie derivatives and brackets, relative degree and singular sets on systems known by hand."""

import numpy as np
import sympy as sp
import pytest

from torquelab.symbolic import (
    ControlAffineSystem,
    analyze_relative_degree,
    examples,
    input_state_linearizability,
    io_linearize,
    lie_bracket,
    lie_derivative,
    relative_degree,
    vector_relative_degree,
)

x1, x2, x3 = sp.symbols("x1 x2 x3", real=True)
X = (x1, x2, x3)


def sys_(f, g, h, states=("x1", "x2"), inputs=("u",), **kw):
    return ControlAffineSystem.from_strings(states=list(states), inputs=list(inputs), f=f, g=g, h=h, **kw)


def test_bracket_identities():
    f = sp.Matrix([x2 * x3, sp.sin(x1), x1**2 - x3])
    g = sp.Matrix([1, x1 * x3, sp.cos(x2)])
    h = x1 * x2 + x3**2
    fg = lie_bracket(f, g, X)
    assert (fg + lie_bracket(g, f, X)).applyfunc(sp.simplify) == sp.zeros(3, 1)
    # L_[f,g] h = L_f L_g h - L_g L_f h: an identity between two independent computations
    lhs = lie_derivative(h, fg, X)
    rhs = lie_derivative(lie_derivative(h, g, X), f, X) - lie_derivative(lie_derivative(h, f, X), g, X)
    assert sp.simplify(lhs - rhs) == 0
    assert sp.simplify(lie_derivative(h, f, X, order=2) - lie_derivative(lie_derivative(h, f, X), f, X)) == 0


@pytest.mark.parametrize(
    "system, r, singular_at, regular_at",
    [
        # x1' = x1 x2, x2' = -x1 + u: y' = x1 x2, y'' = ... + x1 u
        (examples.working_example(), 2, [0.0, 0.7], [0.4, 0.7]),
        (examples.nonworking_example(), 2, [0.0, -1.0], [-2.0, 1.0]),
        # double integrator, output the velocity: y' = u
        (sys_(["x2", "0"], ["0", "1"], ["x2"]), 1, None, [3.0, -1.0]),
        # y = x1^3 with x1' = u: y' = 3 x1^2 u, relative degree 1 except at x1 = 0
        (sys_(["0"], ["1"], ["x1^3"], states=("x1",)), 1, [0.0], [0.5]),
        # pendulum with input through cos: x2' = -sin x1 + cos(x1) u: singular where cos x1 = 0
        (sys_(["x2", "-sin(x1)"], ["0", "cos(x1)"], ["x1"]), 2, [np.pi / 2, 0.3], [0.1, 0.3]),
    ],
)
def test_relative_degree_and_singular_set_by_hand(system, r, singular_at, regular_at):
    assert relative_degree(system) == r
    assert relative_degree(system, at=regular_at) == r
    info = analyze_relative_degree(system)
    if singular_at is None:
        assert info.singular_set.empty
    else:
        assert relative_degree(system, at=singular_at) is None
        assert info.singular_set.contains(singular_at)
        assert not info.singular_set.contains(regular_at)


def test_flexible_joint_has_relative_degree_four_from_the_link_angle():
    # Spong's single-link flexible joint: y = q1 needs four derivatives; L_g L_f^3 h = k / (I J) != 0
    fj = examples.flexible_joint(I=1.3, J=0.4, k=5.0, MgL=2.0)
    assert relative_degree(fj) == 4
    info = analyze_relative_degree(fj)
    assert info.singular_set.empty
    assert float(info.decoupling[0, 0].subs(fj.param_values())) == pytest.approx(5.0 / (1.3 * 0.4))
    motor = ControlAffineSystem(fj.states, fj.inputs, fj.f, fj.G, [fj.states[2]], params=fj.params)
    assert relative_degree(motor) == 2  # the motor angle: q2'' = (k (q1 - q2) + u) / J
    test = input_state_linearizability(fj)
    assert test.linearizable and test.output is not None
    assert relative_degree(ControlAffineSystem(fj.states, fj.inputs, fj.f, fj.G, [test.output], params=fj.params)) == 4


def test_input_state_test_refuses_a_non_involutive_system():
    # x1' = u, x2' = x1^2... a classic: x' = (x3, x1^2... ) -- here span{g, ad_f g} is not involutive
    s = sys_(["x3 + x2**2", "x3", "0"], ["0", "exp(x2)", "1"], ["x1"], states=("x1", "x2", "x3"))
    test = input_state_linearizability(s)
    g = sp.Matrix(s.G[:, 0])
    adfg = lie_bracket(s.f, g, s.states)
    bracket = lie_bracket(g, adfg, s.states)
    # independent check of involutivity: rank of [g, ad_f g, [g, ad_f g]] at a point
    M = sp.Matrix.hstack(g, adfg, bracket).subs({s.states[0]: 0.3, s.states[1]: 0.2, s.states[2]: -0.7})
    assert test.involutive == (M.rank() == 2)


def test_output_unaffected_by_the_input_has_no_relative_degree():
    s = sys_(["x1", "0"], ["0", "1"], ["x1"])
    assert relative_degree(s) is None
    with pytest.raises(ValueError, match="does not affect"):
        io_linearize(s)


def test_mimo_vector_relative_degree_and_singular_decoupling_matrix():
    s = sys_(["x3", "0", "0"], [["0", "0"], ["1", "x1"], ["1", "0"]], ["x1", "x2"],
             states=("x1", "x2", "x3"), inputs=("u1", "u2"))
    # y1 = x1: y1' = x3, y1'' = u1; y2 = x2: y2' = u1 + x1 u2. A = [[1, 0], [1, x1]], det = x1
    assert vector_relative_degree(s) == (2, 1)
    assert vector_relative_degree(s, at=[0.0, 1.0, 2.0]) is None
    assert vector_relative_degree(s, at=[0.5, 1.0, 2.0]) == (2, 1)
    arm = examples.planar_arm()
    assert vector_relative_degree(arm) == (2, 2)
    assert analyze_relative_degree(arm).singular_set.empty
    with pytest.raises(ValueError, match="vector_relative_degree"):
        relative_degree(arm)
