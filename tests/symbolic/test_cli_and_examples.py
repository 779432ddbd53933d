"""`torquelab linearize FILE`, the example script and the YAML example."""

import runpy
import sys
from pathlib import Path

import pytest

from torquelab.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
YAML_EXAMPLE = ROOT / "examples" / "nonworking_example.yaml"


def test_cli_reports_the_nonworking_example_and_writes_the_plot(tmp_path, capsys):
    out = tmp_path / "internal.png"
    assert main(["linearize", str(YAML_EXAMPLE), "--plot", str(out)]) == 0
    text = capsys.readouterr().out
    assert "relative degree r = 2" in text
    assert "x2' = -x2**2 - x2 - 1" in text
    assert "NOT minimum phase" in text
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["internal.png"]  # no temp file left behind


def test_cli_general_vector_field_and_gains_option(tmp_path, capsys):
    f = tmp_path / "sys.yaml"
    f.write_text("states: [x1, x2]\ninputs: [u]\nF: ['x2', '-sin(x1) + u']\nh: ['x1']\n")
    assert main(["linearize", str(f), "--gains", "2", "3"]) == 0
    text = capsys.readouterr().out
    assert "s**2 + 3*s + 2" in text and "minimum phase" in text


@pytest.mark.parametrize(
    "body, message",
    [
        ("states: [x1]\ninputs: [u]\nf: [\"__import__('os').system('touch HACKED')\"]\ng: ['1']\nh: ['x1']\n", "__import__"),
        ("states: [x1]\ninputs: [u]\nf: ['x1.real']\ng: ['1']\nh: ['x1']\n", "x1.real"),
        ("states: [x1]\ninputs: [u]\nF: ['u**2']\nh: ['x1']\n", "affine"),
        ("states: [x1]\ninputs: [u]\nf: ['x1']\ng: ['1']\nh: ['x1']\nextra: 1\n", "extra"),
        ("!!python/object/apply:os.system ['touch HACKED']\n", "YAML"),
    ],
)
def test_cli_refuses_bad_files_and_runs_nothing(tmp_path, capsys, monkeypatch, body, message):
    monkeypatch.chdir(tmp_path)
    f = tmp_path / "bad.yaml"
    f.write_text(body)
    assert main(["linearize", str(f)]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "HACKED").exists()


def test_example_script_runs(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["feedback_linearization.py", str(tmp_path)])
    runpy.run_path(str(ROOT / "examples" / "feedback_linearization.py"), run_name="__main__")
    text = capsys.readouterr().out
    assert "finite escape" in text
    assert (tmp_path / "nonworking_example.png").exists()


def _one_line_error(capsys, argv):
    assert main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert err.startswith("torquelab linearize: error: ") and "\n" not in err and "Traceback" not in err
    return err


def test_cli_bad_paths_give_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    assert "folder" in _one_line_error(capsys, ["linearize", str(tmp_path)])
    assert "no such file" in _one_line_error(capsys, ["linearize", str(tmp_path / "missing.yaml")])
    binary = tmp_path / "bin.yaml"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    assert "UTF-8" in _one_line_error(capsys, ["linearize", str(binary)])
    assert "not valid YAML" in _one_line_error(capsys, ["linearize", str(ROOT / "README.md")])
    unreadable = tmp_path / "secret.yaml"
    unreadable.write_text("states: [x1]\n")

    def refuse(path, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(path))

    import torquelab._io

    monkeypatch.setattr(torquelab._io, "open_regular", refuse)  # root reads any file, so the refusal is simulated
    assert "Permission denied" in _one_line_error(capsys, ["linearize", str(unreadable)])


BASE = "states: [x1, x2]\ninputs: [u]\nf: ['x1*x2', 'x2']\ng: ['0', '1']\nh: ['x1']\n"


@pytest.mark.parametrize(
    "body, field",
    [
        (BASE + "params: [a, b]\n", "params: expected a mapping"),
        (BASE + "params: {a: hello}\n", "params[a]: expected a real number"),
        (BASE + "params: {a: .nan}\n", "params[a]: expected a finite"),
        (BASE.replace("[x1, x2]", "[x1, x1]"), "states: expected distinct names"),
        (BASE.replace("'x2']", ".inf]"), "f[1]"),
        (BASE.replace("h: ['x1']", "h: ['(x1+x2+1)**200']"), "h[0]: refused token '(x1+x2+1)**200': exponent above MAX_DEGREE"),
        (BASE.replace("h: ['x1']", "h: ['" + "-" * 5000 + "x1']"), "h[0]: expected at most MAX_EXPRESSION_NODES"),
        (BASE + "gains: 3\n", "gains: expected a list"),
    ],
)
def test_cli_bad_fields_name_the_field_in_one_line(tmp_path, capsys, body, field):
    f = tmp_path / "sys.yaml"
    f.write_text(body)
    assert field in _one_line_error(capsys, ["linearize", str(f)])


def test_cli_huge_gains_and_plot_path_are_one_line_errors(tmp_path, capsys):
    err = _one_line_error(capsys, ["linearize", str(YAML_EXAMPLE), "--gains", "1e308", "1e308"])
    assert "--gains" in err and "MAX_GAIN" in err
    err = _one_line_error(capsys, ["linearize", str(YAML_EXAMPLE), "--plot", str(tmp_path / "no" / "dir.png")])
    assert "--plot" in err


def test_cli_relative_degree_three_default_gains(tmp_path, capsys):
    f = tmp_path / "chain.yaml"
    f.write_text("states: [x1, x2, x3]\ninputs: [u]\nf: [x2, x3, '0']\ng: ['0', '0', '1']\nh: [x1]\n")
    assert main(["linearize", str(f)]) == 0
    assert "poles -1, -1, -1" in capsys.readouterr().out
