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
