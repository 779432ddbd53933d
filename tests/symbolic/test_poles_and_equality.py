"""Output poles exact where SymPy can, numeric otherwise, never a crash; systems compare by value;
one return type per function."""

import pickle

import numpy as np
import pytest
import sympy as sp

from torquelab.symbolic import ControlAffineSystem, examples, io_linearize, simulate

# numpy.roots on the simple roots of an irreducible cubic or quartic is accurate to ~1e-14 relative
ROOT_TOL = 1e-10
CHAIN3 = dict(states=["x1", "x2", "x3"], inputs=["u"], f=["x2", "x3", "0"], g=["0", "0", "1"], h=["x1"])


def poly_value(gains, z):
    return z ** len(gains) + sum(complex(a) * z**k for k, a in enumerate(gains))


def test_relative_degree_three_with_default_gains_reports_a_triple_pole():
    lin = io_linearize(ControlAffineSystem.from_strings(**CHAIN3))
    assert lin.output_poles() == ((-1, -1, -1),)
    text = lin.text
    assert "poles -1, -1, -1" in text and "NOT" not in text.split("outer loop:")[1].split("full law")[0]


@pytest.mark.parametrize("poles", [[-2, -2], [-1, -1], [-3, -3]])
def test_repeated_poles_are_exact_and_print_without_imaginary_round_off(poles):
    lin = io_linearize(examples.working_example(), poles=poles)
    assert lin.output_poles() == (tuple(sp.Integer(p) for p in poles),)
    line = next(l for l in lin.text.splitlines() if "poles" in l)
    assert line.endswith(f"poles {poles[0]}, {poles[1]}")


def test_triple_pole_from_poles_and_a_complex_pair():
    s = ControlAffineSystem.from_strings(**CHAIN3)
    assert io_linearize(s, poles=[-2, -2, -2]).output_poles() == ((-2, -2, -2),)
    (roots,) = io_linearize(s, poles=[-1 + 2j, -1 - 2j, -3]).output_poles()
    assert roots == (-3, -1 - 2 * sp.I, -1 + 2 * sp.I)


@pytest.mark.parametrize("gains", [[1, 2, 3], [1, 1, 1], [7, 0.5, 2.25], [5, 4, 3]])
def test_irreducible_cubics_fall_back_to_numeric_roots_that_are_roots(gains):
    # s^3 + 3 s^2 + 2 s + 1 etc. have no rational factor: checked by the polynomial's value at each root
    lin = io_linearize(ControlAffineSystem.from_strings(**CHAIN3), gains=gains)
    (roots,) = lin.output_poles()
    assert len(roots) == 3
    for z in roots:
        c = complex(z)
        assert abs(poly_value(lin.gains[0], c)) <= ROOT_TOL * (1 + abs(c)) ** 3
    reals = [complex(z) for z in roots if complex(z).imag == 0]
    assert len(reals) in (1, 3)  # a real cubic: one or three real roots, the rest an exact conjugate pair
    pair = [complex(z) for z in roots if complex(z).imag != 0]
    if pair:
        assert pair[0] == pair[1].conjugate()
    hurwitz = all(complex(z).real < 0 for z in roots)
    assert ("NOT all in the left half-plane" in lin.text) == (not hurwitz)


def test_marginal_gains_are_reported_not_hurwitz():
    # s^3 + s^2 + s + 1 = (s + 1)(s^2 + 1): poles exactly on the imaginary axis
    lin = io_linearize(ControlAffineSystem.from_strings(**CHAIN3), gains=[1, 1, 1])
    assert lin.output_poles() == ((-1, -sp.I, sp.I),)
    assert "NOT all in the left half-plane" in lin.text


def test_huge_gains_give_a_clear_error_and_large_ones_exact_poles():
    with pytest.raises(ValueError, match=r"gains\[0\].*MAX_GAIN"):
        io_linearize(examples.working_example(), gains=[1e308, 1e308])
    (roots,) = io_linearize(examples.working_example(), gains=[1e12, 1e12 + 1]).output_poles()
    assert roots == (-(10**12), -1)  # (s + 1)(s + 1e12)


def test_equal_systems_built_twice_are_equal_and_simulate_accepts_each_others_law():
    a, b = examples.working_example(), examples.working_example()
    assert a is not b and a == b and hash(a) == hash(b)
    run = simulate(b, io_linearize(a), x0=[1.0, 0.5], t_final=1.0)
    assert run.success
    same = simulate(a, io_linearize(a), x0=[1.0, 0.5], t_final=1.0)
    np.testing.assert_array_equal(run.x, same.x)
    assert examples.flexible_joint() == examples.flexible_joint()
    assert examples.flexible_joint() != examples.flexible_joint(k=3.0)  # the values count
    assert a != examples.nonworking_example()
    renamed = ControlAffineSystem(a.states, a.inputs, a.f, a.G, a.h, name="other name")
    assert renamed == a  # the name is a label
    assert pickle.loads(pickle.dumps(a)) == a
    with pytest.raises(ValueError, match="another system"):
        simulate(examples.nonworking_example(), io_linearize(a), x0=[1.0, 0.5], t_final=1.0)


def test_params_cannot_be_changed_behind_the_systems_back():
    fj = examples.flexible_joint()
    before = hash(fj)
    fj.params[next(iter(fj.params))] = 123.0
    assert hash(fj) == before and 123.0 not in fj.params.values()


def test_one_return_type_whatever_the_number_of_inputs():
    siso = io_linearize(examples.working_example())
    mimo = io_linearize(examples.planar_arm())
    for lin in (siso, mimo):
        assert isinstance(lin.u, sp.MatrixBase) and lin.u.shape == (lin.system.m, 1)
        assert isinstance(lin.feedback, sp.MatrixBase) and lin.feedback.shape == (lin.system.m, 1)
        assert isinstance(lin.degrees, tuple)
    assert siso.relative_degree == 2 and isinstance(siso.relative_degree, int)
    with pytest.raises(ValueError, match="degrees"):
        mimo.relative_degree


def test_lie_functions_have_one_return_type():
    from torquelab.symbolic import ad, lie_bracket, lie_derivative

    x1, x2 = sp.symbols("x1 x2", real=True)
    assert isinstance(lie_derivative(x1 * x2, [x2, -x1], [x1, x2]), sp.Expr)
    assert isinstance(lie_derivative(3, [x2, -x1], [x1, x2]), sp.Expr)
    with pytest.raises(ValueError, match="h"):
        lie_derivative(sp.Matrix([x1]), [x2, -x1], [x1, x2])  # a matrix would make the result a matrix
    for out in (lie_bracket([x2, -x1], [0, 1], [x1, x2]), ad([x2, -x1], [0, 1], [x1, x2], k=0)):
        assert isinstance(out, sp.MatrixBase) and out.shape == (2, 1)
