"""The compiled fast path of sampled-data runs: when it applies, and how a run is handed to it.

``simulate`` takes it by itself, with nothing to ask for, when every part of
the run is one it compiles (:func:`plan` says which, and returns None
otherwise, so the run takes the general loop of ``_loop.py`` as before):

- the plant and the law's own model: every joint a one-degree-of-freedom
  revolute or prismatic joint (Pinocchio's RX, RY, RZ, PX, PY, PZ,
  RevoluteUnaligned, PrismaticUnaligned);
- the law: exactly one of the classes PD, PDGravity, PID, ComputedTorque,
  ConstantTorque, RobustInverseDynamics, PassivityBasedRobust, SlotineLi
  (without ``projection``, whose discrete update projects onto the physical
  set), AdaptiveInverseDynamics, or VoltageDrive over one of those, on a
  joint reference; or TaskSpaceInverseDynamics / OperationalSpace with the
  geometric Jacobian (the analytic one runs the general loop) on a task
  reference (a subclass, or an instance whose ``controller`` was replaced,
  is a user's law);
- the reference: exactly Setpoint, PiecewisePolynomial or Sinusoid (joint),
  Circle, Line or PoseWaypoints (task);
- numba importable.

The compiled loop (``_compiled.sampled_loop``) performs the general loop's
operations in the same order (reference, law, voltage map, clipping, RK4 with
the torque held, the controller state's Euler step, the speed and finiteness
checks); the messages are written here, by the same functions the general
loop uses. What differs is the rigid-body dynamics (our RNEA and ABA in place
of Pinocchio's, equal to round-off: tests/robot/test_compiled_dynamics.py) and
the order of a few sums (a polynomial's Horner-free dot product, matrix
products as loops where NumPy calls BLAS, Y theta and Y' r without forming
Y), so a fast
run equals the general one to round-off amplified by the closed loop.
"""

from __future__ import annotations

import math
import os

import numpy as np

from ..control import (PD, PID, AdaptiveInverseDynamics, ComputedTorque, ConstantTorque, OperationalSpace,
                       PassivityBasedRobust, PDGravity, RobustInverseDynamics, SlotineLi, TaskSpaceInverseDynamics,
                       VoltageDrive)
from ..trajectory import Circle, Line, PiecewisePolynomial, PoseWaypoints, Setpoint, Sinusoid
from ..control import output_problems
from ._loop import LawFailure, Setup, blow_up, nonfinite_states

__all__ = ["model_arrays", "plan", "FastRun"]

_REVOLUTE = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}
_PRISMATIC = {"JointModelPX": (1.0, 0.0, 0.0), "JointModelPY": (0.0, 1.0, 0.0), "JointModelPZ": (0.0, 0.0, 1.0)}
_LAWS = (PD, PDGravity, PID, ComputedTorque, ConstantTorque, RobustInverseDynamics, PassivityBasedRobust,
         SlotineLi, TaskSpaceInverseDynamics, OperationalSpace, AdaptiveInverseDynamics)
_MODEL_LAWS = {PDGravity: 2, ComputedTorque: 4, RobustInverseDynamics: 5, PassivityBasedRobust: 6, SlotineLi: 7,
               TaskSpaceInverseDynamics: 8, OperationalSpace: 9, AdaptiveInverseDynamics: 10}
_TASK_LAWS = (TaskSpaceInverseDynamics, OperationalSpace)
_REFERENCES = (Setpoint, PiecewisePolynomial, Sinusoid, Circle, Line, PoseWaypoints)
_ANTI_WINDUP = {"back_calculation": 0, "clamping": 1, "none": 2}
_WRAP = 1e300  # |omega t| beyond this: the Sinusoid reduces t modulo its periods; not compiled
_PIECES = 200  # a watched run goes in at least this many pieces (a stop request is seen between them)


def _numba_available() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


# entry (r, c), r <= c, of a symmetric 6 x 6 matrix in the packed (21,) rows of the compiled kernels
_UPPER = np.triu_indices(6)


def _packed(M: np.ndarray) -> np.ndarray:
    """The upper triangle of a symmetric 6 x 6 matrix, row by row (21,)."""
    return np.ascontiguousarray(0.5 * (M + M.T)[_UPPER])


def _z_frame(u: np.ndarray) -> np.ndarray:
    """A rotation Q whose third column is the unit axis u (so the joint turns about z of the frame F Q).

    Axis-aligned axes get a signed permutation (exact: no round-off enters the
    model); others a Gram-Schmidt completion.
    """
    u = np.asarray(u, dtype=float)
    u = u / np.linalg.norm(u)
    j = int(np.argmax(np.abs(u)))
    if abs(abs(u[j]) - 1.0) == 0.0:
        a = np.zeros(3)
        a[(j + 1) % 3] = 1.0
    else:
        a = np.eye(3)[int(np.argmin(np.abs(u)))]
        a = a - (a @ u) * u
        a /= np.linalg.norm(a)
    return np.column_stack([a, np.cross(u, a), u])


def model_arrays(robot) -> tuple | None:
    """The compiled kernels' model tuple of a Robot (see ``_compiled``), or None when a joint is not covered.

    Read once from the robot's public Pinocchio model, damping and Coulomb
    friction. Every array is a fresh writable C-contiguous copy (numba
    compiles one signature for those).
    """
    model = robot.pinocchio_model()
    n = robot.n
    if model.njoints != n + 1 or model.nq != n or model.nv != n:
        return None
    parent = np.empty(n, dtype=np.int64)
    jtype = np.empty(n, dtype=np.int64)
    frame, rot, trans = np.empty((n, 3, 3)), np.empty((n, 3, 3)), np.empty((n, 3))
    inertia, armature = np.empty((n, 21)), np.empty(n)
    arm = np.asarray(model.armature, dtype=float)
    for i in range(1, n + 1):
        joint = model.joints[i]
        name = joint.shortname()
        if joint.nv != 1 or joint.nq != 1 or joint.idx_v != i - 1 or joint.idx_q != i - 1:
            return None
        if name in _REVOLUTE or name in _PRISMATIC:
            u = np.array(_REVOLUTE.get(name) or _PRISMATIC[name])
            jtype[i - 1] = 0 if name in _REVOLUTE else 1
        elif name in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
            u = np.array(joint.extract().axis, dtype=float)
            jtype[i - 1] = 0 if name == "JointModelRevoluteUnaligned" else 1
        else:
            return None
        k = model.parents[i] - 1
        parent[i - 1] = k
        Q = _z_frame(u)
        Qp = frame[k] if k >= 0 else np.eye(3)
        placement = model.jointPlacements[i]
        frame[i - 1] = Q
        rot[i - 1] = Qp.T @ placement.rotation @ Q
        trans[i - 1] = Qp.T @ placement.translation
        X = np.zeros((6, 6))
        X[:3, :3] = X[3:, 3:] = Q
        inertia[i - 1] = _packed(X.T @ model.inertias[i].matrix() @ X)
        armature[i - 1] = arm[i - 1]
    a0 = np.zeros(6)
    a0[:3] = -np.asarray(model.gravity.linear, dtype=float)
    damping = np.array(np.diag(robot.damping), dtype=float)
    coulomb = np.array(robot.coulomb, dtype=float)
    arrays = (parent, jtype, frame, rot, trans, inertia, armature, a0, damping, coulomb)
    if not all(np.all(np.isfinite(a)) for a in arrays[2:]):
        return None
    return arrays


def _flat(*parts) -> np.ndarray:
    return np.ascontiguousarray(np.concatenate([np.ravel(np.asarray(p, dtype=float)) for p in parts]))


def _law_arrays(law, n: int, plant_arrays: tuple):
    """(code, gains (7, n), extra (flat), anti-windup code, PID limited, drive, law model tuple) or None.

    ``extra`` holds the matrix gains and parameters of the robust and
    passivity-based laws in the layout ``_compiled._law`` reads.
    """
    drive = type(law) is VoltageDrive
    inner = law.torque_controller if drive else law
    cls = type(inner)
    if cls not in _LAWS or _patched(inner) or (drive and _patched(law)):
        return None
    if cls is SlotineLi and inner.projection:
        return None  # a discrete update with a projection (eigendecompositions): the general loop
    gains = np.zeros((7, n))
    gains[6] = 1.0 / law.gain if drive else 1.0  # as VoltageDrive computes it
    extra = np.zeros(1)
    aw, limited, model = 0, False, plant_arrays
    if cls is ConstantTorque:
        code = 0
        gains[5] = inner.u0
    elif cls is PID:
        code = 3
        gains[0], gains[1], gains[2] = inner.kp, inner.kd, inner.ki
        limited = inner.u_max is not None
        if limited:
            gains[3] = inner.u_max
            gains[4] = 1.0 / (inner.ki * inner.tracking_time)  # as PID computes it
        aw = _ANTI_WINDUP[inner.anti_windup]
    elif cls is PD:
        code = 1
        gains[0], gains[1] = inner.kp, inner.kd
    else:
        code = _MODEL_LAWS[cls]
        if cls in (PDGravity, ComputedTorque):
            gains[0], gains[1] = inner.kp, inner.kd
        elif cls is RobustInverseDynamics:
            extra = _flat(inner.kp, inner.kd, inner.P[n:], [inner.rho, inner.epsilon])
        elif cls is PassivityBasedRobust:
            extra = _flat(inner.lam, inner.kd, inner.theta0, [inner.rho, inner.epsilon])
        elif cls is SlotineLi:
            extra = _flat(inner.lam, inner.kd, _gamma_rows(inner.gamma_inverse))
        elif cls is AdaptiveInverseDynamics:
            extra = _flat(inner.kp, inner.kd, inner.P[n:], [inner.tau], _gamma_rows(inner.gamma_inverse))
        model = model_arrays(inner.model)
        if model is None:
            return None
        if cls in _TASK_LAWS:
            extra = _task_law_arrays(inner, n, model)
            if extra is None:
                return None
    return code, gains, extra, aw, limited, drive, model


def _gamma_rows(gamma_inverse: np.ndarray) -> np.ndarray:
    """``_compiled._gamma_apply``'s layout: 1 and the diagonal of a diagonal Gamma^-1, else 0 and the matrix."""
    G = np.asarray(gamma_inverse, dtype=float)
    if np.count_nonzero(G - np.diag(np.diag(G))) == 0:
        return np.concatenate([[1.0], np.diag(G)])
    return np.concatenate([[0.0], G.ravel()])


def _task_law_arrays(law, n: int, model: tuple) -> np.ndarray | None:
    """``_compiled._task_law``'s extra row of a task-space law, or None (the analytic Jacobian; a world frame)."""
    if law.jacobian != "geometric":
        return None  # Euler-angle rates: the general loop
    where = _frame_arrays(law.model, law.model.frame_id(law.frame), model)
    if where is None:
        return None
    joint, Rf, pf = where
    d = 3 if law.position_only else 6
    K0, K1 = np.zeros((6, 6)), np.zeros((6, 6))
    for K, gain in ((K0, law.kp), (K1, law.kd)):
        K[:d, :d] = gain if np.ndim(gain) == 2 else np.diag(gain)
    posture = np.zeros(n) if law.posture is None else law.posture
    head = [joint, d, law.damping, law.posture is not None]
    return _flat(head, Rf, pf, K0, K1, posture,
                 law.k_posture, 2.0 * np.sqrt(law.k_posture))  # as _TaskLaw computes its posture damping


def _reference_arrays(reference, n: int, t_final: float):
    """(kind code, q_des (n,), breaks, stacked (K, 3 n, d + 1), hold (2, n), sine (4, 3, n), task rows) or None."""
    cls = type(reference)
    if cls not in _REFERENCES or "evaluate" in vars(reference) or "__call__" in vars(reference):
        return None
    ref_q, breaks, stacked = np.zeros(n), np.zeros(2), np.zeros((1, 3 * n, 1))
    hold, sine, task = np.zeros((2, n)), np.zeros((4, 3, n)), np.zeros((1, 24))
    if cls is Circle:
        u, v = reference.basis
        R = np.eye(3) if reference.rotation is None else reference.rotation
        task = _flat(reference.center, [reference.radius], u, v, [reference.angular_rate, reference.start_angle],
                     R).reshape(1, -1)
        return 3, ref_q, breaks, stacked, hold, sine, task
    if cls in (Line, PoseWaypoints):
        segments = reference.segments
        task = np.stack([_flat(s.p0, s.dp, s.R0, s.phi, s.w, [s.t0, s.T, s.profile == "cubic"]) for s in segments])
        breaks = np.array([s.t0 for s in segments] + [segments[-1].t0 + segments[-1].T])
        if cls is PoseWaypoints:
            breaks = np.array(reference.times, dtype=float)  # the times PoseWaypoints searches
        return 4, ref_q, breaks, stacked, hold, sine, task
    if cls is Setpoint:
        kind = 0
        ref_q = np.array(reference.q_des, dtype=float)
    elif cls is PiecewisePolynomial:
        kind = 1
        c = np.asarray(reference.coefficients, dtype=float)
        K, d1, _ = c.shape
        deriv = np.zeros((3, K, d1, n))
        deriv[0] = c
        for r in (1, 2):  # the r-th derivative's coefficients: perm(i, r) c_i at power i - r
            for i in range(r, d1):
                deriv[r, :, i - r] = float(np.prod(np.arange(i - r + 1, i + 1))) * c[:, i]
        stacked = np.ascontiguousarray(deriv.transpose(1, 0, 3, 2).reshape(K, 3 * n, d1))
        breaks = np.array(reference.breaks, dtype=float)
        hold = np.array([reference.q_start, reference.q_end], dtype=float)
    else:
        kind = 2
        omega = 2.0 * np.pi * np.asarray(reference.frequency, dtype=float)
        if float(np.max(omega)) * t_final > _WRAP:
            return None
        a = np.asarray(reference.amplitude, dtype=float)
        p = np.fmod(np.asarray(reference.phase, dtype=float), 2.0 * np.pi)
        sine[0] = np.stack([a, a * omega, a * omega**2])
        sine[1] = np.stack([omega, omega, omega])
        sine[2] = np.stack([p, p + 0.5 * np.pi, p + np.pi])
        sine[3, 0] = reference.offset
    return kind, ref_q, breaks, stacked, hold, sine, task


class FastRun:
    """A sampled run the compiled loop can take: the arrays it needs, read once from the run's parts."""

    def __init__(self, setup: Setup, plant_arrays, law, ref, watcher=None) -> None:
        self.setup = setup
        self.plant_arrays = plant_arrays
        self.law = law
        self.ref = ref
        self.watcher = watcher

    def _task_log(self, period, K: int) -> None:
        """The tool's logged pose and sigma_min of the plant, computed by the compiled kinematics."""
        from ._compiled import task_log

        task = self.setup.task
        where = _frame_arrays(self.setup.plant, task.fid, self.plant_arrays)
        if where is None:
            return  # TaskRun.log computes them
        poses, sigma = np.empty((K, 4, 4)), np.empty(K)
        task_log(self.plant_arrays, period.q, K, where[0], where[1], where[2], task.rows, poses, sigma)
        period.task_log = (poses, sigma)

    def _watched(self, piece, state, K: int, T: float, out):
        """The run in pieces (see :func:`plan`): at most 1/200 of the run each, cut at the watcher's report times.

        Before each piece, a stop request ends the run with a NaN output at the
        piece's first sample (as the watcher's ``controller`` answers on the
        general loop from the first sample after the request; a request made
        while a piece runs, by a signal, is seen at the piece's end, so at most
        1/200 of the run later). ``report(t)`` comes at the first sample at or
        after ``next_report()``, before that sample runs, where the watcher as
        a law would report; a stop asked for there (inside the progress
        callback) lets that sample run and ends the run at the next, as on the
        general loop. A run in pieces is the run in one.
        """
        watcher = self.watcher
        chunk = max(1, math.ceil(K / _PIECES))
        k, steps = 0, 0

        def stop_at(k: int, state, steps: int):
            """The run ends at sample k with the NaN output of a stopped watcher."""
            watcher.stopped(k * T)
            status, last, done = piece(k, k + 1, state, True)
            return status, last, steps + done

        while True:
            if watcher.stop_requested():  # as the watcher's controller at sample k: NaN from here
                return stop_at(k, state, steps)
            nxt = watcher.next_report()
            due = math.isfinite(nxt)
            if due and nxt <= k * T:  # k is the first sample at or after the report time
                stop = watcher.report(k * T)
                status, last, done = piece(k, k + 1, state)  # the reporting sample runs
                steps += done
                if status != 0 or k + 1 == K:
                    return status, last, steps
                state = tuple(a.copy() for a in out)
                k += 1
                if stop:  # asked for inside the report: the next sample ends the run
                    return stop_at(k, state, steps)
                continue
            b = min(K, k + chunk)
            if due and nxt < b * T:  # end the piece at the first sample at or after the report time
                b = max(k + 1, min(b, math.ceil(nxt / T) - 1))
                while b * T < nxt:
                    b += 1
                while b > k + 1 and (b - 1) * T >= nxt:
                    b -= 1
            status, last, done = piece(k, b, state)
            steps += done
            if status != 0 or b == K:
                return status, last, steps
            state = tuple(a.copy() for a in out)
            k = b

    def run(self, period, K: int, q0, qd0, T: float, substeps: int, max_speed: float):
        """Run ``K`` samples into ``period``'s logs; ``(last, success, status, message, steps, q, v, z)``.

        The same tuple, messages and logs as the general loop of ``_simulate``.
        """
        from ._compiled import sampled_loop

        s = self.setup
        n, n_z = s.n, s.n_z
        code, gains, extra, aw, pid_limited, drive, law_model = self.law
        gain = np.ones(n) if s.gain is None else np.array(s.gain, dtype=float)
        lo, hi = np.array(-s.u_lim, dtype=float), np.array(s.u_lim, dtype=float)
        q_out, v_out, z_out = np.empty(n), np.empty(n), np.empty(n_z)
        law_u, law_z = np.empty(n), np.empty(n_z)
        ref = period.ref
        if s.kind == "task":  # the pose log (K, 4, 4) is written as (K, 16) rows
            logs = (ref["pose"].reshape(ref["pose"].shape[0], 16), ref["velocity"], ref["acceleration"])
        else:
            logs = (ref["q"], ref["qd"], ref["qdd"])
        def piece(k0: int, k1: int, state, stop_first: bool = False):
            return sampled_loop(
                self.plant_arrays, law_model, code, gains, extra, aw, pid_limited, drive, gain, *self.ref,
                lo, hi, s.limited, K, float(T), int(substeps), float(max_speed), *state,
                period.t, period.q, period.qd, period.u, period.u_cmd, period.z, *logs,
                q_out, v_out, z_out, law_u, law_z, k0, k1, stop_first)

        state = (np.array(q0, dtype=float), np.array(qd0, dtype=float), np.array(s.z0, dtype=float))
        announce = getattr(self.watcher, "announce", None)
        if callable(announce) and _cold():
            announce(COMPILING)
        if self.watcher is None:
            status, last, steps = piece(0, K, state)
        else:
            status, last, steps = self._watched(piece, state, K, T, (q_out, v_out, z_out))
        if s.kind == "task":
            self._task_log(period, last + 1)
        success, message = True, f"reached t = {(K - 1) * T:g} s"
        if status == 1:
            t = last * T
            what = blow_up(q_out, v_out, z_out, max_speed, s.state_names)
            success, message = False, f"blow-up between t = {t:g} s and t = {t + T:g} s: {what}"
        elif status == 2:
            t = last * T
            failure = LawFailure(t, "; ".join(output_problems((law_u, law_z), n, n_z))
                                 + nonfinite_states(s.state_names, law_z, z_out))
            success = False
            message = f"controller returned a non-finite output at t = {t:g} s ({failure.text})"
        return last, success, status, message, steps, q_out, v_out, z_out


COMPILING = ("compiling the simulator's fast loop (numba; once after an install, about a minute on two cores; "
             "later runs load it from disk)")


def _cold() -> bool:
    """Will the next compiled run compile first (nothing loaded in this process, nothing fresh in numba's cache)?"""
    from . import _compiled

    loop = _compiled.sampled_loop
    if loop.signatures:
        return False
    try:  # numba's own cache files: the index of this function, newer than its source
        index = loop._cache._cache_file._index_path
        return not (os.path.exists(index) and os.path.getmtime(index) >= os.path.getmtime(_compiled.__file__))
    except (AttributeError, OSError):  # another numba layout: say nothing rather than something wrong
        return False


def _frame_arrays(robot, fid: int, frame_model: tuple):
    """(joint, Rf, pf): a frame's parent joint and its placement in the joint's turned axes, or None (world)."""
    frame = robot.pinocchio_model().frames[fid]
    joint = int(frame.parentJoint) - 1
    if joint < 0:
        return None
    Q = frame_model[2][joint]
    return joint, np.ascontiguousarray(Q.T @ frame.placement.rotation), np.ascontiguousarray(
        Q.T @ frame.placement.translation)


def plan(setup: Setup, t_final: float, T: float) -> FastRun | None:
    """The compiled run of ``setup``, or None when a part is not covered (the general loop runs).

    An experiment's wrappers are seen through by duck typing (sim does not
    import experiment): a watcher (``watched_law``, ``next_report``,
    ``report``, ``stopped``: progress and Ctrl-C), then an input disturbance
    (``input_disturbance``, ``inner``), then noisy measurements
    (``measurement_noise``, ``inner``); each is compiled around the law.

    Parameters
    ----------
    setup : Setup
        The run's checked ingredients.
    t_final : float
        End time [s] (a Sinusoid whose phase would need reducing is not compiled).
    T : float
        The control period [s].
    """
    if setup.update != "continuous" or not _numba_available():
        return None
    plant_arrays = model_arrays(setup.plant)
    if plant_arrays is None:
        return None
    controller, watcher = setup.controller, None
    if _wrapper(controller, "watched_law"):
        watcher, controller = controller, controller.watched_law  # a watcher (progress, stop) around a law
    n = setup.n
    dist, dscale = np.zeros((0, 4, n)), np.ones(n)
    noise_q, noise_qd, enc = np.zeros((0, n)), np.zeros((0, n)), np.zeros(2)
    if _wrapper(controller, "input_disturbance"):  # experiment._wrappers.Disturbed: u + scale d(t)
        hook = controller.input_disturbance
        if hook is None:  # a disturbance of the wrapper's that it cannot describe by its terms
            return None
        terms, scale = hook
        dist = _disturbance_rows(terms, n)
        if scale is not None:
            dscale = np.array(scale, dtype=float)
        controller = controller.inner
    if _wrapper(controller, "measurement_noise"):  # experiment._wrappers.Measured: noisy, quantised q and qd
        hook = controller.measurement_noise
        if hook is None:
            return None
        T_noise, noise_q, noise_qd, dq, dqd = hook
        if T_noise != T:
            return None
        enc = np.array([dq, dqd], dtype=float)
        controller = controller.inner
    law = _law_arrays(controller, n, plant_arrays)
    if law is None:
        return None
    ref = _reference_arrays(setup.reference, n, t_final)
    if ref is None:
        return None
    wrappers = (dist, dscale, np.ascontiguousarray(noise_q, dtype=float), np.ascontiguousarray(noise_qd, dtype=float),
                enc)
    return FastRun(setup, plant_arrays, law, ref + wrappers, watcher)


def _patched(obj) -> bool:
    """Does an instance attribute of ``obj`` replace a method (or property) of its class?

    The compiled loop reproduces the class's code, so an instance whose
    ``controller`` (or ``task_acceleration``, ``measure``, ...) was replaced
    is a user's law: the general loop runs it.
    """
    cls = type(obj)
    return any(callable(getattr(cls, name, None)) or isinstance(getattr(cls, name, None), property)
               for name in vars(obj))


def _wrapper(controller, hook: str) -> bool:
    """Is ``controller`` exactly a wrapper class that defines ``hook`` (not a subclass, no replaced method)?

    A subclass may change what the wrapper does, so, as for the laws, only the
    class that declares the hook is compiled; anything else is a user's law.
    """
    return hook in type(controller).__dict__ and not _patched(controller)


def _disturbance_rows(terms, n: int) -> np.ndarray:
    """The (m, 4, n) rows of ``_compiled.sampled_loop``'s ``dist`` from Disturbance terms."""
    rows = np.zeros((len(terms), 4, n))
    for m, term in enumerate(terms):
        kind = term[0]
        rows[m, 1] = term[1]
        if kind == "constant":
            rows[m, 0] = 0.0
        elif kind == "step":
            rows[m, 0] = 1.0
            rows[m, 2] = term[2]
            rows[m, 3] = np.inf if term[3] is None else term[3]
        else:
            rows[m, 0] = 2.0
            rows[m, 2], rows[m, 3] = term[2], term[3]
    return rows

