"""Files read by path (experiment files, URDFs, result files, system files): a pipe or a device is refused
without blocking, a file over its cap is refused before it is read, and a model too large for Pinocchio's
scratch memory is refused before it is allocated (issue 20)."""

import os
import sys
import threading
import time

import numpy as np
import pinocchio as pin
import pytest

import torquelab as tl
from torquelab.cli.main import main
from torquelab.experiment import load
from torquelab.robot._robot import MAX_JOINTS
from torquelab.robot._urdf import MAX_URDF_BYTES

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
URDF = os.path.join(ROOT, "examples", "experiments", "two_link.urdf")
BLOCKING_S = 20.0  # a call that has not returned by then is taken to block (a FIFO read waits forever)

pytestmark = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs (POSIX)")


def _returns(call):
    """What ``call()`` raised, asserting it returned at all (run on a thread: a blocking read never does)."""
    out = {}

    def target():
        try:
            call()
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            out["exc"] = exc

    worker = threading.Thread(target=target, daemon=True)
    worker.start()
    worker.join(BLOCKING_S)
    if worker.is_alive():
        # unblock the reader so the thread can end: open the FIFO for writing, then close it
        pytest.fail(f"the call blocked for {BLOCKING_S:g} s on a FIFO")
    return out.get("exc")


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "pipe.yaml"
    os.mkfifo(path)
    yield path
    # a reader stuck on the FIFO (a failed test) is freed by a writer opening it non-blocking
    try:
        fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
        os.close(fd)
    except OSError:
        pass


def test_an_experiment_file_that_is_a_fifo_is_refused_without_blocking(fifo):
    exc = _returns(lambda: load(fifo))
    assert isinstance(exc, OSError) and "regular file" in str(exc) and str(fifo) in str(exc)


def test_torquelab_run_on_a_fifo_is_one_line_exit_2(fifo, capsys):
    status = []
    assert _returns(lambda: status.append(main(["run", str(fifo), "--no-plots"]))) is None
    err = capsys.readouterr().err.strip()
    assert status == [2] and err.count("\n") == 0 and "regular file" in err


def test_a_urdf_that_is_a_fifo_is_refused_without_blocking(tmp_path):
    path = tmp_path / "pipe.urdf"
    os.mkfifo(path)
    exc = _returns(lambda: tl.robot.from_urdf(path))
    assert isinstance(exc, ValueError) and str(exc).startswith("path: ") and "regular file" in str(exc)


def test_a_result_file_that_is_a_fifo_is_refused_without_blocking(tmp_path):
    path = tmp_path / "pipe.npz"
    os.mkfifo(path)
    exc = _returns(lambda: tl.Result.load(path))
    assert isinstance(exc, ValueError) and "not a valid torquelab result file" in str(exc)


def test_a_system_file_that_is_a_fifo_is_refused_without_blocking(tmp_path, capsys):
    path = tmp_path / "pipe.yaml"
    os.mkfifo(path)
    status = []
    assert _returns(lambda: status.append(main(["linearize", str(path)]))) is None
    assert status == [2] and "regular file" in capsys.readouterr().err


def test_a_device_is_refused_not_read_forever():
    if not os.path.exists("/dev/zero"):
        pytest.skip("no /dev/zero")
    exc = _returns(lambda: load("/dev/zero"))
    assert isinstance(exc, OSError) and "regular file" in str(exc)


def test_a_huge_urdf_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / "huge.urdf"
    with open(path, "wb") as fh:
        fh.truncate(20 * 10**9)  # a sparse 20 GB file: reading it whole was the bug
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=rf"path: .*huge.urdf: expected a URDF file of at most {MAX_URDF_BYTES} "
                                         r"bytes, got 20000000000"):
        tl.robot.from_urdf(path)
    assert time.perf_counter() - t0 < 5.0


def test_a_urdf_just_under_the_cap_is_read(tmp_path):
    text = open(URDF).read()
    padded = text.replace("<robot", "<!--" + " " * (MAX_URDF_BYTES - len(text) - 20) + "-->\n<robot", 1)
    assert len(padded.encode()) <= MAX_URDF_BYTES
    path = tmp_path / "padded.urdf"
    path.write_text(padded)
    assert tl.robot.from_urdf(path).n == tl.robot.from_urdf(URDF).n


def test_an_experiment_urdf_that_is_a_fifo_names_the_field(tmp_path, capsys):
    os.mkfifo(tmp_path / "arm.urdf")
    exp = tmp_path / "exp.yaml"
    exp.write_text("robot: {urdf: arm.urdf}\ncontroller: {name: PD}\nreference: {kind: setpoint, q: 0.1}\n"
                   "duration: 0.01\n")
    status = []
    assert _returns(lambda: status.append(main(["run", str(exp), "--no-plots", "-o", str(tmp_path / "o")]))) is None
    err = capsys.readouterr().err
    assert status == [2] and "robot.urdf" in err and "regular file" in err


def _chain(n: int) -> pin.Model:
    model = pin.Model()
    parent = 0
    inertia = pin.Inertia(1.0, np.array([0.1, 0.0, 0.0]), np.eye(3) * 0.01)
    for i in range(n):
        parent = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([0.2, 0.0, 0.0])), f"j{i}")
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
    return model


def test_robot_refuses_a_model_past_max_joints_before_pinocchio_allocates():
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=rf"model: expected at most MAX_JOINTS = {MAX_JOINTS} joints .* got 2000"):
        tl.Robot(_chain(2000))
    assert time.perf_counter() - t0 < 10.0  # createData of 2,000 joints took far longer, then MemoryError
    with pytest.raises(ValueError, match=f"got {MAX_JOINTS + 1}"):
        tl.Robot(_chain(MAX_JOINTS + 1))


def test_robot_at_a_few_joints_is_still_built():
    assert tl.Robot(_chain(3)).n == 3


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX permissions")
def test_helpers_report_the_size_and_the_cap(tmp_path):
    from torquelab._io import read_regular

    path = tmp_path / "f.txt"
    path.write_bytes(b"x" * 11)
    assert read_regular(path, 11, "thing") == b"x" * 11
    with pytest.raises(ValueError, match=r"f.txt: expected a thing of at most 10 bytes, got 11"):
        read_regular(path, 10, "thing")
    with pytest.raises(IsADirectoryError):
        read_regular(tmp_path, 10, "thing")
