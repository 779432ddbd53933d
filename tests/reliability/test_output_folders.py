"""Running again into an existing -o folder (issue 20): refused unless --overwrite, which replaces exactly the
earlier run's files (its manifest, torquelab._outputs); a folder torquelab did not write is never emptied."""

import json
import os
import subprocess
import sys

import pytest

from torquelab._outputs import MANIFEST, clear, read

EXP = """robot: {name: planar2}
initial: {q: [0.0, 0.0]}
controller: {name: PD, kp: 30, kd: 5}
reference: {kind: setpoint, q: [0.2, 0.1]}
duration: 0.02
"""


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "torquelab.cli.main", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=600)


@pytest.fixture
def work(tmp_path):
    (tmp_path / "e.yaml").write_text(EXP)
    (tmp_path / "c.yaml").write_text(EXP + "compare:\n  - {name: PD}\n  - {name: PDGravity}\n")
    return tmp_path


def test_a_second_run_into_the_same_folder_is_refused_then_replaces_with_overwrite(work):
    first = _cli("run", "e.yaml", "-o", "out", "--animate", "--no-plots", cwd=work)
    assert first.returncode == 0, first.stderr
    assert "animation.gif" in read(str(work / "out"))
    again = _cli("run", "e.yaml", "-o", "out", "--no-plots", cwd=work)
    assert again.returncode == 2 and "--output" in again.stderr and "--overwrite" in again.stderr
    assert len(again.stderr.strip().splitlines()) == 1
    (work / "out" / "notes.txt").write_text("mine")  # the user's own file in the folder
    over = _cli("run", "e.yaml", "-o", "out", "--no-plots", "--overwrite", cwd=work)
    assert over.returncode == 0, over.stderr
    names = set(os.listdir(work / "out"))
    assert "animation.gif" not in names  # the earlier run's stale file is gone
    assert "notes.txt" in names and (work / "out" / "notes.txt").read_text() == "mine"  # the user's is kept
    assert "notes.txt" not in read(str(work / "out"))  # and never becomes the run's


def test_a_folder_torquelab_did_not_write_is_refused_even_with_overwrite(work):
    (work / "mine").mkdir()
    (work / "mine" / "thesis.tex").write_text("x")
    out = _cli("run", "e.yaml", "-o", "mine", "--overwrite", cwd=work)
    assert out.returncode == 2 and "nothing was deleted" in out.stderr, out.stderr
    assert os.listdir(work / "mine") == ["thesis.tex"]


def test_a_forged_manifest_cannot_name_anything_outside(work):
    (work / "out").mkdir()
    (work / "victim.txt").write_text("keep")
    for forged in (["../victim.txt"], ["/etc/passwd"], [".."], "x", {"entries": 3}):
        (work / "out" / MANIFEST).write_text(json.dumps({"entries": forged} if not isinstance(forged, dict)
                                                        else forged))
        res = _cli("run", "e.yaml", "-o", "out", "--overwrite", cwd=work)
        assert res.returncode == 2 and "not a torquelab manifest" in res.stderr, res.stderr
        assert (work / "victim.txt").read_text() == "keep"
    with pytest.raises(ValueError, match="no .torquelab-files.json"):
        clear(str(work))


def test_compare_replaces_its_run_folders(work):
    assert _cli("compare", "c.yaml", "-o", "cmp", "--no-plots", cwd=work).returncode == 0
    assert set(read(str(work / "cmp"))) >= {"PD", "PDGravity", "report.html", "summary.json"}
    (work / "c.yaml").write_text(EXP + "compare:\n  - {name: PD}\n  - {name: ComputedTorque}\n")
    assert _cli("compare", "c.yaml", "-o", "cmp", "--no-plots", cwd=work).returncode == 2
    assert _cli("compare", "c.yaml", "-o", "cmp", "--no-plots", "--overwrite", cwd=work).returncode == 0
    folders = {p.name for p in (work / "cmp").iterdir() if p.is_dir()}
    assert folders == {"PD", "ComputedTorque"}  # the earlier PDGravity run is gone, not left beside


def test_two_runs_in_the_same_second_get_their_own_default_folders(work, monkeypatch):
    """Without -o each run gets a new runs/<name>-<timestamp> folder, -2 when the second is taken."""
    import argparse
    import datetime
    import types

    from torquelab.cli import cmd_run

    stamp = "20261217-000000"
    (work / "runs" / f"e-{stamp}").mkdir(parents=True)
    (work / "runs" / f"e-{stamp}" / "result.npz").write_bytes(b"x")

    class Frozen(datetime.datetime):
        @classmethod
        def now(cls, tz=None):
            return cls(2026, 12, 17, 0, 0, 0)

    monkeypatch.setattr(cmd_run, "_dt", types.SimpleNamespace(datetime=Frozen))
    monkeypatch.chdir(work)
    out, before = cmd_run.output_folder(argparse.Namespace(output=None, overwrite=False), "e")
    assert out == os.path.join("runs", f"e-{stamp}-2") and before == set()
