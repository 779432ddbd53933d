"""A name that becomes a path (a compare label, an experiment's name) is one plain component (issue 20).

A compare label of ``..`` wrote that run's files into the parent of ``-o``,
one of ``.`` into the comparison's folder (its page then overwrote the run's
report). Such names are refused in one line with exit 2 before anything
runs; labels that would share a folder get distinct ones; nothing is written
outside the chosen output folder.
"""

import os
import subprocess
import sys

import pytest

from torquelab._validation import MAX_NAME, check_plain_name

BASE = """robot: {name: planar2}
initial: {q: [0.0, 0.0]}
controller: {name: PDGravity}
reference: {kind: setpoint, q: [0.2, 0.1]}
duration: 0.02
"""


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "torquelab.cli.main", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=600)


def _tree(root):
    return sorted(os.path.relpath(os.path.join(d, f), root) for d, _, files in os.walk(root) for f in files)


@pytest.mark.parametrize("label", ["..", ".", "a/b", "../../x", "a\\b", "", " x", "x\n", "y" * (MAX_NAME + 1)])
def test_a_compare_label_that_is_a_path_is_refused(tmp_path, label):
    work = tmp_path / "work"
    work.mkdir()
    (work / "c.yaml").write_text(BASE + f"compare:\n  - {{name: PD, label: {label!r}}}\n  - {{name: PDGravity}}\n")
    before = _tree(tmp_path)
    out = _cli("compare", "c.yaml", "-o", "out", cwd=work)
    assert out.returncode == 2, out.stdout + out.stderr
    assert "label: expected a plain name" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert "Traceback" not in out.stderr
    assert _tree(tmp_path) == before  # nothing written anywhere


@pytest.mark.parametrize("name", ["..", "../escape", "/abs"])
def test_an_experiment_name_that_is_a_path_is_refused(tmp_path, name):
    (tmp_path / "e.yaml").write_text(BASE + f"name: {name!r}\n")
    out = _cli("run", "e.yaml", "-o", "out", cwd=tmp_path)
    assert out.returncode == 2 and "name: expected a plain name" in out.stderr, out.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_labels_that_would_share_a_folder_get_their_own(tmp_path):
    (tmp_path / "c.yaml").write_text(BASE + "compare:\n  - {name: PD, label: 'fast law'}\n"
                                              "  - {name: PDGravity, label: 'fast_law'}\n")
    out = _cli("compare", "c.yaml", "-o", "out", "--no-plots", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    folders = sorted(p.name for p in (tmp_path / "out").iterdir() if p.is_dir())
    assert len(folders) == 2 and folders[0] != folders[1], folders
    assert all(p.startswith(str(tmp_path / "out")) for p in map(str, (tmp_path / "out").rglob("*")))
    assert sorted(os.listdir(tmp_path)) == ["c.yaml", "out"]


def test_plain_names_pass():
    for ok in ("PD", "PD + gravity", "computed-torque_2", "Ünïcode", "x" * MAX_NAME):
        assert check_plain_name(ok, "label") == ok
    with pytest.raises(ValueError, match="label: expected a name"):
        check_plain_name(3, "label")
