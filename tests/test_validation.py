"""The boundary checks every public function relies on."""

import numpy as np
import pytest

from torquelab._validation import UnknownArgumentError, check_finite_scalar, check_gain, check_vector, strict_kwargs


@pytest.mark.parametrize("value", ["1.0", b"1", True, [1.0], np.ones(2), None, float("nan"), float("inf")])
def test_scalar_check_refuses_what_is_not_a_finite_real(value):
    with pytest.raises(ValueError, match="^t: expected"):
        check_finite_scalar(value, "t")


def test_scalar_check_accepts_numpy_scalars_and_zero_d_arrays():
    assert check_finite_scalar(np.float32(2.5), "t") == 2.5
    assert check_finite_scalar(np.array(3.0), "t") == 3.0
    with pytest.raises(ValueError, match="> 0"):
        check_finite_scalar(0.0, "t", positive=True)


def test_vector_check_names_shape_and_values():
    with pytest.raises(ValueError, match=r"^q: expected shape \(3,\), got shape \(2, 2\)$"):
        check_vector(np.zeros((2, 2)), "q", 3)
    with pytest.raises(ValueError, match="^q: expected a vector"):
        check_vector(["a", "b"], "q", 2)
    assert check_vector(1.5, "q", 1).shape == (1,)
    assert check_vector([1, 2], "q", 2).dtype == np.float64


def test_gain_check_broadcasts_scalars_only():
    np.testing.assert_array_equal(check_gain(2.0, "kp", 3), [2.0, 2.0, 2.0])
    with pytest.raises(ValueError, match=r"kp: expected shape \(3,\)"):
        check_gain([1.0, 2.0], "kp", 3)
    with pytest.raises(ValueError, match="kp: expected every entry > 0"):
        check_gain(0.0, "kp", 3)


def test_unknown_keyword_is_a_value_error_listing_what_is_accepted():
    @strict_kwargs
    def f(a, *, b=1):
        return a + b

    assert f(1, b=2) == 3
    with pytest.raises(UnknownArgumentError, match=r"unknown keyword argument\(s\) \['c'\]; expected some of \['a', 'b'\]") as exc:
        f(1, c=2)
    assert isinstance(exc.value, ValueError) and isinstance(exc.value, TypeError)


def test_checked_arrays_are_copies_and_refuse_booleans():
    import torquelab as tl

    kp = np.array([10.0, 10.0])
    law = tl.control.PD(kp, kp)
    kp[0] = 1000.0  # the caller's array stays writable and the law stays as built
    np.testing.assert_array_equal(law.kp, [10.0, 10.0])
    with pytest.raises(ValueError):
        law.kp[0] = 1.0
    ct = tl.control.ComputedTorque(tl.robots.load("planar2"), kp, kp)
    kp[1] = 5.0
    assert ct is not None and kp[1] == 5.0
    with pytest.raises(ValueError, match="q: expected"):
        check_vector([True, False], "q", 2)
    with pytest.raises(ValueError, match="q: expected"):
        check_vector([1j, 2.0], "q", 2)
