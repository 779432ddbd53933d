"""A law of one's own, named in an experiment: an installed package's entry point, or module:Class.

The package is a folder on PYTHONPATH with a ``*.dist-info/entry_points.txt`` (what pip writes for an
installed package: importlib.metadata finds it the same way); module:Class is a file beside the experiment
or a module on the path. Each drives the real command in a subprocess: run (on the compiled loop), compare
and sweep (whose workers import the law too), and the files they write rerun the run bit for bit.
"""

import json
import os
import sys

import pandas as pd
import pytest
import yaml

import torquelab as tl

from cli_helpers import assert_same_run, cli

# a CompiledLaw (its step is numba, the compiled loop runs it) and a plain Python Controller
LAWS_SOURCE = '''
"""Laws of the user's own (test file)."""
import numba
import numpy as np

import torquelab as tl
from torquelab.robot.compiled import bias, scratch

IMPORTS = []  # one entry per import of this module in a process


@numba.njit(cache=True)
def sliding_step(t, q, qd, ref, z, p, K, u, z_out):
    lam, gain, phi = p
    s = scratch(K)[0]
    bias(K, q, qd, u)
    for j in range(q.shape[0]):
        s[j] = (qd[j] - ref[1, j]) + lam[j] * (q[j] - ref[0, j])
        x = s[j] / phi[0]
        u[j] -= gain[j] * (x if abs(x) < 1.0 else (1.0 if x > 0 else -1.0))


class SlidingMode(tl.control.CompiledLaw):
    """u = h(q, qd) - K sat(s / phi), s = edot + lambda e."""

    step = sliding_step

    def __init__(self, model, lam, gain, phi):
        self.model, self.n = model, model.n
        self.lam = np.full(model.n, float(lam))
        self.gain = np.ascontiguousarray(np.broadcast_to(gain, (model.n,)), dtype=float)
        self.phi = np.array([float(phi)])

    def parameters(self, n):
        return (self.lam, self.gain, self.phi)


class PlainPD(tl.control.Controller):
    """u = -kp e - kd edot, in Python."""

    def __init__(self, kp, kd):
        self.kp, self.kd = float(kp), float(kd)

    def controller(self, t, q, qd, ref, z):
        return -self.kp * (q - ref.q) - self.kd * (qd - ref.qd), np.zeros(0)


IMPORTS.append(__name__)
NotALaw = 3
'''

BASE = {"robot": {"name": "planar2"}, "initial": {"q": [0.0, 0.0]},
        "reference": {"kind": "quintic", "q_end": [0.5, 0.3], "duration": 0.2}, "duration": 0.25}
SLIDING = {"lam": 20.0, "gain": [300.0, 100.0], "phi": 0.05}


@pytest.fixture()
def package(tmp_path):
    """A folder with the package tl_user_laws and its dist-info, as pip would install it; returns PYTHONPATH."""
    site = tmp_path / "site"
    (site / "tl_user_laws").mkdir(parents=True)
    (site / "tl_user_laws" / "__init__.py").write_text(LAWS_SOURCE)
    info = site / "tl_user_laws-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: tl-user-laws\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[torquelab.controllers]\nSlidingMode = tl_user_laws:SlidingMode\n"
                                           "BrokenLaw = tl_user_laws:NotALaw\n")
    return os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")])


def _write(path, data):
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_a_law_from_an_installed_package_runs_on_the_compiled_loop(package, tmp_path):
    env = {"PYTHONPATH": package}
    exp = _write(tmp_path / "exp.yaml", {**BASE, "controller": {"name": "SlidingMode", **SLIDING}})
    out = tmp_path / "out"
    cli("run", exp, "-o", out, "--no-plots", env=env)
    res = tl.Result.load(out / "result.npz")
    assert res.success and res.path == "fast" and res.rms_error.max() < 0.05
    again = tmp_path / "again"
    cli("run", out / "experiment.yaml", "-o", again, "--no-plots", env=env)
    assert_same_run(out, again)
    # the listing names it, from the package's metadata
    listing = cli("controllers", env=env).stdout
    assert "SlidingMode" in listing and "tl_user_laws:SlidingMode" in listing
    # an entry point that is not a law's class: one line, exit 2
    bad = _write(tmp_path / "bad.yaml", {**BASE, "controller": {"name": "BrokenLaw"}})
    err = cli("run", bad, "-o", tmp_path / "b", env=env, expect=2).stderr.strip()
    assert "\n" not in err and "controller.name: 'BrokenLaw' is not a class of control law (got int)" in err, err
    # without the package, the name is unknown, and the message says how to name one's own law
    err = cli("run", exp, "-o", tmp_path / "c", expect=2).stderr.strip()
    assert "controller.name: no control law 'SlidingMode'" in err and "module:Class" in err, err


def test_module_class_beside_the_experiment_runs_compares_and_sweeps(tmp_path):
    here = tmp_path / "project"
    here.mkdir()
    (here / "my_laws.py").write_text(LAWS_SOURCE)
    exp = _write(here / "exp.yaml", {**BASE, "controller": {"name": "my_laws:SlidingMode", **SLIDING}})
    elsewhere = tmp_path / "elsewhere"  # run from another folder: the file is found beside the experiment
    elsewhere.mkdir()
    out = tmp_path / "out"
    cli("run", exp, "-o", out, "--no-plots", cwd=elsewhere)
    res = tl.Result.load(out / "result.npz")
    assert res.success and res.path == "fast"
    # the run's folder has a copy of the file: its experiment.yaml reruns the run, bit for bit, anywhere
    assert (out / "my_laws.py").read_text() == LAWS_SOURCE
    again = tmp_path / "again"
    cli("run", out / "experiment.yaml", "-o", again, "--no-plots", cwd=elsewhere)
    assert_same_run(out, again)

    # compare: the user's law beside a built-in one, each folder reruns its run
    cmp = tmp_path / "cmp"
    data = yaml.safe_load(exp.read_text())
    data["compare"] = [{"name": "my_laws:SlidingMode", **SLIDING}, {"name": "PDGravity"}]
    both = _write(here / "both.yaml", data)
    cli("compare", both, "-o", cmp, "--no-plots", cwd=elsewhere)
    summary = json.loads((cmp / "summary.json").read_text())
    assert [r["controller"] for r in summary["runs"]] == ["my_laws:SlidingMode", "PDGravity"]
    first = cmp / summary["runs"][0]["folder"]
    assert_same_run(out, first)
    cli("compare", cmp / "experiment.yaml", "-o", tmp_path / "cmp2", "--no-plots", cwd=elsewhere)
    for r in summary["runs"]:
        assert_same_run(cmp / r["folder"], tmp_path / "cmp2" / r["folder"])

    # sweep on two worker processes: each imports the module itself
    data = yaml.safe_load(exp.read_text())
    data["sweep"] = {"grid": {"controller.phi": [0.02, 0.05, 0.1]}, "metrics": ["rms_error"]}
    sweep_file = _write(here / "sweep.yaml", data)
    sw = tmp_path / "sw"
    cli("sweep", sweep_file, "-o", sw, "--workers", "2", "--no-report", cwd=elsewhere)
    table = pd.read_parquet(sw / "results.parquet")
    assert list(table["status"]) == ["ok"] * 3, table[["status", "message"]]
    row = table[table["controller.phi"] == 0.05].iloc[0]
    assert row["rms_error"] == pytest.approx(res.rms_error.max(), rel=1e-12)


def test_module_class_on_the_python_path_and_its_errors(package, tmp_path):
    env = {"PYTHONPATH": package}
    exp = _write(tmp_path / "exp.yaml", {**BASE, "controller": {"name": "tl_user_laws:PlainPD", "kp": 200.0,
                                                                "kd": 30.0}})
    out = tmp_path / "out"
    cli("run", exp, "-o", out, "--no-plots", env=env)
    res = tl.Result.load(out / "result.npz")
    assert res.success and res.path == "general"  # a plain Controller: the general loop
    cases = [
        ("tl_user_laws:Missing", "controller.name: the module 'tl_user_laws'", "has no 'Missing'"),
        ("tl_user_laws:NotALaw", "controller.name: 'tl_user_laws:NotALaw' is not a class of control law (got int)", ""),
        ("no_such_module:Law", "controller.name: no module 'no_such_module' on the Python path", ""),
        ("bad name:Law", "controller.name: expected module:Class", ""),
        ("tl_user_laws:PlainPD", "controller.gain: neither a field of the controller block", "nor a parameter of "
         "tl_user_laws:PlainPD (kp, kd)"),
    ]
    for name, *expected in cases:
        block = {"name": name, "gain": 1.0} if name.endswith("PlainPD") else {"name": name}
        bad = _write(tmp_path / "bad.yaml", {**BASE, "controller": block})
        err = cli("run", bad, "-o", tmp_path / "b", env=env, expect=2).stderr.strip()
        assert "\n" not in err and all(e in err for e in expected), (name, err)
    # a module that raises while it is imported: its error, in one line
    (tmp_path / "raising.py").write_text("raise RuntimeError('no robot today')\n")
    bad = _write(tmp_path / "bad.yaml", {**BASE, "controller": {"name": "raising:Law"}})
    err = cli("run", bad, "-o", tmp_path / "b", expect=2).stderr.strip()
    assert "\n" not in err and "importing 'raising:Law'" in err and "RuntimeError: no robot today" in err, err


def test_a_built_in_name_imports_nothing(tmp_path):
    """Only a name of the user's imports the user's code: an experiment naming PD imports no module beside it."""
    (tmp_path / "PD.py").write_text("raise RuntimeError('imported')\n")
    exp = _write(tmp_path / "exp.yaml", {**BASE, "controller": {"name": "PD"}})
    assert "PD.py" not in cli("run", exp, "-o", tmp_path / "out", "--no-plots").stderr
    code = ("import sys, torquelab.experiment as e; e.load(sys.argv[1]); "
            "print(sorted(m for m in sys.modules if m.startswith(('tl_user_laws', 'my_laws', 'PD'))))")
    import subprocess

    got = subprocess.run([sys.executable, "-c", code, str(exp)], capture_output=True, text=True, timeout=300)
    assert got.returncode == 0 and got.stdout.strip() == "[]", got.stderr
