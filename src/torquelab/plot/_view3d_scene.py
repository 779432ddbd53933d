"""What a 3-D view of a run shows, computed (no drawing here): the arm's parts, poses over time, paths.

An arm is a set of *parts* (a mesh, a box, a cylinder, a sphere), each fixed
in the frame of one joint (``data.oMi`` of the plant's Pinocchio model; joint
0 is the world). The view animates each joint's frame over the run and
leaves the parts at their fixed placements inside it, so a part's world pose
is ``oMi(t) @ placement``: the same composition Pinocchio's
``updateGeometryPlacements`` does.

Parts come from the robot's URDF visual geometry where the robot was built
from a URDF (``Robot.spec()`` says which file; the built-in panda and ur5
from example-robot-data's files, ``torquelab.robot.library.urdf_file``), its
meshes loaded by Pinocchio and decimated (:mod:`._meshes`). A DH robot, a
URDF with no visual geometry, or one whose meshes cannot be found gets
primitives sized from the links: a box from each joint to the next, a
cylinder along each joint's axis; the last case with a note saying why.
"""

from __future__ import annotations

import importlib.metadata
import os
from dataclasses import dataclass, field

import numpy as np

from ._meshes import decimate, vertex_normals

__all__ = ["Part", "RunFrames", "poses_at", "robot_parts", "run_frames", "MAX_FACES", "MAX_FRAMES", "FPS"]

MAX_FACES = 60_000  # triangles per arm after decimation: ~2 MB of page (float32 positions, normals, indices)
MAX_FRAMES = 2000  # key frames of an animation at most (long runs are sampled more sparsely)
FPS = 30  # key frames per second of run time at most
MAX_MESH_BYTES = 50_000_000  # one mesh file at most (example-robot-data's largest visual mesh: ~2 MB)
LIMIT_TOL = 1e-3  # rad (or m): a joint this close to a position limit, or past it, is drawn at its limit
_LINK_COLOR = (0.78, 0.78, 0.80, 1.0)  # primitives: links, light grey (as example-robot-data's meshes)
_JOINT_COLOR = (0.25, 0.25, 0.28, 1.0)  # primitives: joints


@dataclass(frozen=True, eq=False)
class Part:
    """One piece of the arm, fixed in a joint's frame.

    ``shape`` is ``"mesh"`` (``vertices`` (V, 3) [m], ``faces`` (F, 3),
    ``normals`` (V, 3)), ``"box"`` (``size`` = its three side lengths),
    ``"cylinder"`` (``size`` = (height, radius), along the placement's y axis
    as three.js draws one) or ``"sphere"`` (``size`` = (radius,)).
    """

    name: str
    joint: int
    placement: np.ndarray  # (4, 4) in the joint's frame
    shape: str
    size: tuple = ()
    color: tuple = _LINK_COLOR
    vertices: np.ndarray | None = field(default=None, repr=False)
    faces: np.ndarray | None = field(default=None, repr=False)
    normals: np.ndarray | None = field(default=None, repr=False)


def _se3(placement) -> np.ndarray:
    return np.array(placement.homogeneous, dtype=float)


def _y_to(axis: np.ndarray) -> np.ndarray:
    """A rotation taking the y axis to the unit vector ``axis``."""
    y = np.array([0.0, 1.0, 0.0])
    a = axis / np.linalg.norm(axis)
    v, c = np.cross(y, a), float(y @ a)
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1 + c)


def _pose(rotation: np.ndarray, translation) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = translation
    return out


def primitive_parts(robot) -> list[Part]:
    """Boxes and cylinders sized from the links: the arm of a DH robot, or of a URDF without meshes.

    Each joint gets a cylinder along its axis; each link a box from its joint's
    origin to the next joint's (the last to the tool frame), the base a box
    from the world origin to joint 1. Their thickness is a fixed fraction of
    the arm's reach (the sum of the link lengths).
    """
    import pinocchio as pin

    model = robot.pinocchio_model()
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    tool = model.frames[robot.frame_id()]
    ends: dict[int, list[np.ndarray]] = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        ends[model.parents[j]].append(np.array(model.jointPlacements[j].translation))
    ends[tool.parentJoint].append(np.array(tool.placement.translation))
    reach = sum(float(np.linalg.norm(e)) for es in ends.values() for e in es)
    width = max(0.04 * reach, 0.005)
    parts = []
    for j, segments in ends.items():
        for k, end in enumerate(segments):
            length = float(np.linalg.norm(end))
            if length < 1e-9:
                continue
            parts.append(Part(f"link{j}_{k}", j, _pose(_y_to(end), end / 2), "box", (width, length, width)))
    for j in range(1, model.njoints):
        motion = np.asarray(data.joints[j].S).reshape(6)  # the joint's motion axis in its own frame
        revolute = np.linalg.norm(motion[3:]) > 0
        axis = motion[3:] if revolute else motion[:3]
        size = (2.6 * width, 0.75 * width) if revolute else (2.6 * width, 0.45 * width)
        parts.append(Part(f"joint{j}", j, _pose(_y_to(axis), np.zeros(3)), "cylinder", size, _JOINT_COLOR))
    return parts


def _urdf_of(robot) -> tuple[str, dict[str, float], list[str]] | None:
    """(URDF path, locked joints, package folders) the robot was built from, or None (a DH robot)."""
    from ..robot import library

    spec = robot.spec()
    source = (spec or {}).get("source", {})
    if "library" in source:
        found = library.urdf_file(source["library"])
        if found is None:
            return None
        path, locked = found
    elif "urdf" in source:
        path = source["urdf"]
        locked = (source.get("options") or {}).get("locked_joints") or {}
        if not isinstance(locked, dict):
            locked = {j: 0.0 for j in locked}
    else:
        return None
    folders = [os.path.dirname(path), os.path.dirname(os.path.dirname(path))]
    try:
        folders.append(os.path.dirname(os.path.dirname(library.example_robot_data_dir())))
    except (FileNotFoundError, importlib.metadata.PackageNotFoundError):
        pass  # example-robot-data missing: package:// paths into it resolve nowhere (a note says so)
    return path, dict(locked), folders


def _mesh_arrays(geometry) -> tuple[np.ndarray, np.ndarray]:
    vertices = np.asarray(geometry.vertices(), dtype=float).reshape(-1, 3)
    tri = [geometry.tri_indices(i) for i in range(geometry.num_tris)]
    faces = np.array([[t[0], t[1], t[2]] for t in tri], dtype=np.int64).reshape(-1, 3)
    return vertices, faces


def _mesh_files(path: str, folders: list[str]) -> list[str]:
    """The visual mesh files a URDF names that can be found (as Pinocchio looks: ``package://`` in the folders,
    others from the URDF's folder)."""
    import xml.etree.ElementTree as ET

    from .._io import read_regular
    from ..robot._urdf import MAX_URDF_BYTES

    data = read_regular(path, MAX_URDF_BYTES, "URDF file")
    if b"<!ENTITY" in data:
        raise ValueError(f"{path} declares XML entities")
    found = []
    for mesh in ET.fromstring(data).iter("mesh"):
        name = mesh.get("filename") or ""
        if name.startswith("package://"):
            candidates = [os.path.join(d, name[len("package://"):]) for d in folders]
        else:
            name = name[len("file://"):] if name.startswith("file://") else name
            candidates = [os.path.join(os.path.dirname(path), name)]
        found += [c for c in candidates if os.path.lexists(c)][:1]
    return found


def _check_mesh_files(files: list[str]) -> None:
    """Refuse, before anything reads them, a mesh that is not a regular file (a pipe or a device would never
    end) or is larger than MAX_MESH_BYTES."""
    import stat

    for f in files:
        st = os.stat(f)
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(f"the mesh {f} is not a regular file")
        if st.st_size > MAX_MESH_BYTES:
            raise ValueError(f"the mesh {f} has {st.st_size:,} bytes, more than MAX_MESH_BYTES = {MAX_MESH_BYTES:,}")


def _visual_parts(robot, path: str, locked: dict, folders: list[str], max_faces: int) -> list[Part]:
    import coal
    import pinocchio as pin

    _check_mesh_files(_mesh_files(path, folders))
    full = pin.buildModelFromUrdf(path)
    geom = pin.buildGeomFromUrdf(full, path, pin.GeometryType.VISUAL, package_dirs=folders)
    if locked:
        q_ref = pin.neutral(full)
        for name, value in locked.items():
            q_ref[full.joints[full.getJointId(name)].idx_q] = float(value)
        full, geom = pin.buildReducedModel(full, geom, [full.getJointId(j) for j in locked], q_ref)
    model = robot.pinocchio_model()
    ids = {full.names[j]: (model.getJointId(full.names[j]) if j else 0) for j in range(full.njoints)}
    if any(i >= model.njoints for i in ids.values()):
        raise ValueError("the URDF's joints are not the robot's")
    raw = []
    for obj in geom.geometryObjects:
        g = obj.geometry
        joint = ids[full.names[obj.parentJoint]]
        placement = _se3(obj.placement)
        color = tuple(float(c) for c in obj.meshColor)
        if isinstance(g, coal.BVHModelBase):
            raw.append((obj.name, joint, placement, color, *_mesh_arrays(g)))
        elif isinstance(g, coal.Box):
            raw.append(Part(obj.name, joint, placement, "box", tuple(2 * np.asarray(g.halfSide)), color))
        elif isinstance(g, coal.Cylinder):  # along z in coal, along y in three.js
            turn = _pose(np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]), np.zeros(3))
            raw.append(Part(obj.name, joint, placement @ turn, "cylinder", (2 * g.halfLength, g.radius), color))
        elif isinstance(g, coal.Sphere):
            raw.append(Part(obj.name, joint, placement, "sphere", (g.radius,), color))
    total = sum(r[5].shape[0] for r in raw if not isinstance(r, Part)) or 1
    parts = []
    for r in raw:
        if isinstance(r, Part):
            parts.append(r)
            continue
        name, joint, placement, color, v, f = r
        v, f = decimate(v, f, max(12, int(max_faces * f.shape[0] / total)))
        parts.append(Part(name, joint, placement, "mesh", (), color, v, f, vertex_normals(v, f)))
    return parts


def robot_parts(robot, *, max_faces: int = MAX_FACES) -> tuple[list[Part], str | None]:
    """The arm's parts and a note (None, or why it is drawn with primitives when it has a URDF).

    Parameters
    ----------
    robot : Robot
    max_faces : int
        Triangles of all meshes together at most (shared in proportion to each mesh's count).

    Returns
    -------
    parts : list of Part
    note : str or None
    """
    source = _urdf_of(robot)
    if source is None:
        return primitive_parts(robot), None
    path, locked, folders = source
    try:
        parts = _visual_parts(robot, path, locked, folders, max_faces)
    except (ValueError, RuntimeError, OSError, SyntaxError) as exc:  # Pinocchio: "Mesh ... could not be found";
        # a file that changed since the robot was built (xml.etree's ParseError is a SyntaxError)
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return primitive_parts(robot), (f"The robot's visual meshes could not be loaded ({reason[:300]}); "
                                        "the arm is drawn with boxes and cylinders sized from its links.")
    if not parts:
        return primitive_parts(robot), None  # a URDF with no <visual>: nothing is missing, nothing to say
    return parts, None


@dataclass(frozen=True, eq=False)
class RunFrames:
    """A run sampled for the view: key frame times and the poses at them."""

    time: np.ndarray  # (F,) [s] from the run's start
    joints: np.ndarray  # (F, njoints, 4, 4): oMi, joint 0 the world (identity)
    tool: np.ndarray  # (F, 3) [m]: the tool frame's origin (a task run's: its frame's) from forward kinematics
    reference: np.ndarray | None  # (F, 3) [m]: the tool's reference path
    target: np.ndarray | None  # (F, 4, 4): a task run's desired pose of its frame
    at_limit: np.ndarray  # (F, n) bool: the joint at (within LIMIT_TOL of) or past a position limit
    tool_joint: int  # the joint the tool frame is fixed in
    tool_placement: np.ndarray  # (4, 4) the tool frame in that joint's frame
    index: np.ndarray  # (F,) the samples of the Result used


def frame_indices(t: np.ndarray, *, fps: int = FPS, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """Samples of ``t`` to use as key frames: at most ``fps`` per second of run time and ``max_frames``.

    The first and the last sample are always kept.
    """
    count = len(t)
    if count <= 1:
        return np.arange(count)
    span = float(t[-1] - t[0])
    wanted = int(min(count, max_frames, max(2, np.ceil(span * fps) + 1)))
    return np.unique(np.linspace(0, count - 1, wanted).round().astype(int))


def run_frames(result, robot, *, fps: int = FPS, max_frames: int = MAX_FRAMES) -> RunFrames:
    """The poses of ``robot``'s joints along ``result`` at key frames (:func:`frame_indices`).

    Samples with a non-finite q (the end of a run that blew up) are left out.
    """
    idx = frame_indices(result.t, fps=fps, max_frames=max_frames)
    q_des = target = None
    if result.reference_kind == "joint":
        q_des = result.q_des[idx]
    else:
        target = result.pose_des[idx]
    return poses_at(robot, result.t[idx], result.q[idx], q_des=q_des, target=target, frame=result.task_frame,
                    t0=float(result.t[0]), index=idx)


def poses_at(robot, t: np.ndarray, q: np.ndarray, *, q_des: np.ndarray | None = None,
             target: np.ndarray | None = None, frame: str | None = None, t0: float = 0.0,
             index: np.ndarray | None = None) -> RunFrames:
    """:class:`RunFrames` at the given samples: ``t`` (F,) [s], ``q`` (F, n), the reference as ``q_des``
    (F, n) or a task's desired pose ``target`` (F, 4, 4); ``frame`` the one the tool path follows (default
    the tool frame). Samples with a non-finite q are left out."""
    import pinocchio as pin

    index = np.arange(len(t)) if index is None else np.asarray(index)
    keep = np.all(np.isfinite(q), axis=1)
    if not keep.any():
        raise ValueError("result: has no sample with finite joint positions to draw")
    t, q, index = np.asarray(t)[keep], np.asarray(q)[keep], index[keep]
    model = robot.pinocchio_model()
    data = model.createData()
    fid = robot.frame_id(frame)  # a task run: the frame its law controlled; else the tool
    placement = model.frames[fid]
    joints = np.zeros((q.shape[0], model.njoints, 4, 4))
    tool = np.zeros((q.shape[0], 3))

    def tool_path(qs_all):
        out = np.zeros((qs_all.shape[0], 3))
        for s, qs in enumerate(qs_all):
            pin.forwardKinematics(model, data, qs)
            out[s] = pin.updateFramePlacement(model, data, fid).translation
        return out

    for s, qs in enumerate(q):
        pin.forwardKinematics(model, data, qs)
        for j in range(model.njoints):
            joints[s, j] = data.oMi[j].homogeneous
        tool[s] = pin.updateFramePlacement(model, data, fid).translation
    reference = None
    if q_des is not None:
        q_des = np.asarray(q_des)[keep]
        reference = tool_path(q_des) if np.all(np.isfinite(q_des)) else None
    if target is not None:
        target = np.array(target, dtype=float)[keep]
        reference = target[:, :3, 3]
    lower, upper = robot.position_limits
    at_limit = (q <= lower + LIMIT_TOL) | (q >= upper - LIMIT_TOL)
    return RunFrames(t - t0, joints, tool, reference, target, at_limit, int(placement.parentJoint),
                     _se3(placement.placement), index)
