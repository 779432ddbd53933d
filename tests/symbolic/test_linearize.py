"""The linearizing law, checked by independent differentiation and by simulation;
the internal/zero-dynamics verdicts, checked against simulation."""

import numpy as np
import sympy as sp
import pytest
from scipy.linalg import expm

from torquelab.robot import DHLink, from_dh
from torquelab.symbolic import ControlAffineSystem, examples, gains_from_poles, io_linearize, lagrange, simulate
from torquelab.symbolic._simplify import is_zero

# The simulator runs at rtol 1e-9; the output error of the linear error dynamics
# accumulates to ~1e-7 over the runs below, so 1e-5 (scaled by the output size) is loose but tight
# enough to catch a wrong law (errors O(1)).
TRACK_TOL = 1e-5
# The escape is declared when |x| passes 1e6; for x2 = y'/y that is within ~1e-6 s of y's zero.
ESCAPE_TIME_TOL = 1e-3


def output_derivatives(system, law_u, v, r):
    """y, y', ..., y^(r) by differentiating h(x(t)) with x' = f + G u(t), independently of the library:
    u and its derivatives are symbols u_k, and each y^(k), k < r, must not contain them."""
    us = [sp.symbols(f"U{j}_0:{max(r) + 2}") for j in range(system.m)]
    F = system.f + system.G * sp.Matrix([u[0] for u in us])
    outs = []
    for i in range(system.p):
        e = system.h[i]
        derivs = [e]
        for k in range(r[i]):
            e = sum(sp.diff(e, x) * Fx for x, Fx in zip(system.states, F)) + sum(
                sp.diff(e, u[j]) * u[j + 1] for u in us for j in range(r[i]))
            derivs.append(sp.expand(e))
        for k in range(r[i]):
            assert not any(derivs[k].has(u[0]) for u in us), f"y{i}^({k}) depends on u before order r"
        outs.append(derivs[-1].subs({u[0]: law_u[j] for j, u in enumerate(us)}))
    return outs


def check_law(lin):
    s = lin.system
    law = lin.u
    for i, top in enumerate(output_derivatives(s, law, lin.v, lin.degrees)):
        assert is_zero(top - lin.v[i]), f"y{i}^(r) - v{i} = {sp.simplify(top - lin.v[i])}"
        assert sp.simplify(top - lin.v[i]) == 0


def linear_outputs(lin, x0, t):
    """y_i(t) from the companion matrix of s^r + a_(r-1) s^(r-1) + ... + a_0, started at the chain's values at x0."""
    s = lin.system
    subs = {**dict(zip(s.states, x0)), **s.param_values()}
    ys = []
    for a, chain in zip(lin.gains, lin.info.chain):
        r = len(a)
        A = np.zeros((r, r))
        A[:-1, 1:] = np.eye(r - 1)
        A[-1, :] = [-float(ak) for ak in a]
        z0 = np.array([float(c.subs(subs)) for c in chain])
        ys.append(np.array([(expm(A * tk) @ z0)[0] for tk in t]))
    return np.stack(ys, axis=1)


BUILTIN = {
    "working": (examples.working_example, [1.0, 0.5], 2.5),
    "nonworking": (examples.nonworking_example, [1.0, 0.5], 2.5),
    "flexible_joint": (examples.flexible_joint, [0.3, 0.0, -0.2, 0.1], 6.0),
    "planar_arm": (examples.planar_arm, [0.4, -0.3, 0.2, 0.1], 5.0),
}


@pytest.mark.parametrize("name", list(BUILTIN))
def test_builtin_law_linearizes_and_the_simulated_output_follows_the_error_dynamics(name):
    build, x0, t_final = BUILTIN[name]
    system = build()
    lin = io_linearize(system)
    check_law(lin)
    run = simulate(system, lin, x0=x0, t_final=t_final, n_samples=101)
    assert run.t.size > 50
    expected = linear_outputs(lin, x0, run.t)
    scale = 1.0 + np.abs(expected).max()
    assert np.abs(run.y - expected).max() <= TRACK_TOL * scale


def test_planar_arm_law_is_computed_torque_from_lagrange_and_pinocchio():
    lin = io_linearize(examples.planar_arm())
    links = [DHLink(a=1.0, mass=1.0, com=(-0.5, 0, 0), inertia=np.diag([0, 1 / 12, 1 / 12])) for _ in range(2)]
    model = lagrange(links, gravity=(0, -9.81, 0))
    qd = sp.Matrix(model.qd)
    computed_torque = model.D * sp.Matrix(lin.v) + model.C * qd + model.g
    rename = dict(zip(lin.system.states, [*model.q, *model.qd]))
    assert all(is_zero(e) for e in (lin.u.subs(rename) - computed_torque))
    robot = from_dh(links, gravity=(0, -9.81, 0))
    law = sp.lambdify([list(lin.system.states), list(lin.v)], list(lin.u))
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, qdv, a = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
        np.testing.assert_allclose(law([*q, *qdv], a), robot.inverse_dynamics(q, qdv, a), rtol=1e-12, atol=1e-11)


def random_polynomial_system(rng, n):
    """A chain-like random polynomial system with y = x1 (so the relative degree is often < n)."""
    names = [f"x{i + 1}" for i in range(n)]

    def poly(deg):
        terms = []
        for _ in range(2):
            c = int(rng.integers(-3, 4))
            mono = "*".join(rng.choice(names, size=int(rng.integers(1, deg + 1))))
            terms.append(f"{c}*{mono}")
        return " + ".join(terms)

    k = int(rng.integers(1, n))  # the input enters at state k+1
    f = [f"x{i + 2} + {poly(2)}" if i < k else poly(2) for i in range(n)]
    f = [fi if i < k else f"-x{i + 1} + ({fi})/10" for i, fi in enumerate(f)]
    g = ["0"] * n
    g[k] = f"2 + x{k + 1}**2"
    return ControlAffineSystem.from_strings(states=names, inputs=["u"], f=f, g=g, h=["x1"], name="random")


@pytest.mark.parametrize("seed", range(4))
def test_random_polynomial_systems(seed):
    rng = np.random.default_rng(seed)
    system = random_polynomial_system(rng, n=3)
    lin = io_linearize(system, poles=[-1.0 - k for k in range(io_linearize(system).relative_degree)])
    check_law(lin)
    x0 = rng.uniform(-0.2, 0.2, system.n)
    run = simulate(system, lin, x0=x0, t_final=2.0, n_samples=41, escape_bound=1e3)
    ok = run.t[: -1 if not run.success else None]
    assert ok.size > 3
    expected = linear_outputs(lin, x0, ok)
    assert np.abs(run.y[: ok.size] - expected).max() <= TRACK_TOL * (1 + np.abs(expected).max())


def test_lecture_examples_leave_the_same_escaping_internal_dynamics():
    # By hand: x1' = x1 x2 in both, so x2 = y'/y; with y'' + y' + y = 0,
    # x2' = y''/y - (y'/y)^2 = -1 - x2 - x2^2 whatever the second equation was.
    for build in (examples.working_example, examples.nonworking_example):
        lin = io_linearize(build())
        (x2,) = lin.internal_dynamics.variables
        assert str(x2) == "x2"
        assert sp.expand(lin.internal_dynamics.rhs[0] - (-1 - x2 - x2**2)) == 0
        assert lin.minimum_phase is False
        assert lin.internal_dynamics.finite_escape is True and lin.zero_dynamics.finite_escape is True
        assert "escape" in lin.text
        # where the report says it escapes, the simulation does, when y's linear solution first crosses zero
        x0 = [1.0, 0.5]
        run = simulate(lin.system, lin, x0=x0, t_final=10.0)
        assert not run.success and "x2" in run.message
        w = np.sqrt(3) / 2  # y = e^(-t/2) (cos wt + c sin wt), y(0) = 1, y'(0) = x1 x2 = 0.5
        c = (0.5 + 0.5) / w
        t_zero = (np.pi - np.arctan(1 / c)) / w
        assert run.t_escape == pytest.approx(t_zero, abs=ESCAPE_TIME_TOL)
        assert run.x[-1, 1] < -1e5 and np.all(np.isfinite(run.x))


def test_the_lecture_working_law_is_not_the_linearizing_law_but_stabilizes():
    lin = io_linearize(examples.working_example())
    x1, x2 = lin.system.states
    lecture = x1 - x1 * x2 - x2 - 1
    assert not is_zero(lin.feedback[0] - lecture)
    run = simulate(lin.system, "x1 - x1*x2 - x2 - 1", x0=[0.5, 0.5], t_final=30.0)
    assert run.success and np.allclose(run.x[-1], [0.0, -1.0], atol=1e-4)


def test_real_poles_give_a_stable_and_an_escaping_side():
    # poles -1, -2: x2' = -(x2 + 1)(x2 + 2); x2 -> -1 from x2 > -2, escape from x2 < -2
    lin = io_linearize(examples.nonworking_example(), poles=[-1.0, -2.0])
    assert [float(a) for a in lin.gains[0]] == [2.0, 3.0]
    eq = {float(e.point[lin.internal_dynamics.variables[0]]): e.stability for e in lin.zero_dynamics.equilibria}
    assert set(eq) == {-1.0, -2.0}
    assert eq[-1.0].startswith("locally asymptotically") and eq[-2.0].startswith("unstable")
    assert "< -2" in lin.zero_dynamics.escape
    good = simulate(lin.system, lin, x0=[1.0, -1.5], t_final=15.0)
    assert good.success and good.x[-1, 1] == pytest.approx(-1.0, abs=1e-5)
    bad = simulate(lin.system, lin, x0=[1.0, -2.5], t_final=15.0)
    assert not bad.success and bad.x[-1, 1] < -1e5


THREE_STATE = dict(states=["x1", "x2", "x3"], inputs=["u"], g=["0", "1", "0"], h=["x1"])


def test_minimum_phase_verdict_converges_from_nearby_states():
    s = ControlAffineSystem.from_strings(f=["x2", "x1*x3", "-x3 - x3**3 + x1*x2"], **THREE_STATE)
    lin = io_linearize(s)
    assert lin.relative_degree == 2 and lin.minimum_phase is True
    assert "locally asymptotically stable" in lin.minimum_phase_reason
    rng = np.random.default_rng(1)
    for _ in range(3):
        x0 = rng.uniform(-0.3, 0.3, 3)
        run = simulate(s, lin, x0=x0, t_final=25.0, n_samples=51)
        assert run.success and np.abs(run.x[-1]).max() < 1e-4


def test_escaping_zero_dynamics_escape_in_simulation():
    s = ControlAffineSystem.from_strings(f=["x2", "x3", "x3**2 + x1"], **THREE_STATE)
    lin = io_linearize(s)
    assert lin.minimum_phase is False and lin.zero_dynamics.finite_escape is True
    assert "> 0" in lin.zero_dynamics.escape
    # on y = 0 the zero dynamics are x3' = x3^2: from 0.5 the escape is at t = 1/0.5 = 2
    run = simulate(s, lin, x0=[0.0, 0.0, 0.5], t_final=5.0)
    assert not run.success and run.t_escape == pytest.approx(2.0, abs=ESCAPE_TIME_TOL)
    stays = simulate(s, lin, x0=[0.0, 0.0, -0.5], t_final=5.0)
    assert stays.success


def test_linear_unstable_zero_dynamics_is_non_minimum_phase_without_escape():
    s = ControlAffineSystem.from_strings(f=["x2", "x3", "x3 + x1"], **THREE_STATE)
    lin = io_linearize(s)
    assert lin.minimum_phase is False and lin.zero_dynamics.finite_escape is False
    run = simulate(s, lin, x0=[0.0, 0.0, 1e-3], t_final=5.0)
    assert run.success and run.x[-1, 2] == pytest.approx(1e-3 * np.exp(5.0), rel=1e-6)


def test_gain_and_pole_validation():
    s = examples.working_example()
    with pytest.raises(ValueError, match="gains"):
        io_linearize(s, gains=[1.0])
    with pytest.raises(ValueError, match="conjugate"):
        io_linearize(s, poles=[-1 + 1j, -2])
    with pytest.raises(ValueError, match="both"):
        io_linearize(s, gains=[1, 1], poles=[-1, -2])
    with pytest.raises(ValueError, match="colour"):
        io_linearize(s, colour=1)
    roots = np.roots([1, *[float(a) for a in gains_from_poles([-1 + 2j, -1 - 2j, -3])[::-1]]])
    np.testing.assert_allclose(sorted(roots, key=lambda z: (z.real, z.imag)), [-3, -1 - 2j, -1 + 2j], atol=1e-9)


def test_simulate_validation():
    s = examples.working_example()
    lin = io_linearize(s)
    with pytest.raises(ValueError, match="x0"):
        simulate(s, lin, x0=[1.0], t_final=1.0)
    with pytest.raises(ValueError, match="t_final"):
        simulate(s, lin, x0=[1.0, 0.0], t_final=-1.0)
    with pytest.raises(ValueError, match="another system"):
        simulate(examples.nonworking_example(), lin, x0=[1.0, 0.0], t_final=1.0)
    with pytest.raises(ValueError, match="colour"):
        simulate(s, lin, x0=[1.0, 0.0], t_final=1.0, colour=1)
    with pytest.raises(ValueError, match="params"):
        fj = examples.flexible_joint()
        symbolic_only = ControlAffineSystem(fj.states, fj.inputs, fj.f, fj.G, fj.h, params=dict.fromkeys(fj.params))
        simulate(symbolic_only, "0", x0=[0, 0, 0, 0], t_final=1.0)
