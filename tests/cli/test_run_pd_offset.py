"""`torquelab run` prints the PD gravity offset prediction, and its report shows it (issue 19, item 8)."""

import re

import numpy as np
import yaml

from torquelab.cli.main import main

KP = np.array([100.0, 50.0])  # N m/rad
Q_DES = np.array([np.pi / 4, np.pi / 6])
G = 9.81  # m/s^2, planar2's gravity (along -y)
# Newton in pd_equilibrium stops at |F| ~ 1e-10 of the torque scale; the printed offset has 4 digits
PRINTED_TOL = 5e-4  # relative: half a unit in the 4th significant digit, and then some
SETTLED_TOL = 1e-3  # rad: after 4 s the PD transient (slowest pole ~ -1.3 1/s here) is below this


def planar2_gravity(q):
    """SHV's planar elbow arm, m = 1 kg, l = 1 m, lc = 0.5 m: g = (g1, g2) [N m], the torque that holds it."""
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    return np.array([(1.0 * 0.5 + 1.0 * 1.0) * G * c1 + 1.0 * 0.5 * G * c12, 1.0 * 0.5 * G * c12])


def write(tmp_path, controller):
    data = {"name": "offset", "robot": {"name": "planar2"}, "reference": {"kind": "setpoint", "q": Q_DES.tolist()},
            "controller": controller, "duration": 4.0, "control_period": 0.001}
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def vectors(line):
    return [np.array([float(x) for x in v.split(",")]) for v in re.findall(r"\[([^\]]+)\]", line)]


def test_pd_run_prints_the_offset_that_solves_kp_e_equals_minus_g(tmp_path, capsys):
    path = write(tmp_path, {"name": "PD", "kp": KP.tolist(), "kd": [20.0, 8.0]})
    assert main(["run", str(path), "-o", str(tmp_path / "out"), "--no-plots"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("PD gravity offset")]
    assert len(lines) == 1
    predicted, simulated = vectors(lines[0])
    # steady state of u = -Kp e - Kd qd against gravity: Kp e = -g(q_des + e), from the book's closed form
    residual = KP * predicted + planar2_gravity(Q_DES + predicted)
    assert np.all(np.abs(residual) <= PRINTED_TOL * np.abs(KP * predicted)), residual
    assert np.all(predicted < -0.01)  # it sags: both joints below the setpoint
    np.testing.assert_allclose(simulated, predicted, atol=SETTLED_TOL)
    page = (tmp_path / "out" / "report.html").read_text()
    assert f'<p class="note">{lines[0]}</p>' in page


def test_other_laws_print_no_offset(tmp_path, capsys):
    path = write(tmp_path, {"name": "PDGravity", "kp": KP.tolist(), "kd": [20.0, 8.0]})
    assert main(["run", str(path), "-o", str(tmp_path / "out"), "--no-plots"]) == 0
    assert "PD gravity offset" not in capsys.readouterr().out
    assert 'class="note"' not in (tmp_path / "out" / "report.html").read_text()
