"""Building control-affine systems: strings, general F(x, u), validation."""

import sympy as sp
import pytest

from torquelab.symbolic import ControlAffineSystem


def test_general_vector_field_affine_in_u_splits_into_f_and_G():
    sys_ = ControlAffineSystem.from_strings(
        states=["x1", "x2"], inputs=["u"], F=["x1*x2 + sin(x1)*u", "x2 + u*x1**2"], h=["x1"]
    )
    x1, x2 = sys_.states
    u = sys_.inputs[0]
    assert sp.simplify(sys_.vector_field()[0] - (x1 * x2 + sp.sin(x1) * u)) == 0
    assert sp.simplify(sys_.G[1, 0] - x1**2) == 0
    assert sp.simplify(sys_.f[1] - x2) == 0


def test_general_vector_field_not_affine_is_refused_with_the_entry_named():
    with pytest.raises(ValueError, match=r"F\[1\].*affine"):
        ControlAffineSystem.from_strings(states=["x1", "x2"], inputs=["u"], F=["x2", "u**2 + x1"], h=["x1"])
    with pytest.raises(ValueError, match=r"F\[0\].*affine"):
        ControlAffineSystem.from_strings(states=["x1"], inputs=["u"], F=["sin(u)"], h=["x1"])


def test_multi_input_g_rows_and_params():
    sys_ = ControlAffineSystem.from_strings(
        states=["a", "b"], inputs=["u1", "u2"], f=["b", "-k*a"], g=[["1", "0"], ["0", "2"]], h=["a", "b"], params={"k": 2.0}
    )
    assert sys_.G.shape == (2, 2) and sys_.p == 2 and sys_.m == 2
    assert list(sys_.param_values().values()) == [2.0]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(states=["x"], inputs=["u"], f=["x", "x"], g=["1"], h=["x"]), "f: expected 1"),
        (dict(states=["x"], inputs=["u"], f=["x"], g=["1", "1"], h=["x"]), "g: expected 1 rows"),
        (dict(states=["x"], inputs=["u"], f=["x"], h=["x"]), "f, g"),
        (dict(states=["x"], inputs=["u"], f=["x"], g=["1"], F=["x"], h=["x"]), "F: expected either"),
        (dict(states=["x"], inputs=["u"], f=["z"], g=["1"], h=["x"]), "'z'"),
        (dict(states=["x", "x"], inputs=["u"], f=["x", "x"], g=["1", "1"], h=["x"]), "distinct"),
        (dict(states=["1x"], inputs=["u"], f=["1"], g=["1"], h=["1"]), r"states\[0\]"),
    ],
)
def test_bad_input_names_the_argument(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ControlAffineSystem.from_strings(**kwargs)


def test_strings_refused_by_the_plain_constructor_and_unknown_keywords_raise():
    with pytest.raises(ValueError, match="from_strings"):
        ControlAffineSystem(["x"], ["u"], ["x"], [[1]], ["x"])
    with pytest.raises(ValueError, match="colour"):
        ControlAffineSystem.from_strings(states=["x"], inputs=["u"], f=["x"], g=["1"], h=["x"], colour="red")
