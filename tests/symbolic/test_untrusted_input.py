"""Untrusted input: nothing runs from strings, small inputs cannot exhaust the machine,
non-finite numbers are refused, and a non-finite right-hand side stops a run."""

import time

import numpy as np
import pytest
import sympy as sp

from torquelab.symbolic import (
    MAX_CONSTANT_BITS,
    MAX_DEGREE,
    MAX_EXPANDED_TERMS,
    MAX_EXPRESSION_DEPTH,
    MAX_EXPRESSION_NODES,
    ControlAffineSystem,
    ad,
    analyze_relative_degree,
    examples,
    io_linearize,
    lagrange,
    lie_bracket,
    lie_derivative,
    parse_expression,
    simulate,
)
from torquelab.robot import DHLink

X1, X2 = sp.symbols("x1 x2", real=True)
NAMES = {"x1": X1, "x2": X2}
# Every refusal below must come before SymPy does real work; 1 s is generous for that
# (each takes a few milliseconds) and far below the minutes the same inputs took before.
QUICK_S = 1.0


def _entry_points(payload):
    """Every public call that takes an expression, with the payload in that place."""
    working = examples.working_example()
    model = lagrange([DHLink(a=1.0, mass=1.0)])
    return {
        "ControlAffineSystem f": lambda: ControlAffineSystem([X1], ["u"], [payload], [[1]], [X1]),
        "ControlAffineSystem G": lambda: ControlAffineSystem([X1], ["u"], [X1], [[payload]], [X1]),
        "ControlAffineSystem G flat": lambda: ControlAffineSystem([X1], ["u"], [X1], [payload], [X1]),
        "ControlAffineSystem G matrix-like": lambda: ControlAffineSystem([X1], ["u"], [X1], payload, [X1]),
        "ControlAffineSystem h": lambda: ControlAffineSystem([X1], ["u"], [X1], [[1]], [payload]),
        "from_vector_field F": lambda: ControlAffineSystem.from_vector_field([X1], ["u"], [payload], [X1]),
        "from_vector_field h": lambda: ControlAffineSystem.from_vector_field([X1], ["u"], [X1], [payload]),
        "from_strings f": lambda: ControlAffineSystem.from_strings(states=["x1"], inputs=["u"], f=[payload], g=["1"], h=["x1"]),
        "from_strings g": lambda: ControlAffineSystem.from_strings(states=["x1"], inputs=["u"], f=["x1"], g=[payload], h=["x1"]),
        "from_strings F": lambda: ControlAffineSystem.from_strings(states=["x1"], inputs=["u"], F=[payload], h=["x1"]),
        "from_strings h": lambda: ControlAffineSystem.from_strings(states=["x1"], inputs=["u"], f=["x1"], g=["1"], h=[payload]),
        "from_strings params": lambda: ControlAffineSystem.from_strings(
            states=["x1"], inputs=["u"], f=["x1"], g=["1"], h=["x1"], params={"a": payload}),
        "lie_derivative h": lambda: lie_derivative(payload, [X1], [X1]),
        "lie_derivative f": lambda: lie_derivative(X1, [payload], [X1]),
        "lie_derivative states": lambda: lie_derivative(X1, [X1], [payload]),
        "lie_bracket f": lambda: lie_bracket([payload], [X1], [X1]),
        "lie_bracket g": lambda: lie_bracket([X1], [payload], [X1]),
        "ad g": lambda: ad([X1], [payload], [X1]),
        "singular_set.contains params": lambda: analyze_relative_degree(working).singular_set.contains(
            [1.0, 0.0], {X1: payload}),
        "simulate law": lambda: simulate(working, payload, x0=[1, 0], t_final=1),
        "simulate law list": lambda: simulate(working, [payload], x0=[1, 0], t_final=1),
        "io_linearize gains": lambda: io_linearize(working, gains=[payload, 1]),
        "io_linearize poles": lambda: io_linearize(working, poles=[payload, -1]),
        "LagrangeModel.torque": lambda: model.torque([payload]),
        "parse_expression": lambda: parse_expression(payload, NAMES),
    }


PAYLOADS = [
    "__import__('os').system('touch {sentinel}')",
    "exec(\"open('{sentinel}', 'w')\")",
    "x1.__class__.__base__.__subclasses__()",
]


@pytest.mark.parametrize("template", PAYLOADS)
def test_no_entry_point_runs_code_from_a_string(tmp_path, monkeypatch, template):
    sentinel = tmp_path / "PWNED"
    monkeypatch.chdir(tmp_path)
    payload = template.format(sentinel=sentinel)
    for label, call in _entry_points(payload).items():
        with pytest.raises(ValueError):
            call()
        assert not sentinel.exists(), f"{label} ran the payload"


def test_the_plain_constructor_says_where_strings_go():
    with pytest.raises(ValueError, match=r"G\[0, 0\].*from_strings"):
        ControlAffineSystem([X1], ["u"], [X1], [["x1"]], [X1])
    with pytest.raises(ValueError, match=r"states\[0\].*SymPy symbol"):
        lie_derivative(X1, [X1], ["x1"])


@pytest.mark.parametrize(
    "text, limit",
    [
        ("(((2**999)**999)**999)**999", "MAX_CONSTANT_BITS"),
        ("((x1+1)**1000)**1000", "MAX_DEGREE"),
        ("((x1+1)**40)**40", "MAX_DEGREE"),
        ("(x1+x2+1)**200", "MAX_DEGREE"),
        ("(x+x1+x2+1)**20", "MAX_EXPANDED_TERMS"),
        ("x1 + " + " " * 10_000 + "x2", "MAX_EXPRESSION_LENGTH"),
        ("+".join(["x"] * 4999), "MAX_EXPRESSION_NODES"),
        ("-" * 5000 + "x1", "MAX_EXPRESSION_NODES"),
        ("-" * 1500 + "x1", "MAX_EXPRESSION_DEPTH"),
        ("sin(" * 60 + "x1" + ")" * 60, "MAX_EXPRESSION_DEPTH"),
        ("9**999 * 9**999", "MAX_CONSTANT_BITS"),
        ("sin(500*x1)", "MAX_DEGREE"),
    ],
)
def test_oversized_expressions_are_refused_quickly_naming_the_limit(text, limit):
    names = {**NAMES, "x": sp.Symbol("x", real=True)}
    start = time.perf_counter()
    with pytest.raises(ValueError, match=limit) as info:
        parse_expression(text, names, name="h[0]")
    assert time.perf_counter() - start < QUICK_S
    assert "h[0]" in str(info.value)


def test_oversized_expressions_are_refused_from_the_file_path_and_from_sympy_objects():
    start = time.perf_counter()
    with pytest.raises(ValueError, match=r"h\[0\].*MAX_DEGREE"):
        ControlAffineSystem.from_strings(states=["x1", "x2"], inputs=["u"], f=["x2", "0"], g=["0", "1"],
                                         h=["(x1+x2+1)**200"])
    big = sp.Pow(X1 + X2 + 1, 200, evaluate=False)
    with pytest.raises(ValueError, match=r"h\[0\].*MAX_DEGREE"):
        ControlAffineSystem([X1, X2], ["u"], [X2, 0], [[0], [1]], [big])
    with pytest.raises(ValueError, match=r"h.*MAX_DEGREE"):
        lie_derivative((X1 + 1) ** 10**6, [X1], [X1])
    deep = X1
    for _ in range(MAX_EXPRESSION_DEPTH + 5):
        deep = sp.sin(deep)
    with pytest.raises(ValueError, match="MAX_EXPRESSION_DEPTH"):
        ControlAffineSystem([X1], ["u"], [deep], [[1]], [X1])
    assert time.perf_counter() - start < 4 * QUICK_S


def test_limits_leave_room_for_real_models():
    # the limits are far above hand-written models: a degree-10 polynomial in two states with its
    # full expansion, and a sum of a few hundred terms, still parse
    assert MAX_DEGREE >= 10 and MAX_EXPANDED_TERMS >= 100 and MAX_EXPRESSION_NODES >= 500
    assert MAX_CONSTANT_BITS >= 1024  # 1e308 as an exact number
    e = parse_expression("(x1 + x2 + 1)**10 - 3*x1^2*sin(2*x2)/(1 + x1^2)", NAMES)
    assert sp.expand(e).subs({X1: 1, X2: 0}) == 2**10 - 3 * sp.sin(0) / 2
    long_sum = "+".join(f"{k}*x1" for k in range(300))
    assert parse_expression(long_sum, NAMES) == sum(range(300)) * X1
    assert parse_expression("1e308*x1", NAMES) == 10**308 * X1


@pytest.mark.parametrize("text", ["1e400*x1", "x1/0", "log(0)", "0**-1", "-1e999"])
def test_non_finite_constants_are_refused(text):
    with pytest.raises(ValueError, match="finite"):
        parse_expression(text, NAMES, name="f[0]")


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), np.float64("nan")])
def test_non_finite_numbers_are_refused_everywhere(value):
    with pytest.raises(ValueError, match="finite"):
        parse_expression(value, NAMES)
    with pytest.raises(ValueError, match=r"f\[0\].*finite"):
        ControlAffineSystem.from_strings(states=["x1"], inputs=["u"], f=[value], g=["1"], h=["x1"])
    with pytest.raises(ValueError, match=r"params\[a\].*finite"):
        ControlAffineSystem.from_strings(states=["x1"], inputs=["u"], f=["a*x1"], g=["1"], h=["x1"], params={"a": value})
    with pytest.raises(ValueError, match="finite"):
        ControlAffineSystem([X1], ["u"], [value * X1 if np.isfinite(value) else value], [[1]], [X1])
    with pytest.raises(ValueError, match="finite"):
        ControlAffineSystem([X1], ["u"], [sp.zoo * X1], [[1]], [X1])


def test_time_budget_stops_the_long_steps_with_a_clear_message():
    s = ControlAffineSystem.from_strings(states=["x1", "x2", "x3"], inputs=["u"], f=["x2", "x3", "x1**2"],
                                         g=["0", "0", "1"], h=["x1"])
    with pytest.raises(ValueError, match=r"io_linearize.*time budget of 1e-09 s.*time_budget"):
        io_linearize(s, time_budget=1e-9)
    with pytest.raises(ValueError, match="analyze_relative_degree.*time budget"):
        analyze_relative_degree(s, time_budget=1e-9)
    with pytest.raises(ValueError, match="time_budget"):
        io_linearize(s, time_budget=-1.0)
    assert io_linearize(s, time_budget=None).relative_degree == 3


@pytest.mark.parametrize(
    "law, x0",
    [("1/x1", [0.0, 1.0]), ("log(-1 - x1**2)", [0.0, 1.0]), ("sqrt(x1 - 2)", [1.0, 0.0])],
)
def test_a_right_hand_side_not_finite_at_the_start_stops_at_once(law, x0):
    start = time.perf_counter()
    run = simulate(examples.working_example(), law, x0=x0, t_final=5.0)
    assert time.perf_counter() - start < QUICK_S
    assert not run.success and "not finite at t = 0" in run.message
    assert run.t.tolist() == [0.0] and run.x.tolist() == [x0]
    assert run.t_escape == 0.0


def test_a_right_hand_side_that_becomes_non_finite_keeps_the_samples_so_far():
    # x1' = x1 x2, x2' = -x1 + u from (1, -1): x1 falls through 0.9, where log(x1 - 0.9) stops being defined
    run = simulate(examples.working_example(), "log(x1 - 0.9)", x0=[1.0, -1.0], t_final=5.0, n_samples=501)
    assert not run.success and "not finite" in run.message
    assert run.t.size > 5 and np.all(np.diff(run.t) > 0)
    assert np.all(np.isfinite(run.x)) and np.all(run.x[:, 0] > 0.9)
    assert run.x[-1, 0] == pytest.approx(0.9, abs=1e-3)
    assert run.t[-1] <= run.t_escape < 0.2
