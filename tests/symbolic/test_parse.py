"""The whitelist parser refuses everything that is not arithmetic on declared names."""

import sympy as sp
import pytest

from torquelab.symbolic import ControlAffineSystem, parse_expression, simulate
from torquelab.symbolic import examples

X1, X2 = sp.symbols("x1 x2", real=True)
NAMES = {"x1": X1, "x2": X2}


def test_arithmetic_and_functions_parse_to_the_same_expression():
    got = parse_expression("x1^2 - 3*x2/2 + sin(x1)*exp(-x2) + sqrt(x1) + tanh(x2) + pi", NAMES)
    want = X1**2 - sp.Rational(3, 2) * X2 + sp.sin(X1) * sp.exp(-X2) + sp.sqrt(X1) + sp.tanh(X2) + sp.pi
    assert sp.simplify(got - want) == 0


@pytest.mark.parametrize(
    "text, token",
    [
        ("__import__('os').system('touch SENTINEL')", "__import__"),
        ("x1.__class__", "x1.__class__"),
        ("x1.conjugate()", "x1.conjugate"),
        ("(lambda: 1)()", "lambda"),
        ("x1[0]", "x1[0]"),
        ("'text'", "'text'"),
        ("eval('1')", "eval"),
        ("open('f')", "open"),
        ("sin(x=1)", "sin(x=1)"),
        ("x1 if x2 else 0", "IfExp"),
        ("x1 < x2", "x1 < x2"),
        ("[x1 for x1 in x2]", "ListComp"),
        ("y + 1", "y"),
        ("x1 ** 100000", "x1 ** 100000"),
        ("sin(*[x1])", "*[x1]"),
    ],
)
def test_refused_tokens_are_named(text, token):
    with pytest.raises(ValueError) as info:
        parse_expression(text, NAMES, name="f[0]")
    assert "f[0]" in str(info.value)
    assert token in str(info.value)


def test_malicious_expression_runs_nothing(tmp_path, monkeypatch):
    sentinel = tmp_path / "SENTINEL"
    monkeypatch.chdir(tmp_path)
    payload = f"__import__('os').system('touch {sentinel}')"
    with pytest.raises(ValueError, match="__import__"):
        ControlAffineSystem.from_strings(states=["x1"], inputs=["u"], f=[payload], g=["1"], h=["x1"])
    with pytest.raises(ValueError, match="__import__"):
        simulate(examples.working_example(), payload, x0=[1, 0], t_final=1)
    with pytest.raises(ValueError, match="__class__"):
        simulate(examples.working_example(), "x1.__class__.__bases__", x0=[1, 0], t_final=1)
    assert not sentinel.exists()


def test_syntax_error_and_empty_are_value_errors():
    for bad in ("x1 +", "", "   "):
        with pytest.raises(ValueError, match="expression"):
            parse_expression(bad, NAMES)


def test_symbol_names_may_not_shadow_functions():
    with pytest.raises(ValueError, match="sin"):
        ControlAffineSystem.from_strings(states=["sin"], inputs=["u"], f=["u"], g=["1"], h=["sin"])
