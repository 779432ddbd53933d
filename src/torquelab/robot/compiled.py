"""The compiled face of a Robot: its model as arrays, and the kernels a compiled law calls (numba).

A compiled law's step (``torquelab.control.CompiledLaw``) receives its model as
a *kernel tuple*, made here by :func:`kernel` from a Robot (the law's own model;
the plant's when the law has none). Inside the step, call the functions of this
module on it (they are numba functions, also callable from Python):

``inverse(K, q, qd, qdd, out)``
    out = M qdd + C qd + B qd + f_c(qd) + g  [N m]
``gravity(K, q, out)``
    out = g(q), the torque that holds the arm still [N m]
``bias(K, q, qd, out)``
    out = C qd + B qd + f_c(qd) + g  [N m]
``forward(K, q, qd, u, out)``
    out = M^-1 (u - C qd - B qd - f_c(qd) - g)  [rad/s^2]
``mass(K, q, M)``
    M (n, n) = M(q), rigid bodies and rotor inertia [kg m^2]
``scratch(K)``
    an (8, n) float64 array the step may use freely (never read by the kernels)

All arrays are float64, C-contiguous, of shape (n,) unless said; ``out`` is
written, nothing else is. The convention is the robot's
(``M(q) qdd + C(q, qd) qd + B qd + f_c(qd) + g(q) = u``). The kernels are
torquelab's own RNEA, ABA and CRBA (Featherstone's, in Pinocchio's
local-frame form), equal to Pinocchio's to round-off on every built-in robot
(tests/robot/test_compiled_dynamics.py). They cover robots whose joints are all
one-degree-of-freedom revolute or prismatic joints (every Robot torquelab
builds); :func:`model_arrays` returns None for any other, and :func:`kernel`
raises.

The kernel tuple is ``(model, ws, tws, zero, tau, scratch, wbuf)``: the model
arrays, the RNEA/ABA workspace, the task-space workspace, a row of zeros, a
torque buffer, the step's scratch and the regressor buffer (2, 13 n). A kernel
is scratch memory: one per law, per rollout and per thread.
"""

from __future__ import annotations

import numpy as np

from .._jit import jit
from ._compiled_dynamics import crba as _crba
from ._compiled_dynamics import forward as _forward
from ._compiled_dynamics import inverse as _inverse
from ._compiled_dynamics import rnea as _rnea
from ._compiled_dynamics import task_workspace, workspace

__all__ = ["model_arrays", "kernel", "frame_arrays", "inverse", "gravity", "bias", "forward", "mass", "scratch",
           "make_kernel"]

_REVOLUTE = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}
_PRISMATIC = {"JointModelPX": (1.0, 0.0, 0.0), "JointModelPY": (0.0, 1.0, 0.0), "JointModelPZ": (0.0, 0.0, 1.0)}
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
    """The compiled kernels' model tuple of a Robot, or None when a joint is not covered.

    Read once from the robot's public Pinocchio model, damping and Coulomb
    friction. Every array is a fresh writable C-contiguous copy (numba
    compiles one signature for those).

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    tuple of ndarray or None
        ``(parent, jtype, frame, rot, trans, inertia, armature, a0, damping, coulomb)``
        (see ``torquelab.robot._compiled_dynamics``).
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



@jit
def make_kernel(model):
    """The kernel tuple of a model tuple (fresh scratch; what :func:`kernel` returns, built inside compiled code)."""
    n = model[0].shape[0]
    return (model, workspace(n), task_workspace(n), np.zeros(n), np.empty(n), np.zeros((8, n)),
            np.zeros((2, 13 * n)))


def kernel(robot) -> tuple:
    """The kernel tuple a compiled law's step gets for ``robot`` (see the module docstring).

    Parameters
    ----------
    robot : Robot
        All joints one-degree-of-freedom revolute or prismatic.

    Returns
    -------
    tuple

    Raises
    ------
    ValueError
        When a joint is of another kind (the compiled kernels do not cover it).
    """
    arrays = model_arrays(robot)
    if arrays is None:
        raise ValueError(f"robot {getattr(robot, 'name', robot)!r}: the compiled kernels cover one-degree-of-freedom "
                         "revolute and prismatic joints only, with finite inertias")
    return make_kernel(arrays)


def frame_arrays(robot, fid: int, frame_model: tuple):
    """(joint, Rf, pf): a frame's parent joint and its placement in the joint's turned axes, or None (world).

    Parameters
    ----------
    robot : Robot
    fid : int
        The frame's id (``robot.frame_id``).
    frame_model : tuple
        ``model_arrays(robot)``.
    """
    frame = robot.pinocchio_model().frames[fid]
    joint = int(frame.parentJoint) - 1
    if joint < 0:
        return None
    Q = frame_model[2][joint]
    return joint, np.ascontiguousarray(Q.T @ frame.placement.rotation), np.ascontiguousarray(
        Q.T @ frame.placement.translation)




@jit(inline="always")
def inverse(K, q, qd, qdd, out):
    """out (n,) = M qdd + C qd + B qd + f_c(qd) + g [N m] on kernel K."""
    _inverse(K[0], K[1], q, qd, qdd, out)


@jit(inline="always")
def gravity(K, q, out):
    """out (n,) = g(q) [N m], the torque that holds the arm still, on kernel K."""
    _rnea(K[0], K[1], q, K[3], K[3], out)


@jit(inline="always")
def bias(K, q, qd, out):
    """out (n,) = C qd + B qd + f_c(qd) + g [N m] on kernel K (inverse at qdd = 0)."""
    _inverse(K[0], K[1], q, qd, K[3], out)


@jit(inline="always")
def forward(K, q, qd, u, out):
    """out (n,) = M^-1 (u - C qd - B qd - f_c(qd) - g) [rad/s^2] on kernel K."""
    _forward(K[0], K[1], q, qd, u, K[4], out)


@jit(inline="always")
def mass(K, q, M):
    """M (n, n) = M(q) [kg m^2] (rigid bodies and rotor inertia) on kernel K."""
    _crba(K[0], K[1], q, M)


@jit(inline="always")
def scratch(K):
    """The (8, n) float64 scratch of kernel K, the step's to use."""
    return K[5]
