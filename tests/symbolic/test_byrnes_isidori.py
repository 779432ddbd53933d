"""Byrnes-Isidori coordinates: L_g eta = 0 checked independently, (xi, eta) a change of coordinates."""

import numpy as np
import sympy as sp

from torquelab.symbolic import ControlAffineSystem, examples, io_linearize, lie_derivative

# |det d(xi, eta)/dx| at a random state must clear this to count as nonsingular (entries are O(1) there)
NONSINGULAR_TOL = 1e-6


def check_coordinates(system, lin):
    nf = lin.normal_form
    assert nf is not None and nf.byrnes_isidori
    g = list(system.G[:, 0])
    for phi in nf.eta_functions:
        assert sp.simplify(lie_derivative(phi, g, system.states)) == 0
    # independent Jacobian of (xi, eta) at random states
    J = sp.Matrix([*nf.xi_functions, *nf.eta_functions]).jacobian(sp.Matrix(system.states))
    rng = np.random.default_rng(1)
    values = system.param_values()
    for _ in range(3):
        at = {**values, **dict(zip(system.states, rng.uniform(-1.5, 1.5, system.n)))}
        assert abs(float(J.subs(at).det())) > NONSINGULAR_TOL
    assert len(nf.xi) + len(nf.eta) == system.n


def test_a_tilted_input_gets_a_combination_of_states():
    # g = (0, 1, 1): x3 is no Byrnes-Isidori coordinate (L_g x3 = 1), x3 - x2 is
    s = ControlAffineSystem.from_strings(states=["x1", "x2", "x3"], inputs=["u"], f=["-x1 + x3", "x3", "-x2"],
                                         g=["0", "1", "1"], h=["x2"])
    lin = io_linearize(s)
    check_coordinates(s, lin)
    x1, x2, x3 = s.states
    assert set(lin.normal_form.eta_functions) == {x1, x3 - x2}
    # in these coordinates eta' does not depend on u: it equals L_f eta (checked on the original states)
    phi = x3 - x2
    eta_index = lin.normal_form.eta_functions.index(phi)
    direct = lie_derivative(phi, list(s.f), s.states)  # L_f eta, no input term since L_g eta = 0
    rhs = lin.internal_dynamics.rhs[eta_index]
    back = {lin.normal_form.xi[0]: x2, lin.normal_form.eta[eta_index]: phi}
    assert sp.simplify(rhs.subs(back) - direct) == 0
    assert lin.minimum_phase is True


def test_a_state_dependent_input_field_is_integrated_along_its_flow():
    # g = (0, 1, x2): its flow gives x3 - x2^2 / 2; g = (0, 1, x3): x3 exp(-x2)
    for g, want in ((["0", "1", "x2"], "x3 - x2**2/2"), (["0", "1", "x3"], "x3*exp(-x2)")):
        s = ControlAffineSystem.from_strings(states=["x1", "x2", "x3"], inputs=["u"], f=["-x1", "x3", "-x3 + x1"],
                                             g=g, h=["x2"])
        lin = io_linearize(s)
        check_coordinates(s, lin)
        names = {str(x): x for x in s.states}
        target = sp.sympify(want, locals=names)
        assert any(sp.simplify(phi - target) == 0 for phi in lin.normal_form.eta_functions)
        assert "characteristics" in lin.normal_form.note


def test_flexible_joint_from_the_motor_angle_keeps_the_link_states():
    # the lecture's flexible joint with y = q2 (relative degree 2): x1, x2 have g_j = 0 already
    fj = examples.flexible_joint()
    motor = ControlAffineSystem(fj.states, fj.inputs, fj.f, fj.G, [fj.states[2]], params=fj.params)
    lin = io_linearize(motor)
    check_coordinates(motor, lin)
    assert lin.normal_form.eta == fj.states[:2]


def test_lecture_examples_keep_their_partial_coordinates():
    # r = n = 2, but (x1, x1 x2) is a change of coordinates only off x1 = 0: xi = x1 with x2 kept (the lecture's)
    for build in (examples.working_example, examples.nonworking_example):
        s = build()
        nf = io_linearize(s).normal_form
        assert nf.partial and nf.eta == (s.states[1],) and nf.note == ""


def test_no_constant_component_falls_back_to_states_and_says_so():
    # g = (x1, 1 + x2^2, 0)... no component is a non-zero constant: characteristics are not tried
    s = ControlAffineSystem.from_strings(states=["x1", "x2", "x3"], inputs=["u"], f=["x2", "x3", "-x1"],
                                         g=["exp(x3)", "1 + x2**2", "0"], h=["x3"])
    lin = io_linearize(s)
    nf = lin.normal_form
    assert nf is not None and not nf.byrnes_isidori
    assert "no Byrnes-Isidori coordinates found" in nf.note
    assert "no Byrnes-Isidori" in lin.text


def test_text_names_the_functions():
    s = ControlAffineSystem.from_strings(states=["x1", "x2", "x3"], inputs=["u"], f=["-x1 + x3", "x3", "-x2"],
                                         g=["0", "1", "1"], h=["x2"])
    text = io_linearize(s).normal_form.text
    assert "eta1 = -x2 + x3 (internal, L_g = 0)" in text or "eta = -x2 + x3 (internal, L_g = 0)" in text


def test_results_pickle():
    import pickle

    s = ControlAffineSystem.from_strings(states=["x1", "x2", "x3"], inputs=["u"], f=["-x1 + x3", "x3", "-x2"],
                                         g=["0", "1", "1"], h=["x2"])
    nf = io_linearize(s).normal_form
    assert pickle.loads(pickle.dumps(nf)) == nf


def test_running_out_of_time_falls_back_to_states(monkeypatch):
    from torquelab.symbolic import _coordinates, _limits

    def slow(g, chain, xs, budget):
        raise ValueError(_limits.Budget(1e-9, "Byrnes-Isidori coordinates").what + ": gave up after 1 s")

    monkeypatch.setattr(_coordinates, "byrnes_isidori", slow)
    s = ControlAffineSystem.from_strings(states=["x1", "x2", "x3"], inputs=["u"], f=["-x1 + x3", "x3", "-x2"],
                                         g=["0", "1", "1"], h=["x2"])
    nf = io_linearize(s).normal_form
    assert not nf.byrnes_isidori and "within" in nf.note and set(nf.eta) <= set(s.states)
