"""The torquelab command as a user runs it."""

import pathlib
import subprocess
import sys

import numpy as np
import pytest

import torquelab as tl
from torquelab.cli.main import main


def test_console_script_help():
    # installed beside the interpreter that runs the tests (the venv's bin/)
    exe = pathlib.Path(sys.executable).parent / "torquelab"
    assert exe.exists(), "the torquelab console script is installed with the package"
    out = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0
    for command in ("demo", "robots", "controllers"):
        assert command in out.stdout


def test_demo_prints_the_table_and_writes_plots(tmp_path, capsys):
    assert main(["demo", "-o", str(tmp_path / "out")]) == 0
    text = capsys.readouterr().out
    rows = [line for line in text.splitlines() if line.startswith(("planar2 ", "puma560 "))]
    assert len(rows) == 4 and sum("PD+gravity" in r for r in rows) == 2
    for name in ("planar2", "puma560"):
        assert (tmp_path / "out" / f"{name}_joint_angles.png").stat().st_size > 10_000
        pd = tl.Result.load(tmp_path / "out" / f"{name}_PD.npz")
        pdg = tl.Result.load(tmp_path / "out" / f"{name}_PD_gravity.npz")
        # PD leaves an offset that gravity compensation removes
        assert np.abs(pd.final_error).max() > 100 * np.abs(pdg.final_error).max()
    assert (tmp_path / "out" / "summary.txt").read_text().strip() in text


def test_demo_default_folder_is_named_and_under_cwd(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["demo"]) == 0
    (folder,) = [p for p in tmp_path.iterdir() if p.name.startswith("torquelab-demo-")]
    assert str(folder) in capsys.readouterr().out


def test_robots_and_controllers_listings(capsys):
    assert main(["robots"]) == 0
    listing = capsys.readouterr().out
    assert all(name in listing for name in tl.robots.names())
    assert main(["controllers"]) == 0
    laws = capsys.readouterr().out
    assert all(name in laws for name in tl.control.available())


def test_bad_robot_name_is_a_clear_error(capsys):
    assert main(["robots", "nope"]) == 2
    assert "name: expected one of" in capsys.readouterr().err


def test_no_command_prints_help(capsys):
    assert main([]) == 2
    assert "usage: torquelab" in capsys.readouterr().out


def test_unknown_command_exits_with_usage():
    with pytest.raises(SystemExit) as exc:
        main(["fly"])
    assert exc.value.code == 2


def test_docs_controller_page_is_generated_from_the_code(capsys):
    """docs/controllers.md lists exactly the laws torquelab.control has (regenerate with
    ``torquelab controllers --markdown > docs/controllers.md``)."""
    assert main(["controllers", "--markdown"]) == 0
    page = pathlib.Path(__file__).resolve().parents[2] / "docs" / "controllers.md"
    assert page.read_text() == capsys.readouterr().out


def test_properties_command_reports_the_four_properties(capsys):
    assert main(["properties", "puma560", "--samples", "3"]) == 0
    text = capsys.readouterr().out
    for prop in ("skew symmetry", "passivity", "linearity in the parameters", "inertia bounds"):
        assert prop in text
    assert text.count(": holds") == 4
