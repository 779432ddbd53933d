"""Sizes are checked from the shapes before anything large is allocated (issue 20): the sensor-noise
tables of an experiment, a result file's arrays, a via-point trajectory, symbolic.simulate's samples.
Each test measures the peak with tracemalloc (NumPy reports its allocations to it), so a check that
came after the allocation fails here."""

import io
import json
import os
import tracemalloc
import zipfile

import numpy as np
import pytest

import torquelab as tl
from torquelab._budget import RUN_BYTES
from torquelab.control.combinators import Measured
from torquelab.experiment import ExperimentError, build, load
from torquelab.sim._load import MAX_EXPANSION, MAX_RESULT_BYTES
from torquelab.trajectory._piecewise import MAX_SEGMENTS

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
NOISY = os.path.join(ROOT, "examples", "experiments", "planar2_mismatch_disturbance_noise.yaml")
PEAK_BYTES = 64 * 2**20  # what a refused request may allocate at most: a fraction of what it asked for


def _peak(call):
    """(exception raised, tracemalloc peak in bytes) of ``call()``."""
    tracemalloc.start()
    try:
        call()
    except (ValueError, OSError) as exc:
        raised = exc
    else:
        raised = None
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return raised, peak


def test_the_simulators_log_budget_is_the_one_budget():
    from torquelab.sim import _simulate

    # _budget.RUN_BYTES is written for the parts outside the simulator; they must agree with it
    assert RUN_BYTES == _simulate._MAX_LOG_BYTES == MAX_RESULT_BYTES


@pytest.mark.parametrize("duration", ["1e6", "1e300"])
def test_noise_tables_are_checked_with_the_log_before_they_are_drawn(duration):
    exc, peak = _peak(lambda: build(load(NOISY, [f"duration={duration}"])[0]))
    assert isinstance(exc, ExperimentError), exc
    text = str(exc)
    assert "duration:" in text and "control_period" in text and "sensor-noise" in text and "at most 4 GiB" in text
    assert peak < PEAK_BYTES, f"{peak / 2**20:.0f} MiB allocated before the refusal"


def test_noise_at_a_normal_duration_still_builds_and_is_the_seeds_stream():
    built = build(load(NOISY, ["duration=0.05"])[0])
    measured = built.controller.inner if not isinstance(built.controller, Measured) else built.controller
    assert isinstance(measured, Measured)
    rng = np.random.default_rng([7, 2])  # the file's seed, STREAM_NOISE
    samples = measured._nq.shape[0]
    n = measured._nq.shape[1]
    # drawn in place, the tables are the same numbers as drawing (samples, n) at once
    np.testing.assert_array_equal(measured._nq, rng.standard_normal((samples, n)) * 1e-4)
    np.testing.assert_array_equal(measured._nqd, rng.standard_normal((samples, n)) * 1e-3)


def test_measured_itself_refuses_tables_over_the_budget():
    law = tl.control.PD([10.0, 10.0], [1.0, 1.0])
    exc, peak = _peak(lambda: Measured(law, 1e-3, 10**9, np.ones(2), np.ones(2), None, np.random.default_rng(0)))
    assert isinstance(exc, ValueError) and str(exc).startswith("samples: 1000000000 samples of sensor noise")
    assert peak < PEAK_BYTES


# ------------------------------------------------------------------ result files
def _npy_zeros_header(shape) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False, "shape": shape})
    return buf.getvalue()


def _bomb(path, K: int, compression=zipfile.ZIP_DEFLATED) -> None:
    """A result file whose header declares K samples, its members zeros (deflated: a zip bomb)."""
    res = tl.simulate(tl.robots.load("pendulum"), tl.control.PD(5.0, 1.0), tl.trajectory.Setpoint([0.1]),
                      t_final=0.003, q0=[0.0])
    res.save(path)
    with zipfile.ZipFile(path) as zf:
        header = json.loads(str(np.load(io.BytesIO(zf.read("header.npy")))))
    header["shape"][0] = K
    n, n_z = header["shape"][1], header["shape"][2]
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", compression=compression) as zf:
        hb = io.BytesIO()
        np.save(hb, np.array(json.dumps(header)))
        zf.writestr("header.npy", hb.getvalue())
        shapes = {"t": (K,), "z": (K, n_z)}
        for name in ("t", "q", "qd", "u", "u_commanded", "z", "ref_q", "ref_qd", "ref_qdd"):
            shape = shapes.get(name, (K, n))
            with zf.open(name + ".npy", "w", force_zip64=True) as fh:
                fh.write(_npy_zeros_header(shape))
                chunk = bytes(2**20)
                left = int(np.prod(shape)) * 8
                while left > 0:
                    fh.write(chunk[:min(left, len(chunk))])
                    left -= len(chunk)
    open(path, "wb").write(out.getvalue())


def test_a_zip_bomb_result_is_refused_before_its_arrays_are_allocated(tmp_path):
    path = tmp_path / "bomb.npz"
    K = 3 * 10**6  # 24 MB a member, 9 members: ~216 MB declared in a file of well under 1 MB
    _bomb(path, K)
    size = os.path.getsize(path)
    assert 216e6 > MAX_EXPANSION * size
    exc, peak = _peak(lambda: tl.Result.load(path))
    assert isinstance(exc, ValueError) and "MAX_EXPANSION" in str(exc) and "bomb.npz" in str(exc)
    assert peak < PEAK_BYTES


def test_a_result_declaring_more_than_the_cap_is_refused_from_its_header(tmp_path, monkeypatch):
    import torquelab.sim._load as L

    path = tmp_path / "small.npz"
    _bomb(path, 2000, zipfile.ZIP_STORED)
    assert tl.Result.load(path).t.shape == (2000,)  # stored, as Result.save writes: within both caps
    monkeypatch.setattr(L, "MAX_RESULT_BYTES", 1000)
    with pytest.raises(ValueError, match="MAX_RESULT_BYTES"):
        tl.Result.load(path)


def test_a_saved_result_reads_back_exactly(tmp_path):
    res = tl.simulate(tl.robots.load("planar2"), tl.control.PID(20.0, 2.0, 4.0), tl.trajectory.Setpoint([0.2, 0.1]),
                      t_final=0.02, q0=[0.0, 0.0])
    res.save(tmp_path / "r.npz")
    back = tl.Result.load(tmp_path / "r.npz")
    for name in ("t", "q", "qd", "u", "u_commanded", "z"):
        np.testing.assert_array_equal(getattr(back, name), getattr(res, name))


# ------------------------------------------------------------------ trajectories, symbolic samples
def test_a_via_point_trajectory_past_the_cap_is_refused_before_the_spline():
    points = np.zeros((10**7, 2))  # the caller's 160 MB, allocated before tracing starts
    times = np.arange(10**7, dtype=float)
    exc, peak = _peak(lambda: tl.trajectory.via_points(points, times))
    assert isinstance(exc, ValueError) and str(exc).startswith(f"points: expected at most MAX_SEGMENTS + 1 = "
                                                               f"{MAX_SEGMENTS + 1} via points, got 10000000")
    assert peak < PEAK_BYTES


def test_via_points_at_the_cap_build():
    m = MAX_SEGMENTS + 1
    traj = tl.trajectory.via_points(np.sin(np.arange(m))[:, None], np.arange(m, dtype=float))
    assert traj.duration == m - 1


def test_a_piecewise_polynomial_past_the_cap_is_refused():
    K = MAX_SEGMENTS + 1
    with pytest.raises(ValueError, match=rf"breaks: expected at most MAX_SEGMENTS = {MAX_SEGMENTS} segments"):
        tl.trajectory.PiecewisePolynomial(np.arange(K + 1, dtype=float), np.zeros((K, 4, 1)))


def test_symbolic_simulate_bounds_n_samples():
    from torquelab.symbolic import ControlAffineSystem, simulate
    from torquelab.symbolic._simulate import MAX_SAMPLES

    system = ControlAffineSystem.from_strings(states=["x1", "x2"], inputs=["u"], f=["x2", "0"], g=["0", "1"],
                                              h=["x1"])
    exc, peak = _peak(lambda: simulate(system, "-x1 - x2", x0=[1.0, 0.0], t_final=1.0, n_samples=10**9))
    assert isinstance(exc, ValueError) and str(exc) == f"n_samples: expected an int <= {MAX_SAMPLES}, got 1000000000"
    assert peak < PEAK_BYTES
    assert simulate(system, "-x1 - x2", x0=[1.0, 0.0], t_final=1.0, n_samples=11).t.shape == (11,)
