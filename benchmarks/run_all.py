"""Every speed figure that can run here, side by side in one process group, as one table of ratios.

The workload everywhere: 10 s of closed-loop tracking on the Panda (7 joints) at 1 kHz, one RK4 step
per control period with the torque held (4 forward-dynamics evaluations per step), computed torque
(``ComputedTorque.from_bandwidth(robot, 20)``) or PD + gravity, reference
``sinusoid(0.2, 0.5 Hz, offset=ready)``, torques clipped to the URDF's limits, q, qd and u logged at
every sample. Figures, in steps (control periods) per second:

- ``C++ loop``: benchmarks/cpp/pinocchio_loop.cpp, the bare loop with no Python at all, compiled by
  g++ once (cached in benchmarks/cpp/build/, keyed by a hash of the source, the flags, g++ and pin)
  in two builds: linked with the pin wheel's own libraries (model read from the URDF, the same
  compiled rnea/aba the Python bindings call: the ratio to it is the interpreter's cost alone), and
  header-only with -march=native (rnea/aba compiled here for this CPU);
- ``bare Python loop``: ``bare_loop`` of simulate_panda.py, Pinocchio called from Python;
- ``general path``: ``torquelab.simulate`` on the same law written as a law of Python's own (numpy and
  ``robot.kernel()``, ``benchmarks/user_laws.py``): the general loop calls it every sample;
- ``user``: the same law written as a user's ``CompiledLaw`` in ``benchmarks/user_laws.py`` (a file outside the
  package), on the compiled loop;
- ``fast path``: ``torquelab.simulate`` on the built-in law (``Result.path == "fast"``);
- ``simulate_batch N``: N = 1, 10, 100, 1000 rollouts from perturbed initial poses, ``keep="metrics"``,
  in rollout-steps per second, t_final shortened as N grows (1e4 to 1e5 rollout-steps a figure);
- ``MuJoCo``: the same loop over MuJoCo's C engine from Python (``mj_inverse`` for the law, ``mj_step``
  with its RK4), where ``mujoco`` is importable; the panda from the same URDF, meshes dropped.

Every figure is checked against the bare Python loop before it is quoted (column ``check``: the
largest |q - q_bare| over the whole run; the rollouts of a batch with N > 1 start elsewhere and are
not compared). The repeats are interleaved, every figure once per round, and the table quotes the
best of the rounds (the median is in the JSON). Also measured, not hidden: the C++ compile time, and
the first call's time in a fresh process with an empty numba cache (compiling) and with the cache on
disk, each the wall time of that process's first ``simulate`` and then its first ``simulate_batch``.

    python benchmarks/run_all.py [--quick] [--json FILE] [--rounds R] [--markdown] [--no-cpp]

``--quick``: 3 rounds and no empty-cache compile, under a minute here once the C++ loop is built;
it builds the linked C++ loop if it is not cached (a minute or two, once) and the -march=native one
only if it is, and writes benchmarks/results-quick.json. Without it: 7 rounds and both compile-time
processes, about 3 minutes here (plus about 4 minutes of C++ builds the first time), written to
benchmarks/results.json, the file the README quotes. A run during which torquelab's source files
change (numba then recompiles mid-run) says so in a warning and in the JSON. A C++ build that cannot run here (no g++, no Eigen or urdfdom headers: ``pip install cmeel-eigen
cmeel-urdfdom-headers``) gives a row "not built: <reason>" and the rest runs. This is a figure, not a
test: nothing asserts a time.
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import importlib.metadata
import json
import os
import pathlib
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET

import numpy as np

import torquelab as tl
from torquelab._io import atomic_write

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from simulate_panda import KD, KP, OMEGA, T, T_FINAL, bare_loop  # noqa: E402

CPP_SOURCE = HERE / "cpp" / "pinocchio_loop.cpp"
CPP_BUILD = HERE / "cpp" / "build"
LAWS = ("computed-torque", "pd-gravity")
SIZES = ((1, 10.0), (10, 10.0), (100, 1.0), (1000, 0.1))  # (N, t_final [s]): 1e4, 1e5, 1e5, 1e5 rollout-steps
LOCKED = {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}  # as torquelab.robots.panda locks them
STEPS = int(round(T_FINAL / T))
MATCH = 1e-9  # [rad]: a figure whose run differs from the bare loop's by more is flagged, not quoted silently


# --------------------------------------------------------------------------- the machine
def machine() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            names = [line.split(":", 1)[1].strip() for line in fh if line.startswith("model name")]
        cpu = names[0] if names else cpu
    except OSError:
        pass
    versions = {}
    for dist in ("numpy", "numba", "pin", "mujoco"):
        try:
            versions[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            versions[dist] = None
    cxx = shutil.which("g++")
    if cxx:
        out = subprocess.run([cxx, "--version"], capture_output=True, text=True)
        versions["g++"] = out.stdout.splitlines()[0] if out.returncode == 0 and out.stdout else None
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    return {"platform": platform.platform(), "cpu": cpu, "cpus": os.cpu_count(), "cpus_usable": usable,
            "python": platform.python_version(), "versions": versions, "load_average_start": list(os.getloadavg())}


def git_commit() -> str | None:
    if not pathlib.Path(tl.__file__).resolve().is_relative_to(HERE.parent):
        return None  # torquelab imported from elsewhere (see "torquelab" in the JSON)
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE, capture_output=True, text=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "src"], cwd=HERE, capture_output=True,
                               text=True)
    except OSError:
        return None
    if head.returncode != 0:
        return None
    return head.stdout.strip() + (" (src/ modified)" if dirty.stdout.strip() else "")


def source_digest() -> str:
    """A hash of torquelab's Python files: a run whose figures straddle an edit of them says so."""
    digest = hashlib.sha256()
    package = pathlib.Path(tl.__file__).resolve().parent
    for path in sorted(package.rglob("*.py")):
        try:
            digest.update(str(path.relative_to(package)).encode() + path.read_bytes())
        except OSError:
            continue
    return digest.hexdigest()[:16]


def short_error(exc: BaseException) -> str:
    text = f"{type(exc).__name__}: {exc}".replace("\n", " ")
    return text if len(text) <= 200 else text[:197] + "..."


# --------------------------------------------------------------------------- the C++ loop
def cmeel_prefix() -> pathlib.Path:
    """The folder the pin wheel installs Pinocchio's headers and libraries under."""
    for dist in ("libpinocchio", "pin"):
        try:
            path = pathlib.Path(importlib.metadata.distribution(dist).locate_file("cmeel.prefix"))
        except importlib.metadata.PackageNotFoundError:
            continue
        if (path / "include" / "pinocchio").is_dir():
            return path
    raise FileNotFoundError("Pinocchio's C++ headers (the pin wheel's cmeel.prefix/include/pinocchio) not found")


def _find(relative: str, folders: list[pathlib.Path]) -> pathlib.Path | None:
    return next((f for f in folders if (f / relative).is_file()), None)


def _cmake_definitions(prefix: pathlib.Path, target: str) -> list[str]:
    """The compile definitions Pinocchio's CMake package gives users of ``pinocchio::<target>``."""
    try:
        text = (prefix / "lib" / "cmake" / "pinocchio" / "pinocchioTargets.cmake").read_text()
    except OSError:
        return []
    block = re.search(r"set_target_properties\(pinocchio::" + re.escape(target) + r" PROPERTIES(.*?)\n\)", text, re.S)
    defs = re.search(r'INTERFACE_COMPILE_DEFINITIONS "([^"]*)"', block.group(1)) if block else None
    return [d for d in defs.group(1).split(";") if d and "$<" not in d] if defs else []


def cpp_command(variant: str, binary: pathlib.Path) -> list[str]:
    """The g++ command line of one build; raises FileNotFoundError with the reason it cannot be built here."""
    cxx = shutil.which("g++") or shutil.which("c++")
    if cxx is None:
        raise FileNotFoundError("no C++ compiler (g++) on PATH")
    prefix = cmeel_prefix()
    include = prefix / "include"
    eigen = _find("Eigen/Core", [include / "eigen3", pathlib.Path(os.environ.get("EIGEN3_INCLUDE_DIR", "/nonexistent")),
                                 pathlib.Path("/usr/include/eigen3"), pathlib.Path("/usr/local/include/eigen3")])
    if eigen is None:
        raise FileNotFoundError("no Eigen headers (pip install cmeel-eigen, or apt-get install libeigen3-dev)")
    headers = _cmake_definitions(prefix, "pinocchio_headers") or [
        "BOOST_MPL_LIMIT_LIST_SIZE=30", "BOOST_MPL_LIMIT_VECTOR_SIZE=30", "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
        "BOOST_FUSION_INVOKE_MAX_ARITY=12"]
    flags = [cxx, "-std=c++17", "-O3", "-DNDEBUG", f"-I{include}", f"-I{eigen}"]
    if variant == "native":
        return flags + ["-march=native", "-DTL_HEADER_ONLY"] + [f"-D{d}" for d in headers] + [
            str(CPP_SOURCE), "-o", str(binary)]
    urdf = _find("urdf_model/model.h", [include / "urdfdom_headers", include, pathlib.Path("/usr/include")])
    if urdf is None:
        raise FileNotFoundError("no urdfdom headers (pip install cmeel-urdfdom-headers)")
    parsers = _cmake_definitions(prefix, "pinocchio_parsers") or [
        "PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", "PINOCCHIO_WITH_URDFDOM", "PINOCCHIO_URDFDOM_HEADERS_MAJOR_VERSION=3",
        "PINOCCHIO_URDFDOM_HEADERS_MINOR_VERSION=0", "PINOCCHIO_URDFDOM_HEADERS_PATCH_VERSION=0"]
    lib = prefix / "lib"
    missing = [name for name in ("libpinocchio_default.so", "libpinocchio_parsers.so") if not (lib / name).exists()]
    if missing:
        raise FileNotFoundError(f"no {', '.join(missing)} in {lib}")
    return flags + [f"-D{d}" for d in dict.fromkeys(headers + parsers)] + [
        f"-I{urdf}", str(CPP_SOURCE), "-o", str(binary), f"-L{lib}", f"-Wl,-rpath,{lib}",
        "-lpinocchio_parsers", "-lpinocchio_default"]


def build_cpp(variant: str, allow_compile: bool) -> dict:
    """The binary of one build, compiled unless cached: {"binary", "compile_s", "cached", "flags"} or {"error"}."""
    try:
        probe = cpp_command(variant, pathlib.Path("BINARY"))
        cxx_version = subprocess.run([probe[0], "--version"], capture_output=True, text=True).stdout
        key = hashlib.sha256(CPP_SOURCE.read_bytes() + json.dumps([probe, cxx_version,
                             importlib.metadata.version("pin")]).encode()).hexdigest()[:16]
    except (OSError, importlib.metadata.PackageNotFoundError) as exc:
        return {"error": f"not built: {exc}"}
    folder = CPP_BUILD / f"{variant}-{key}"
    binary, meta = folder / "pinocchio_loop", folder / "compile.json"
    flags = " ".join(a for a in probe[1:] if a.startswith(("-O", "-m", "-std", "-DNDEBUG", "-DTL_")))
    if binary.is_file() and meta.is_file():
        info = json.loads(meta.read_text())
        return {"binary": str(binary), "compile_s": info["compile_s"], "compiled_on": info["date"], "cached": True,
                "flags": flags}
    if not allow_compile:
        return {"error": "not built: skipped by --quick (not cached; a run without --quick builds it)"}
    folder.mkdir(parents=True, exist_ok=True)
    partial = folder / f"pinocchio_loop.partial-{os.getpid()}"
    print(f"compiling the C++ loop ({variant}: {flags}) ...", flush=True)
    t0 = time.perf_counter()
    try:
        out = subprocess.run(cpp_command(variant, partial), capture_output=True, text=True, timeout=1800)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return {"error": f"not built: {short_error(exc)}"}
    compile_s = time.perf_counter() - t0
    (folder / "build.log").write_text(out.stdout + out.stderr)
    if out.returncode != 0:
        first = next((line for line in out.stderr.splitlines() if "error" in line), out.stderr.strip()[:200])
        return {"error": f"not built: g++ failed ({first.strip()[:200]}; see {folder / 'build.log'})"}
    os.replace(partial, binary)
    date = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    atomic_write(str(meta), lambda fh: fh.write(json.dumps({"compile_s": compile_s, "date": date}).encode()))
    return {"binary": str(binary), "compile_s": compile_s, "compiled_on": date, "cached": False, "flags": flags}


def _numbers(x) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(x))


_JOINT_CODES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2,
                "JointModelPX": 3, "JointModelPY": 4, "JointModelPZ": 5}


def cpp_input(robot, variant: str, law: str, q0, warmup: int, repeats: int) -> str:
    model = robot.pinocchio_model()
    lines = [f"gravity {_numbers(model.gravity.linear)}", f"armature {_numbers(model.armature)}",
             f"damping {_numbers(np.diag(robot.damping))}", f"limits {_numbers(robot.torque_limits)}",
             f"q0 {_numbers(q0)}", f"amplitude {_numbers(np.full(robot.n, 0.2))}",
             f"frequency {_numbers(np.full(robot.n, 0.5))}", f"offset {_numbers(q0)}",
             f"law computed-torque {OMEGA!r}" if law == "computed-torque" else f"law pd-gravity {_numbers(KP)} {_numbers(KD)}",
             f"period {T!r}", f"t_final {T_FINAL!r}", f"warmup {warmup}", f"repeats {repeats}"]
    if variant == "native":  # the model itself, joint by joint: nothing to parse, no library to link
        for j in range(1, model.njoints):
            kind = model.joints[j].shortname()
            if kind not in _JOINT_CODES:
                raise ValueError(f"the header-only C++ loop takes RX..PZ joints, not {kind}")
            X, Y = model.jointPlacements[j], model.inertias[j]
            lines.append(f"joint {_JOINT_CODES[kind]} {model.parents[j]} {_numbers(X.rotation)} "
                         f"{_numbers(X.translation)} {Y.mass!r} {_numbers(Y.lever)} {_numbers(Y.inertia)}")
    else:
        urdf = os.path.join(tl.robots.example_robot_data_dir(), "panda_description", "urdf", "panda.urdf")
        if any(c.isspace() for c in urdf):
            raise ValueError(f"the URDF path has a space in it: {urdf!r}")
        lines = [f"urdf {urdf}"] + [f"lock {name} {value!r}" for name, value in LOCKED.items()] + lines
    return "\n".join(lines) + "\n"


def run_cpp(binary: str, text: str, folder: str, dump: bool = False) -> dict:
    path = os.path.join(folder, "input.txt")
    with open(path, "w") as fh:
        fh.write(text)
    command = [binary, path] + (["--dump", os.path.join(folder, "dump.bin")] if dump else [])
    out = subprocess.run(command, capture_output=True, text=True, timeout=600)
    if out.returncode != 0:
        raise RuntimeError(f"exit {out.returncode}: {out.stderr.strip()[:200]}")
    fields = dict(line.split(" ", 1) for line in out.stdout.splitlines() if " " in line)
    result = {"seconds": [float(s) for s in fields["seconds"].split()],
              "final_q": np.array([float(s) for s in fields["final_q"].split()])}
    if dump:
        result["logs"] = np.fromfile(os.path.join(folder, "dump.bin")).reshape(3, STEPS + 1, -1)
    return result


# --------------------------------------------------------------------------- MuJoCo
def mujoco_model(mujoco, robot):
    """The panda of the same URDF in MuJoCo: meshes dropped, fingers fixed, no joint-range constraints, RK4 at T."""
    urdf = os.path.join(tl.robots.example_robot_data_dir(), "panda_description", "urdf", "panda.urdf")
    root = ET.parse(urdf).getroot()
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    for joint in root.iter("joint"):
        if joint.get("name") in LOCKED:
            joint.set("type", "fixed")
            for tag in ("limit", "dynamics", "mimic", "axis"):
                for element in joint.findall(tag):
                    joint.remove(element)
    ET.SubElement(ET.SubElement(root, "mujoco"), "compiler", {"fusestatic": "false", "discardvisual": "true"})
    model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    model.jnt_limited[:] = 0  # the other loops have no position limits (the reference stays inside them)
    model.opt.timestep = T
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    if model.nv != robot.n:
        raise ValueError(f"MuJoCo's panda has {model.nv} joints, expected {robot.n}")
    return model


def mujoco_loop(mujoco, model, limits, q0, ref):
    """The bare loop over MuJoCo: u = M a + bias + B qd by mj_inverse, clipped, held over one mj_step (RK4)."""
    data = mujoco.MjData(model)
    n = model.nv
    K = STEPS + 1
    q_log, v_log, u_log = np.empty((K, n)), np.empty((K, n)), np.empty((K, n))
    data.qpos[:] = q0
    data.qvel[:] = 0.0
    k0, k1 = OMEGA**2, 2 * OMEGA
    for k in range(K):
        qd_, vd_, ad_ = ref.evaluate(k * T)
        q, v = data.qpos, data.qvel
        data.qacc[:] = ad_ - k0 * (q - qd_) - k1 * (v - vd_)
        mujoco.mj_inverse(model, data)
        u = np.minimum(np.maximum(data.qfrc_inverse, -limits), limits)
        q_log[k], v_log[k], u_log[k] = q, v, u
        if k == K - 1:
            break
        data.qfrc_applied[:] = u
        mujoco.mj_step(model, data)
    return q_log, v_log, u_log


# --------------------------------------------------------------------------- first calls in fresh processes
_FIRST_CALL = """
import json, time, numpy as np, torquelab as tl
r = tl.robots.load("panda")
q0 = np.array(r.poses["ready"])
law = tl.control.ComputedTorque.from_bandwidth(r, 20.0)
ref = tl.trajectory.sinusoid(np.full(7, 0.2), 0.5, offset=q0)
t0 = time.perf_counter()
res = tl.simulate(r, law, ref, t_final=0.01, q0=q0)
t1 = time.perf_counter()
tl.sim.simulate_batch(r, law, ref, q0s=q0[None], t_final=0.01, keep="metrics")
t2 = time.perf_counter()
print(json.dumps({"simulate_s": t1 - t0, "simulate_batch_s": t2 - t1, "path": res.path}))
"""


def first_call(cache_dir: str | None) -> dict:
    """A fresh process's first simulate and first simulate_batch [s], numba's cache in ``cache_dir`` (None: as set)."""
    env = dict(os.environ) if cache_dir is None else dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, capture_output=True, text=True, timeout=1800)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise RuntimeError(out.stderr.strip().splitlines()[-1] if out.stderr.strip() else f"exit {out.returncode}")
    info = json.loads(out.stdout.strip().splitlines()[-1])
    return {**info, "process_wall_s": wall}


# --------------------------------------------------------------------------- the figures
class Figure:
    """One row: a callable timed once per round, its work in (rollout-)steps, and its check against the bare loop."""

    def __init__(self, key, what, law, steps, *, fn=None, note="", group="loop"):
        self.key, self.what, self.law, self.steps, self.fn, self.note, self.group = key, what, law, steps, fn, note, group
        self.seconds: list[float] = []
        self.check: float | None = None
        self.error: str | None = None

    def time_once(self) -> None:
        if self.error is not None:
            return
        try:
            self.seconds.append(self.fn())
        except Exception as exc:  # a figure that breaks is reported, the others go on
            self.error = f"failed: {short_error(exc)}"

    def rate(self, how=min) -> float | None:
        return self.steps / how(self.seconds) if self.seconds and self.error is None else None


def timed(fn):
    def once():
        t0 = time.perf_counter()
        fn()
        return time.perf_counter() - t0
    return once


def build_figures(robot, q0, ref, cpp_builds, scratch) -> tuple[list[Figure], dict]:
    model = robot.pinocchio_model()
    damping, limits = np.diag(robot.damping), robot.torque_limits
    laws = {"computed-torque": tl.control.ComputedTorque.from_bandwidth(robot, OMEGA),
            "pd-gravity": tl.control.PDGravity(robot, KP, KD)}
    figures, first = [], {}
    for law_name in LAWS:
        law = laws[law_name]
        bare_logs = bare_loop(model, damping, limits, q0, law_name, ref)  # untimed: the reference run of the checks

        for variant, label in (("linked", "C++ loop, Pinocchio's own libraries (URDF)"),
                               ("native", "C++ loop, header-only, -march=native")):
            build = cpp_builds[variant]
            fig = Figure(f"cpp-{variant}", label, law_name, STEPS, group="cpp")
            figures.append(fig)
            if "error" in build:
                fig.error = build["error"]
                continue
            try:
                folder = tempfile.mkdtemp(dir=scratch)
                check = run_cpp(build["binary"], cpp_input(robot, variant, law_name, q0, 0, 1), folder, dump=True)
                fig.check = float(np.abs(check["logs"][0] - bare_logs[0]).max())
                fig.note = (f"max |qd - qd_bare| {np.abs(check['logs'][1] - bare_logs[1]).max():.1e}, "
                            f"max |u - u_bare| {np.abs(check['logs'][2] - bare_logs[2]).max():.1e}")
                text = cpp_input(robot, variant, law_name, q0, 1, 1)
                fig.fn = lambda b=build["binary"], t=text, f=folder: run_cpp(b, t, f)["seconds"][0]
            except Exception as exc:
                fig.error = f"failed: {short_error(exc)}"

        fig = Figure("bare", "bare Python loop (Pinocchio from Python)", law_name, STEPS)
        fig.fn = timed(lambda n=law_name: bare_loop(model, damping, limits, q0, n, ref))
        figures.append(fig)  # the reference of every check

        from user_laws import PythonComputedTorque, PythonPDGravity, UserComputedTorque, UserPDGravity

        ct = law_name == "computed-torque"  # the same law, written in a user's file: compiled, and as Python
        mine = (UserComputedTorque if ct else UserPDGravity)(robot, law.kp, law.kd)
        general = (PythonComputedTorque if ct else PythonPDGravity)(robot, law.kp, law.kd)
        for key, label, controller, path in (("general", "torquelab.simulate, general path (a law of Python's own)",
                                              general, "general"),
                                             ("fast", "torquelab.simulate, fast path", law, "fast"),
                                             ("user", "torquelab.simulate, fast path, a user's CompiledLaw", mine,
                                              "fast")):
            fig = Figure(key, label, law_name, STEPS)
            figures.append(fig)
            try:
                t0 = time.perf_counter()
                res = tl.simulate(robot, controller, ref, t_final=T_FINAL, q0=q0, control_period=T)
                if key in ("fast", "user"):
                    first[f"simulate {label[len('torquelab.simulate, '):]} {law_name}"] = time.perf_counter() - t0
                if res.path != path or not res.success:
                    raise RuntimeError(f"ran on path {res.path!r}, success {res.success}: {res.message}")
                fig.check = float(np.abs(res.q - bare_logs[0]).max())
                fig.fn = timed(lambda c=controller: tl.simulate(robot, c, ref, t_final=T_FINAL, q0=q0, control_period=T))
            except Exception as exc:
                fig.error = f"failed: {short_error(exc)}"

        if law_name == "computed-torque":
            ct_bare = bare_logs
    law = laws["computed-torque"]
    rng = np.random.default_rng(13)
    t0 = time.perf_counter()
    try:
        one = tl.sim.simulate_batch(robot, law, ref, q0s=q0[None], t_final=T_FINAL, keep="all")
        first["simulate_batch N = 1"] = time.perf_counter() - t0
        batch_check = float(np.abs(one[0].q - ct_bare[0]).max())
        batch_error = None
    except Exception as exc:
        batch_check, batch_error = None, f"failed: {short_error(exc)}"
    for N, t_final in SIZES:
        q0s = q0[None] if N == 1 else q0 + 0.02 * rng.standard_normal((N, robot.n))
        fig = Figure(f"batch-{N}", f'simulate_batch N = {N}, keep="metrics", {t_final:g} s',
                     "computed-torque", N * int(round(t_final / T)), group="batch")
        fig.check = batch_check if N == 1 else None
        fig.error = batch_error
        fig.fn = timed(lambda q=q0s, tf=t_final: tl.sim.simulate_batch(robot, law, ref, q0s=q, t_final=tf,
                                                                       keep="metrics"))
        figures.append(fig)
    cores = os.cpu_count() or 1
    if cores > 1:  # the same N = 100 batch on every core at once (threads=; not a per-core figure)
        N, t_final = 100, 1.0
        q0s = q0 + 0.02 * np.random.default_rng(17).standard_normal((N, robot.n))
        fig = Figure("batch-100-threads", f'simulate_batch N = {N}, keep="metrics", {t_final:g} s, threads={cores}',
                     "computed-torque", N * int(round(t_final / T)), group="batch")
        fig.error = batch_error
        fig.fn = timed(lambda q=q0s: tl.sim.simulate_batch(robot, law, ref, q0s=q, t_final=t_final, keep="metrics",
                                                           threads=cores))
        figures.append(fig)

    fig = Figure("mujoco", "MuJoCo from Python (mj_inverse, mj_step RK4)", "computed-torque", STEPS)
    figures.append(fig)
    try:
        import mujoco
    except ImportError:
        fig.error = "not installed (pip install mujoco)"
    else:
        try:
            mj = mujoco_model(mujoco, robot)
            logs = mujoco_loop(mujoco, mj, limits, q0, ref)
            fig.check = float(np.abs(logs[0] - ct_bare[0]).max())
            fig.fn = timed(lambda: mujoco_loop(mujoco, mj, limits, q0, ref))
            fig.note = f"mujoco {mujoco.__version__}"
        except Exception as exc:
            fig.error = f"failed: {short_error(exc)}"
    return figures, first


# --------------------------------------------------------------------------- the table
def rows_of(figures: list[Figure], reference_cpp: str) -> list[dict]:
    by = {(f.key, f.law): f for f in figures}
    rows = []
    for f in figures:
        best, median = f.rate(min), f.rate(lambda s: float(np.median(s)))
        bare = by.get(("bare", f.law))
        cpp = by.get((reference_cpp, f.law))
        bare_rate = bare.rate() if bare else None
        cpp_rate = cpp.rate() if cpp else None
        rows.append({
            "key": f.key, "what": f.what, "law": f.law, "steps": f.steps, "status": f.error or "ok",
            "rounds": len(f.seconds), "seconds": f.seconds,
            "steps_per_s_best": best, "steps_per_s_median": median,
            "over_bare": best / bare_rate if best and bare_rate else None,
            "over_cpp": best / cpp_rate if best and cpp_rate else None,
            "max_abs_q_minus_bare": f.check, "matches_bare": None if f.check is None else f.check <= MATCH,
            "note": f.note})
    return rows


def _fmt(x, spec, missing="-"):
    return missing if x is None else "0" if x == 0 and spec.endswith("e") else format(x, spec)


def _check(r) -> str:
    return "ref" if r["key"] == "bare" else _fmt(r["max_abs_q_minus_bare"], ".0e")


def text_table(rows: list[dict]) -> str:
    head = f"{'what':52} {'law':15} {'steps/s':>10} {'x bare':>7} {'x C++':>7} {'check':>8}"
    lines = [head, "-" * len(head)]
    for r in rows:
        if r["status"] != "ok":
            lines.append(f"{r['what']:52} {r['law']:15} {r['status']}")
            continue
        flag = "" if r["matches_bare"] in (None, True) else "  MISMATCH"
        lines.append(f"{r['what']:52} {r['law']:15} {r['steps_per_s_best']:10,.0f} {_fmt(r['over_bare'], '6.2f'):>7} "
                     f"{_fmt(r['over_cpp'], '6.2f'):>7} {_check(r):>8}{flag}")
    return "\n".join(lines)


def markdown_table(rows: list[dict]) -> str:
    lines = ["| what | law | steps/s | × bare Python | × C++ | max \\|q − q_bare\\| |", "|---|---|--:|--:|--:|--:|"]
    for r in rows:
        if r["status"] != "ok":
            lines.append(f"| {r['what']} | {r['law']} | {r['status']} | | | |")
            continue
        lines.append(f"| {r['what']} | {r['law']} | {r['steps_per_s_best']:,.0f} | {_fmt(r['over_bare'], '.2f')} | "
                     f"{_fmt(r['over_cpp'], '.2f')} | {_check(r)} |")
    return "\n".join(lines)


def compile_lines(cpp_builds: dict, first: dict, fresh: dict) -> list[str]:
    lines = []
    for variant, build in cpp_builds.items():
        if "error" in build:
            lines.append(f"C++ loop ({variant}): {build['error']}")
        else:
            when = f"cached, built {build['compiled_on']}" if build["cached"] else "this run"
            lines.append(f"C++ loop ({variant}: {build['flags']}): g++ took {build['compile_s']:.0f} s ({when})")
    for label, key in (("empty numba cache (compiling)", "empty_cache"), ("numba cache on disk", "cached")):
        info = fresh.get(key)
        if info is None:
            continue
        if "error" in info:
            lines.append(f"first call in a fresh process, {label}: {info['error']}")
        else:
            lines.append(f"first call in a fresh process, {label}: simulate {info['simulate_s']:.2f} s, then "
                         f"simulate_batch {info['simulate_batch_s']:.2f} s (process {info['process_wall_s']:.1f} s)")
    if first:
        parts = ", ".join(f"{k} {v:.2f} s" for k, v in first.items())
        lines.append(f"first 10 s runs in this process, before the rounds (numba cache load or compile, and the run): "
                     f"{parts}")
    return lines


# --------------------------------------------------------------------------- main
def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 rounds, no empty-cache compile, no new -march=native build")
    parser.add_argument("--rounds", type=int, default=None, help="interleaved rounds (default 7, 3 with --quick)")
    parser.add_argument("--json", default=None, help="where to write the table (JSON); default benchmarks/results.json, "
                        "benchmarks/results-quick.json with --quick (the README quotes the former)")
    parser.add_argument("--markdown", action="store_true", help="also print the table as Markdown (for the README)")
    parser.add_argument("--no-cpp", action="store_true", help="skip the C++ loop")
    args = parser.parse_args()
    rounds = args.rounds or (3 if args.quick else 7)
    if args.json is None:
        args.json = str(HERE / ("results-quick.json" if args.quick else "results.json"))
    if rounds < 1:
        parser.error("--rounds: expected >= 1")
    started = time.perf_counter()
    digest = source_digest()
    info = machine()
    date = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")

    if args.no_cpp:
        cpp_builds = {v: {"error": "not built: --no-cpp"} for v in ("linked", "native")}
    else:
        cpp_builds = {"linked": build_cpp("linked", True), "native": build_cpp("native", not args.quick)}
    reference_cpp = "cpp-linked" if "error" not in cpp_builds["linked"] else "cpp-native"

    robot = tl.robots.load("panda")
    q0 = np.array(robot.poses["ready"])
    ref = tl.trajectory.sinusoid(np.full(robot.n, 0.2), 0.5, offset=q0)
    with tempfile.TemporaryDirectory(prefix="torquelab-run-all-") as scratch:
        print("checking every figure against the bare loop ...", flush=True)
        figures, first = build_figures(robot, q0, ref, cpp_builds, scratch)
        for r in range(rounds):
            print(f"round {r + 1}/{rounds} ...", flush=True)
            for fig in figures:
                fig.time_once()
    fresh = {}
    if not args.quick:
        print("first call in a fresh process with an empty numba cache (compiling) ...", flush=True)
        with tempfile.TemporaryDirectory(prefix="torquelab-numba-") as cache:
            for key, folder in (("empty_cache", cache), ("cached", cache)):
                try:
                    fresh[key] = first_call(folder)
                except Exception as exc:
                    fresh[key] = {"error": f"failed: {short_error(exc)}"}
    else:
        try:
            fresh["cached"] = first_call(None)
        except Exception as exc:
            fresh["cached"] = {"error": f"failed: {short_error(exc)}"}

    rows = rows_of(figures, reference_cpp)
    info["load_average_end"] = list(os.getloadavg())
    run = (f"panda, {T_FINAL:g} s at {1 / T:g} Hz, RK4 (4 forward dynamics per step), one thread; "
           f"best of {rounds} interleaved rounds")
    notes = compile_lines(cpp_builds, first, fresh)
    changed = source_digest() != digest
    if changed:
        notes.append("WARNING: torquelab's source files changed during this run: its figures mix versions; run it again")
    report = {"date": date, "commit": git_commit(), "command": "python benchmarks/run_all.py" + (" --quick" if args.quick else ""),
              "machine": info, "torquelab": str(pathlib.Path(tl.__file__).resolve().parent), "source_digest": digest,
              "source_changed_during_run": changed, "run": run, "quick": args.quick, "rounds": rounds,
              "ratios": f"'x bare': best steps/s over the bare Python loop's of the same law and run; "
                        f"'x C++': over the {reference_cpp} loop's",
              "rows": rows, "cpp_builds": cpp_builds, "first_calls_this_process_s": first, "first_call_fresh_process": fresh,
              "notes": notes, "markdown": markdown_table(rows), "wall_s": time.perf_counter() - started}
    print()
    print(run)
    print(f"{info['cpu']}, {info['cpus']} CPUs, load average {info['load_average_start'][0]:.2f} at the start, "
          f"{info['load_average_end'][0]:.2f} at the end; python {info['python']}, "
          + ", ".join(f"{k} {v}" for k, v in info["versions"].items() if v and k != "g++"))
    print(text_table(rows))
    print("check: max |q - q_bare| [rad] over the run, against the bare Python loop; x C++: against "
          + ("the linked C++ loop" if reference_cpp == "cpp-linked" else "the header-only C++ loop"))
    for line in notes:
        print(line)
    if args.markdown:
        print()
        print(report["markdown"])
    text = json.dumps(report, indent=2, default=lambda x: x.tolist() if isinstance(x, np.ndarray) else str(x))
    atomic_write(args.json, lambda fh: fh.write(text.encode()))
    print(f"written: {args.json} ({report['wall_s']:.0f} s)")


if __name__ == "__main__":
    main()
