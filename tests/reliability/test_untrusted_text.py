"""Text from a user (experiment files, --set values, system files, expressions): keys that are not text
and integers longer than Python converts are one-line errors naming the field (issue 20)."""

import os

import pytest
import sympy as sp

from torquelab.cli.main import main
from torquelab.experiment import ExperimentError, load
from torquelab.experiment._yaml import MAX_INT_DIGITS
from torquelab.symbolic import parse_expression

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BASE = os.path.join(ROOT, "examples", "experiments", "planar2_pd.yaml")
LONG = "7" * 5000


def _one_line(capsys, argv):
    status = main(argv)
    err = capsys.readouterr().err.strip()
    assert status == 2 and err.count("\n") == 0 and "Traceback" not in err, err
    return err


def test_a_top_level_integer_key_names_itself(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("1: x\n")
    with pytest.raises(ExperimentError, match=r"bad.yaml: 1: expected a field name \(text\) at the top level, "
                                              r"got int 1 \(expected one of: name,"):
        load(path)
    _one_line(capsys, ["run", str(path), "--no-plots"])


def test_a_5000_digit_seed_names_the_key_and_line(tmp_path, capsys):
    path = tmp_path / "seed.yaml"
    path.write_text(open(BASE).read() + f"seed: {LONG}\n")
    with pytest.raises(ValueError, match=rf"line \d+, column \d+: seed: expected an integer of at most "
                                         rf"MAX_INT_DIGITS = {MAX_INT_DIGITS} digits, got one of 5000"):
        load(path)
    assert "seed:" in _one_line(capsys, ["run", str(path), "--no-plots"])


def test_a_5000_digit_integer_in_a_list_names_its_index(tmp_path):
    path = tmp_path / "list.yaml"
    path.write_text(open(BASE).read().replace("q: [0.0, 0.0]", f"q: [0.0, {LONG}]", 1))
    with pytest.raises(ValueError, match=r"q\[1\]: expected an integer of at most MAX_INT_DIGITS"):
        load(path)


def test_a_5000_digit_set_value_is_refused(capsys):
    err = _one_line(capsys, ["run", BASE, "--no-plots", "--set", f"seed={LONG}"])
    assert "--set seed" in err and "MAX_INT_DIGITS" in err


def test_an_integer_at_the_digit_limit_still_loads(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text(open(BASE).read() + f"seed: {'1' * MAX_INT_DIGITS}\n")
    ex, _ = load(path)
    assert ex.seed == int("1" * MAX_INT_DIGITS)


@pytest.mark.parametrize("text", ["1" * 5000, "x + " + "9" * 5000, "x*1" + "0" * 2000])
def test_parse_expression_refuses_a_long_literal_naming_the_field(text):
    x = sp.Symbol("x")
    with pytest.raises(ValueError, match=r"^f\[0\]: numbers are limited to MAX_CONSTANT_BITS = 4096 bits \(about "
                                         r"\d+ digits\), got a literal of \d+ digits$"):
        parse_expression(text, {"x": x}, name="f[0]")


def test_parse_expression_keeps_names_with_digits_and_large_numbers():
    x1 = sp.Symbol("x1")
    assert parse_expression("x1 + " + "9" * 1000, {"x1": x1}) == x1 + int("9" * 1000)


def test_a_system_file_with_a_5000_digit_parameter_names_it(tmp_path, capsys):
    path = tmp_path / "sys.yaml"
    path.write_text(f'states: [x1]\ninputs: [u]\nf: ["-a*x1"]\ng: ["1"]\nh: ["x1"]\nparams: {{a: {LONG}}}\n')
    assert "a: expected an integer of at most MAX_INT_DIGITS" in _one_line(capsys, ["linearize", str(path)])
