"""The README's promises: two commands, the first script runs, CI runs the test command."""

import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_exactly_two_commands_install_and_run_an_experiment_and_tests():
    shell = blocks("sh")
    assert len(shell) == 2
    first, tests = (b.strip() for b in shell)
    assert "\n" not in first and "\n" not in tests
    match = re.fullmatch(r"python3 -m venv \.venv && \.venv/bin/pip install \. && \.venv/bin/torquelab run (\S+\.yaml)",
                         first)
    assert match, first
    assert (ROOT / match.group(1)).is_file()  # a gallery file, which tests/cli/test_run_commands.py runs
    assert "'.[test]'" in tests and tests.endswith("pytest")


def test_the_readme_opens_with_what_torquelab_is():
    intro = README.split("```")[0]
    assert "torquelab is a Python library" in intro


def test_every_gallery_experiment_is_referenced():
    for path in sorted((ROOT / "examples" / "experiments").glob("*.yaml")):
        assert f"examples/experiments/{path.name}" in README, path.name


def test_ci_runs_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text()
    assert blocks("sh")[1].strip() in ci.splitlines()


def test_first_script_runs_and_prints_what_it_says(tmp_path):
    (code,) = blocks("python")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith("True reached t = 2 s")
    assert lines[1] == "True"
