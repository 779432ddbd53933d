"""Every simulation loop is bounded and stoppable (issue 20).

``substeps`` is capped (torquelab.sim.MAX_SUBSTEPS) wherever it is accepted, a
law whose attribute was replaced after construction is named at the run's
start, and every sampled run goes in pieces of at most ``_PIECE_STEPS`` RK4
steps, so Ctrl-C lands within about a second of wall time even on the
compiled loop; a run in pieces is the run in one, bit for bit.
"""

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import torquelab as tl
from torquelab.sim import MAX_SUBSTEPS, _fast


@pytest.fixture(scope="module")
def pendulum():
    return tl.robots.load("pendulum")


def test_substeps_are_capped_everywhere(pendulum, tmp_path):
    law, ref = tl.control.PD(10.0, 1.0), tl.trajectory.Setpoint([0.1])
    with pytest.raises(ValueError, match=f"substeps: expected an int <= {MAX_SUBSTEPS}, got 1000000000"):
        tl.simulate(pendulum, law, ref, t_final=0.01, q0=[0.0], substeps=10**9)
    with pytest.raises(ValueError, match=f"substeps: expected an int <= {MAX_SUBSTEPS}"):
        tl.sim.simulate_batch(pendulum, law, ref, q0s=np.zeros((2, 1)), t_final=0.01, substeps=10**9)
    assert tl.simulate(pendulum, law, ref, t_final=0.002, q0=[0.0], substeps=MAX_SUBSTEPS).success
    # an experiment file: one line naming the field, exit 2
    exp = tmp_path / "e.yaml"
    exp.write_text("robot: pendulum\ncontroller: {name: PD, kp: 10, kd: 1}\nreference: {kind: setpoint, q: [0.1]}\n"
                   "duration: 0.01\nintegrator: {substeps: 1000000000}\n")
    out = subprocess.run([sys.executable, "-m", "torquelab.cli.main", "run", str(exp), "-o", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 2 and "substeps" in out.stderr and "Traceback" not in out.stderr, out.stderr


def test_a_run_in_pieces_is_the_run_in_one(pendulum, monkeypatch):
    law, ref = tl.control.PID(10.0, 1.0, 2.0), tl.trajectory.Sinusoid([0.3], [0.7], [0.1], [0.0])
    whole = tl.simulate(pendulum, law, ref, t_final=0.5, q0=[0.0], substeps=3)
    calls = []
    loop_for = __import__("torquelab.sim._compiled_loop", fromlist=["loop_for"]).loop_for

    def counting(sig, args):
        loop = loop_for(sig, args)

        def run(*a):
            calls.append(a[-4:-2])  # (k_start, k_end)
            return loop(*a)
        return run

    monkeypatch.setattr(_fast, "_PIECE_STEPS", 30)  # 10 samples of 3 substeps a piece
    monkeypatch.setattr("torquelab.sim._compiled_loop.loop_for", counting)
    pieces = tl.simulate(pendulum, law, ref, t_final=0.5, q0=[0.0], substeps=3)
    assert pieces.path == whole.path == "fast" and len(calls) == 51 and calls[1] == (10, 20)
    for name in ("q", "qd", "u", "z"):
        np.testing.assert_array_equal(getattr(pieces, name), getattr(whole, name))


def test_a_replaced_gain_is_named_at_the_start(pendulum):
    law = tl.control.PD(kp=[1.0], kd=[1.0])
    law.kd = np.ones(3)
    with pytest.raises(ValueError, match=r"controller: PD.compiled\(1\): kd: expected a finite gain per joint .* "
                                         r"got shape \(3,\) \(was it replaced after construction\?\)"):
        tl.simulate(pendulum, law, tl.trajectory.Setpoint([0.1]), t_final=0.01, q0=[0.0])


@pytest.mark.parametrize("batch", [False, True])
def test_ctrl_c_stops_a_long_compiled_run_within_seconds(batch):
    """A run of ~10^10 RK4 steps (hours), interrupted: KeyboardInterrupt within a few seconds, not at its end."""
    script = textwrap.dedent(f"""
        import numpy as np, torquelab as tl
        robot = tl.robots.load("pendulum")
        law, ref = tl.control.PD(10.0, 1.0), tl.trajectory.Setpoint([0.1])
        def go(t_final, substeps):
            if {batch}:
                return tl.sim.simulate_batch(robot, law, ref, q0s=np.zeros((1, 1)), t_final=t_final, substeps=substeps,
                                             keep="metrics")
            return tl.simulate(robot, law, ref, t_final=t_final, q0=[0.0], substeps=substeps)
        go(0.01, 2)  # compiled (or loaded from the cache) before the signal
        print("ready", flush=True)
        go(1000.0, 10000)
        print("finished", flush=True)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(1.0)
        os.kill(proc.pid, signal.SIGINT)
        start = time.monotonic()
        _, err = proc.communicate(timeout=60)
        waited = time.monotonic() - start
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode != 0 and "KeyboardInterrupt" in err, err[-2000:]
    assert waited < 30  # a piece is ~0.1-0.5 s here; 30 s leaves room for a loaded CI machine, not for hours


def test_a_stalled_continuous_run_gives_up_early_saying_why():
    """Links of 1e-12 kg: the solver's steps are ~1e-13 s. It gives up after ~2e4 evaluations (seconds) with the
    projection, not after its 2e6-evaluation budget (minutes)."""
    links = [dict(a=1.0, mass=1e-12, com=[-0.5, 0, 0], inertia=np.eye(3) * 1e-13) for _ in range(2)]
    robot = tl.robot.from_dh(links)
    res = tl.simulate(robot, tl.control.PD(10.0, 1.0), tl.trajectory.Setpoint([0.1, 0.1]), t_final=1.0,
                      q0=[0.0, 0.0], control_period=None)
    assert res.status == 4 and not res.success and res.nfev <= 21_000
    assert "at its pace so far the solver would need" in res.message and "max_evaluations = 2000000" in res.message
    # a run that keeps its pace is not cut short
    ok = tl.simulate(tl.robots.load("planar2"), tl.control.PD(10.0, 1.0), tl.trajectory.Setpoint([0.1, 0.1]),
                     t_final=1.0, q0=[0.0, 0.0], control_period=None)
    assert ok.success
