"""Bad input to the real ``torquelab`` command: one line on stderr, exit status 2, no traceback.

Issue 8, section 6: ``demo -o FILE`` and ``demo -o READ_ONLY_DIR`` gave
tracebacks with exit status 1. Every command's user errors (ValueError,
OSError) are reported by ``cli.main`` as ``torquelab <cmd>: error: <message>``.
"""

import os
import pathlib
import subprocess
import sys

import pytest

from torquelab.cli import cmd_robots
from torquelab.cli.main import error_message, main

EXE = pathlib.Path(sys.executable).parent / "torquelab"  # the installed console script

# Importing torquelab takes about a second; a command that fails on its
# arguments does so before any simulation.
RUN_TIMEOUT_S = 120


def run(*args, cwd):
    return subprocess.run([str(EXE), *args], capture_output=True, text=True, timeout=RUN_TIMEOUT_S, cwd=cwd)


def assert_one_line_error(out, command, *needles):
    assert out.returncode == 2, (out.returncode, out.stderr)
    assert "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert lines[0].startswith(f"torquelab {command}: error: "), lines[0]
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


@pytest.fixture
def workdir(tmp_path):
    (tmp_path / "afile").write_text("not a folder\n")
    (tmp_path / "bad_params.yaml").write_text(
        'states: [x1, x2]\ninputs: [u]\nf: ["x2", "-x1"]\ng: ["0", "1"]\nh: ["x1"]\nparams: [a, b]\n'
    )
    return tmp_path


BAD_INPUTS = [
    (["demo", "-o", "afile"], ["--output", "'afile'", "is a file"]),
    (["demo", "-o", "afile/sub"], ["afile/sub", "Not a directory"]),
    (["demo", "--output", "afile/sub/deeper"], ["afile/sub/deeper", "Not a directory"]),
    (["linearize", "missing.yaml"], ["missing.yaml: no such file"]),
    (["linearize", "."], [".: expected a YAML file, got a folder"]),
    (["linearize", "bad_params.yaml"], ["params"]),
    (["robots", "nope"], ["name: expected one of"]),
    (["properties", "nope"], ["name: expected one of"]),
]


@pytest.mark.parametrize("args, needles", BAD_INPUTS, ids=[" ".join(a) for a, _ in BAD_INPUTS])
def test_bad_input_is_one_line_and_exit_2(workdir, args, needles):
    out = run(*args, cwd=workdir)
    assert_one_line_error(out, args[0], *needles)
    assert out.stdout == ""  # nothing ran before the error
    assert sorted(p.name for p in workdir.iterdir()) == ["afile", "bad_params.yaml"]


def test_demo_into_a_read_only_folder(tmp_path, monkeypatch, capsys):
    # As root every folder is writable, so the check is exercised through
    # os.access (what the command asks); a non-root run also tries the real thing.
    ro = tmp_path / "ro"
    ro.mkdir()
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False if os.fspath(p) == str(ro) else real_access(p, mode, **kw))
    assert main(["demo", "-o", str(ro)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    (line,) = captured.err.strip().splitlines()
    assert line == f"torquelab demo: error: {ro}: cannot write into the --output folder (Permission denied)"
    assert list(ro.iterdir()) == []


def test_every_command_reports_os_errors_in_one_line(monkeypatch, capsys):
    def fails(args):
        raise PermissionError(13, "Permission denied", "/some/where.npz")

    monkeypatch.setattr(cmd_robots, "run", fails)
    assert main(["robots"]) == 2
    assert capsys.readouterr().err == "torquelab robots: error: /some/where.npz: Permission denied\n"


def test_a_multi_line_message_is_one_line(monkeypatch, capsys):
    def fails(args):
        raise ValueError("first line\nsecond line")

    monkeypatch.setattr(cmd_robots, "run", fails)
    assert main(["robots"]) == 2
    assert capsys.readouterr().err == "torquelab robots: error: first line second line\n"


def test_a_bug_keeps_its_traceback(monkeypatch):
    # only user errors are turned into messages: a bug in torquelab must show
    def bug(args):
        raise KeyError("internal")

    monkeypatch.setattr(cmd_robots, "run", bug)
    with pytest.raises(KeyError):
        main(["robots"])


def test_error_message_forms():
    assert error_message(FileNotFoundError(2, "No such file or directory", "x.yaml")) == "x.yaml: No such file or directory"
    assert error_message(OSError("plain")) == "plain"
    assert error_message(ValueError()) == "ValueError"
    assert error_message(OSError(18, "Invalid cross-device link", "a", None, "b")) == "a: Invalid cross-device link (and b)"
