"""The compiled-law protocol: every law written once, a user's law on the compiled loop, clear errors before a run.

Oracles: the general loop running the same law (a subclass that overrides
``controller``, which sends a run to the general loop: the same step, the
plant integrated with Pinocchio's dynamics instead of the compiled ABA), so the
two runs agree to round-off amplified by the closed loop (REL, as
tests/sim/test_fast_path.py argues); simulate against simulate_batch (the same
compiled call, bit for bit); and the protocol's own rules.
"""

import importlib.util
import os
import pathlib
import pickle

import numba
import numpy as np
import pytest

import torquelab as tl
from torquelab import _jit
from torquelab.control import CompiledLaw, available
from shared_helpers import as_user_law as _general

REL = 1e-9  # fast vs general loop of one law: round-off only (see tests/sim/test_fast_path.py)
ROOT = pathlib.Path(__file__).resolve().parents[2]


def _example():
    """examples/compiled_law.py, imported from its file: a user's module outside the package."""
    spec = importlib.util.spec_from_file_location("user_compiled_law", ROOT / "examples" / "compiled_law.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _close(a, b):
    for name in ("q", "qd", "u", "u_commanded", "z"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        assert np.nanmax(np.abs(x - y), initial=0.0) <= REL * max(np.nanmax(np.abs(y), initial=0.0), 1.0), name


@pytest.fixture(scope="module")
def user():
    return _example()


@pytest.fixture(scope="module")
def puma():
    return tl.robots.load("puma560")


def _builtin_laws(robot, q0):
    """One instance of every law torquelab ships (a new law without an entry here fails the test below)."""
    C = tl.control
    n = robot.n
    return {
        "PD": C.PD(kp=100.0, kd=20.0),
        "PDGravity": C.PDGravity(robot, kp=100.0, kd=20.0),
        "PID": C.PID(100.0, 50.0, 20.0, u_max=30.0),
        "ComputedTorque": C.ComputedTorque.from_bandwidth(robot, 10.0),
        "ConstantTorque": C.ConstantTorque(robot.gravity_torque(q0)),
        "VoltageDrive": C.VoltageDrive(C.PDGravity(robot, kp=100.0, kd=20.0), robot.actuators),
        "RobustInverseDynamics": C.RobustInverseDynamics(robot, kp=100.0, kd=20.0, rho=1.0, epsilon=0.1),
        "PassivityBasedRobust": C.PassivityBasedRobust(robot, lam=5.0, kd=20.0, rho=0.01, epsilon=1.0),
        "SlotineLi": C.SlotineLi(robot, lam=5.0, kd=20.0, gamma=500.0, projection=True, control_period=1e-3),
        "AdaptiveInverseDynamics": C.AdaptiveInverseDynamics(robot, kp=100.0, kd=20.0, gamma=500.0),
        "TaskSpaceInverseDynamics": C.TaskSpaceInverseDynamics(robot, 100.0, 20.0, jacobian="analytic"),
        "OperationalSpace": C.OperationalSpace(robot, 100.0, 20.0),
    } if n >= 6 else None


def test_every_built_in_law_and_reference_kind_takes_the_compiled_loop(puma):
    """Each law of available() and each built-in reference kind runs with Result.path == "fast"."""
    q0 = np.array(puma.poses["qn"]) + [0.1, 0.2, -0.1, 0.3, 0.4, 0.2]  # the tool away from Euler singularities
    laws = _builtin_laws(puma, q0)
    # a full-state law of flexible-joint plants runs where they do, on the general loop (sim._flexible)
    rigid_laws = {name for name, cls in available().items() if getattr(cls, "measures", "output") != "state"}
    assert set(laws) == rigid_laws, "a law of torquelab.control without an entry here"
    pose = puma.kernel().frame_pose(q0, puma.frame_id(None))
    moved = pose.copy()
    moved[:3, 3] += [0.02, 0.0, -0.02]
    task_refs = [tl.trajectory.circle(pose[:3, 3] - [0.02, 0.0, 0.0], 0.02, [0.0, 0.0, 1.0], 1.0,
                                      rotation=pose[:3, :3]),
                 tl.trajectory.line(pose, moved, 0.1), tl.trajectory.pose_waypoints([pose, moved], [0.0, 0.1])]
    joint_refs = [tl.trajectory.Setpoint(q0 + 0.05), tl.trajectory.quintic(q0, q0 + 0.05, 0.1),
                  tl.trajectory.sinusoid(np.full(6, 0.05), 1.0, offset=q0)]
    kinds = set()
    for name, law in laws.items():
        refs = task_refs if law.reference_kind == "task" else joint_refs
        for ref in refs:
            res = tl.simulate(puma, law, ref, t_final=0.02, q0=q0)
            assert res.path == "fast", (name, type(ref).__name__, res.message)
            kinds.add(type(ref).__name__)
    shipped = {cls.__name__ for cls in vars(tl.trajectory).values()
               if isinstance(cls, type) and "compiled" in vars(cls)}  # the kinds that declare a compiled form
    assert shipped <= kinds, f"reference kinds with a compiled form but no run here: {shipped - kinds}"


def test_a_users_law_from_its_own_file_runs_compiled_equal_to_its_general_loop(user, puma):
    """The example's two laws (a file outside the package): compiled, equal to the general loop, and batched."""
    q0, q1 = np.array(puma.poses["qz"]), np.array(puma.poses["qn"])
    ref = tl.trajectory.quintic(q0, q1, 0.5)
    for law in (user.PDFeedForward(puma, kp=800.0, kd=60.0, kff=1.0),
                user.SlidingMode(puma, lam=10.0, gain=[100, 200, 100, 10, 10, 10], phi=0.2)):
        fast = tl.simulate(puma, law, ref, t_final=0.5, q0=q0)
        slow = tl.simulate(puma, _general(law), ref, t_final=0.5, q0=q0)
        assert fast.path == "fast" and slow.path == "general" and fast.message == slow.message
        _close(fast, slow)
        batch = tl.sim.simulate_batch([puma, puma.with_payload(1.0)], law, ref, q0s=np.tile(q0, (2, 1)),
                                      t_final=0.5)
        np.testing.assert_array_equal(batch.q[0], fast.q)  # the very call simulate's fast path makes
        assert not np.array_equal(batch.q[1], fast.q)


def test_controller_is_the_step(user, puma):
    """The law's Python controller is its compiled step: the same numbers as calling the step by hand."""
    from torquelab.control import reference_rows
    from torquelab.robot.compiled import kernel

    law = user.SlidingMode(puma, lam=10.0, gain=np.full(6, 50.0), phi=0.3)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, qd, r = rng.normal(size=6), rng.normal(size=6), tl.trajectory.Reference(*rng.normal(size=(3, 6)))
        u, z_out = law.controller(0.1, q, qd, r, np.zeros(0))
        want = np.empty(6)
        law.step.py_func(0.1, q, qd, reference_rows(r, "joint", 6), np.zeros(0), law.parameters(6), kernel(puma),
                         want, np.zeros(0))
        np.testing.assert_allclose(u, want, rtol=1e-14, atol=1e-12)
        assert z_out.shape == (0,)


class _Bad(CompiledLaw):
    def __init__(self, step, params, n=2):
        self.n, self.n_states = n, 0
        self._step, self._params = step, params

    def compiled(self, n):
        return self._step, self._params


@numba.njit
def _ok_step(t, q, qd, ref, z, p, K, u, z_out):
    for j in range(q.shape[0]):
        u[j] = -p[0][j] * q[j]


@numba.njit
def _past_the_end(t, q, qd, ref, z, p, K, u, z_out):
    for j in range(q.shape[0] + 1):
        u[j] = 0.0


@numba.njit
def _untyped(t, q, qd, ref, z, p, K, u, z_out):
    u[0] = p[0].no_such_attribute


@numba.njit
def _raises(t, q, qd, ref, z, p, K, u, z_out):
    for j in range(q.shape[0]):
        u[j] = -q[j]
    if t >= 0.01:
        raise ValueError("my law gave up")


@pytest.mark.parametrize("step, params, match", [
    (lambda *a: None, (np.ones(2),), "expected a numba.njit function"),
    (_ok_step, [np.ones(2)], "expected a tuple of arrays, got list"),
    (_ok_step, (np.array(["a", "b"]),), r"parameters\(2\)\[0\]: expected a float64, int64 or bool array"),
    (_ok_step, ({"kp": 1.0},), "expected arrays, numbers, tuples and steps, got dict"),
    (_untyped, (np.ones(2),), "the step of _Bad .* does not compile"),
    (_past_the_end, (np.ones(2),), "indexes outside an array on a trial call"),
])
def test_bad_declarations_are_refused_before_the_run(step, params, match):
    robot = tl.robots.load("planar2")
    with pytest.raises(ValueError, match=match) as info:
        tl.simulate(robot, _Bad(step, params), tl.trajectory.Setpoint([0.1, 0.0]), t_final=0.01, q0=[0.0, 0.0])
    assert str(info.value).startswith("controller:")


def test_a_law_that_raises_keeps_the_samples_before_it_on_both_loops_and_in_a_batch():
    """The run ends at the sample where the law raised (status 6, the message names the law, the exception and
    the time); the samples before it are those of a run that does not raise; a batch's other rollouts go on."""
    robot = tl.robots.load("planar2")
    ref = tl.trajectory.Setpoint([0.1, 0.0])
    law = _Bad(_raises, (np.ones(2),))
    fast = tl.simulate(robot, law, ref, t_final=0.05, q0=[0.1, 0.0])
    slow = tl.simulate(robot, _general(law), ref, t_final=0.05, q0=[0.1, 0.0])
    assert fast.path == "fast" and slow.path == "general"
    for res, name in ((fast, "_Bad"), (slow, "User_Bad")):
        assert res.status == 6 and not res.success and len(res.t) == 11 and res.t[-1] == pytest.approx(0.01)
        assert res.message == f"controller {name} raised ValueError at t = 0.01 s: my law gave up"
        assert np.isnan(res.u[-1]).all() and np.isfinite(res.u[:-1]).all() and np.isfinite(res.q).all()
    _close(fast, slow)
    calm = tl.simulate(robot, _Bad(_ok_step, (np.ones(2),)), ref, t_final=0.05, q0=[0.1, 0.0])
    np.testing.assert_array_equal(fast.q[:-1], calm.q[:10])  # what ran before the exception is the run
    batch = tl.sim.simulate_batch(robot, [law, _Bad(_ok_step, (np.ones(2),))], ref, q0s=[[0.1, 0.0]] * 2,
                                  t_final=0.05)
    assert batch.status.tolist() == [6, 0] and batch.message[0] == fast.message
    np.testing.assert_array_equal(batch[0].q, fast.q)


def test_compiled_laws_pickle_after_use(puma):
    """A law crosses process boundaries (sweeps, Dask): its call cache (kernel scratch, pointers) stays behind."""
    law = tl.control.ComputedTorque.from_bandwidth(puma, 10.0)
    ref = tl.trajectory.Reference(np.zeros(6), np.zeros(6), np.zeros(6))
    before = law.controller(0.0, np.full(6, 0.1), np.zeros(6), ref, np.zeros(0))[0]
    back = pickle.loads(pickle.dumps(law))
    assert "_bound_cache" not in back.__dict__
    np.testing.assert_array_equal(back.controller(0.0, np.full(6, 0.1), np.zeros(6), ref, np.zeros(0))[0], before)


def test_the_cache_knows_what_a_function_calls():
    """numba's cache is stamped with every compiled file of torquelab (a changed kernel recompiles the loop and the
    laws that inline it), and the list of those files is complete."""
    assert _jit.locator_active()
    package = ROOT / "src" / "torquelab"
    with_jit = {str(p.relative_to(package)).replace(os.sep, "/") for p in package.rglob("*.py")
                if "@jit" in p.read_text() or "jit(sig)" in p.read_text()}
    missing = with_jit - set(_jit.COMPILED_MODULES)
    assert not missing, f"compiled modules not in torquelab._jit.COMPILED_MODULES: {sorted(missing)}"
    assert all((package / rel).exists() for rel in _jit.COMPILED_MODULES)
    # a user's module that uses the kernels is stamped too
    assert _jit._uses_torquelab(_example().sliding_step.py_func)


def test_sim_holds_the_loop_not_the_laws_nor_the_diagnosis():
    """sim/ names no law and calls nothing in analysis/ (the diagnosis of an unstable loop is asked of analysis)."""
    sim = ROOT / "src" / "torquelab" / "sim"
    for path in sim.glob("*.py"):
        text = path.read_text()
        assert "from ..analysis" not in text and "import torquelab.analysis" not in text, path.name
        for name in available():
            assert f"import {name}" not in text and f" {name}," not in text.split('"""')[-1], (path.name, name)


def test_the_diagnosis_reads_what_the_law_declares(puma):
    """sampling_stability takes any law with a joint loop: a VoltageDrive over PD + gravity judges its torque law."""
    law = tl.control.PDGravity(puma, kp=100.0, kd=20.0)
    drive = tl.control.VoltageDrive(law, puma.actuators)
    q0 = np.zeros(6)
    a = tl.analysis.sampling_stability(law, 1e-3, q=q0)
    b = tl.analysis.sampling_stability(drive, 1e-3, plant=puma, q=q0)
    np.testing.assert_array_equal(a.spectral_radius, b.spectral_radius)


_LAW_FILE = '''
import numba, numpy as np
import torquelab as tl

@numba.njit(cache=True)
def step(t, q, qd, ref, z, p, K, u, z_out):
    for j in range(q.shape[0]):
        u[j] = -p[0][j] * (q[j] - ref[0, j]) - p[1][j] * qd[j]

class Mine(tl.control.CompiledLaw):
    step = step
    def __init__(self, n):
        self.n, self.kp, self.kd = n, np.full(n, 30.0), np.full(n, 5.0)
    def parameters(self, n):
        return (self.kp, self.kd)

if __name__ == "__main__":
    robot = tl.robots.load("planar2")
    print(tl.simulate(robot, Mine(2), tl.trajectory.Setpoint([0.2, 0.1]), t_final=0.05, q0=[0.0, 0.0]).path)
'''


def test_a_law_file_run_as_a_script_and_loaded_by_path_shares_numba_s_cache(tmp_path):
    """numba cannot load a step cached by a module of another name (a script, then a file loaded by path): the
    step is compiled again rather than the run failing."""
    import subprocess
    import sys

    path = tmp_path / "mylaw.py"
    path.write_text(_LAW_FILE)
    robot = tl.robots.load("planar2")
    for attempt in range(2):  # loaded by path (cached as '<dynamic>'), then as a script (the other way round)
        spec = importlib.util.spec_from_file_location(f"by_path{attempt}", path)
        module = importlib.util.module_from_spec(spec)  # not in sys.modules: numba records it as '<dynamic>'
        spec.loader.exec_module(module)
        res = tl.simulate(robot, module.Mine(2), tl.trajectory.Setpoint([0.2, 0.1]), t_final=0.05, q0=[0.0, 0.0])
        assert res.path == "fast" and res.success
        out = subprocess.run([sys.executable, str(path)], capture_output=True, text=True, timeout=300)
        assert out.stdout.split()[-1:] == ["fast"], out.stderr[-2000:]


@numba.njit
def _gravity_only(t, q, qd, ref, z, p, K, u, z_out):
    from torquelab.robot.compiled import gravity  # noqa: F401 - (a module-level import is what users write)


@numba.njit
def _half_state(t, q, qd, ref, z, p, K, u, z_out):
    for j in range(q.shape[0]):
        u[j] = -q[j]
    z_out[0] = 1.0


@numba.njit
def _far_past_the_end(t, q, qd, ref, z, p, K, u, z_out):
    for j in range(q.shape[0] + 50):
        u[j] = 0.0


class _WithModel(CompiledLaw):
    def __init__(self, model, step, n_states=0):
        self.model, self.n_states, self._step = model, n_states, step

    def compiled(self, n):
        return self._step, (np.ones(n),)


def test_review_findings_stay_fixed():
    """Found by an independent review: each is the same on the general and the compiled loop, or refused."""
    planar = tl.robots.load("planar2")
    ref = tl.trajectory.Setpoint([0.2, 0.1])
    # gains changed after a first call: both loops read the law as it is now
    pd = tl.control.PD(kp=10.0, kd=1.0)
    r0 = tl.trajectory.Reference(np.zeros(2), np.zeros(2), np.zeros(2))
    assert pd.controller(0.0, np.ones(2), np.zeros(2), r0, np.zeros(0))[0][0] == -10.0
    pd.kp = np.array([1000.0, 1000.0])
    assert pd.controller(0.0, np.ones(2), np.zeros(2), r0, np.zeros(0))[0][0] == -1000.0
    fast = tl.simulate(planar, pd, ref, t_final=0.01, q0=[0.0, 0.0])
    slow = tl.simulate(planar, _general(pd), ref, t_final=0.01, q0=[0.0, 0.0])
    np.testing.assert_allclose(fast.u_commanded[0], slow.u_commanded[0])
    # a law's model of another size than the plant: refused, not a write past the end of u
    with pytest.raises(ValueError, match="model 'puma560' has 6 joints, but the plant 'planar2' has 2"):
        tl.simulate(planar, _WithModel(tl.robots.load("puma560"), _ok_step), ref, t_final=0.01, q0=[0.0, 0.0])
    # a state the step leaves unwritten is named before the run (and NaN, not memory garbage, on either loop)
    with pytest.raises(ValueError, match=r"left z_out\[1\] unwritten"):
        tl.simulate(planar, _WithModel(planar, _half_state, n_states=2), ref, t_final=0.01, q0=[0.0, 0.0])
    u, z = _WithModel(planar, _half_state, n_states=2).controller(0.0, np.ones(2), np.zeros(2), r0, np.zeros(2))
    assert z[0] == 1.0 and np.isnan(z[1])
    # strided or read-only parameter arrays are copied for numba, not refused
    strided = _Bad(_ok_step, (np.ones((2, 2))[:, 0],))
    assert tl.simulate(planar, strided, ref, t_final=0.01, q0=[0.1, 0.0]).path == "fast"
    # a user's law inside the experiment's wrappers is trial-checked too
    law = tl.control.Disturbed(_WithModel(planar, _far_past_the_end), tl.control.Disturbance([], 2))
    with pytest.raises(ValueError, match="indexes outside an array"):
        tl.simulate(planar, law, ref, t_final=0.01, q0=[0.0, 0.0])
    # an inner step that does not compile is named, not numba's TypeError from inside the loop
    with pytest.raises(ValueError, match=r"controller: the step _untyped inside .* does not compile"):
        tl.simulate(planar, tl.control.Disturbed(_WithModel(planar, _untyped), tl.control.Disturbance([], 2)), ref,
                    t_final=0.01, q0=[0.0, 0.0])
    # scalar and vector gains: the same parameter layout (read-only arrays are copied writable)
    from torquelab.robot.compiled import kernel

    K = kernel(planar)
    sigs = {str(tl.control.law_signature(tl.control.compiled_pair(law, 2)[1], K))
            for law in (tl.control.PD(kp=1.0, kd=1.0), tl.control.PD(kp=[1.0, 2.0], kd=[1.0, 2.0]),
                        tl.control.PDGravity(planar, 1.0, 1.0), tl.control.ComputedTorque(planar, 1.0, 1.0))}
    assert len(sigs) == 1


def test_controller_is_thread_safe():
    """Two threads calling one law's controller: each gets its own answers (per-thread kernel scratch)."""
    from concurrent.futures import ThreadPoolExecutor

    puma = tl.robots.load("puma560")
    law = tl.control.ComputedTorque.from_bandwidth(puma, 10.0)
    zero = tl.trajectory.Reference(np.zeros(6), np.zeros(6), np.zeros(6))

    def run(q):
        want = law.controller(0.0, q, np.zeros(6), zero, np.zeros(0))[0]
        return all(np.array_equal(law.controller(0.0, q, np.zeros(6), zero, np.zeros(0))[0], want)
                   for _ in range(3000))

    with ThreadPoolExecutor(2) as pool:
        assert all(pool.map(run, [np.full(6, 0.1), np.full(6, -0.7)]))
