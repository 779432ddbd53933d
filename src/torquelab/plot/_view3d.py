"""A 3-D view of a run: the arm with its meshes, animated, in one self-contained HTML page (meshcat's viewer).

The page is meshcat's own static viewer without its server: the bundled
three.js viewer (``meshcat/viewer/dist/main.min.js``) inlined, and the scene
as meshcat commands (``SetObject``, ``SetTransform``, ``SetAnimation``,
msgpack-packed, base64 in the page) that ``viewer.handle_command_bytearray``
replays on load. Nothing is fetched: the page opens offline and passes a
``default-src 'none'`` Content-Security-Policy.

Scene layout (meshcat paths): ``/torquelab/<run>/robot/j<k>`` is joint k's
frame (``oMi``, animated), each part of the arm a child of the joint it is
fixed in, ``.../j<k>/tool`` the tool frame (a small triad, fixed in its
joint: its drawn position is the chain of animated joint frames, which the
browser test compares with forward kinematics), ``.../j<k>/limit`` a red
sphere shown while joint k is at a position limit; ``/torquelab/<run>/paths``
the tool's actual and reference paths, ``/torquelab/<run>/target`` a task
run's desired frame. Animation times are the run's time from its start [s].

The page's own controls (play/pause, a time slider) drive meshcat's
animator; meshcat's panel (top right) has the same and every part's
visibility. ``#t=SECONDS`` in the page's address opens it paused at that
time; ``#probe=T1,T2,...`` writes, for each of those times and each run, the
drawn tool position read from the scene graph and the joints whose limit
sphere is shown, into ``<pre id="tl-probe">`` as JSON (what the browser test
reads back).
"""

from __future__ import annotations

import base64
import json
import os
import re
from collections.abc import Mapping
from html import escape

import numpy as np

from .._io import atomic_write
from ._view3d_page import LIMIT_COLOR, PATH_COLORS, view3d_page
from ._view3d_scene import FPS, MAX_FACES, MAX_FRAMES, frame_indices, poses_at, robot_parts, run_frames

__all__ = ["ArmParts", "View3D", "arm_parts", "view3d", "view3d_samples"]


_GHOST_OPACITY = 0.35  # the second and later runs of a ghosted comparison
_LATER_FACES_DIVISOR = 4  # and their meshes have a quarter of the first arm's triangles (a page of 4 Pandas: ~5 MB)


def _coarser(parts, max_faces: int) -> list:
    """``parts`` with their meshes decimated further, to ``max_faces`` triangles together."""
    import dataclasses

    from ._meshes import decimate, vertex_normals

    total = sum(p.faces.shape[0] for p in parts if p.shape == "mesh") or 1
    out = []
    for p in parts:
        if p.shape == "mesh":
            v, f = decimate(p.vertices, p.faces, max(12, int(max_faces * p.faces.shape[0] / total)))
            p = dataclasses.replace(p, vertices=v, faces=f, normals=vertex_normals(v, f))
        out.append(p)
    return out


def _hex(color) -> int:
    if isinstance(color, str):
        return int(color.lstrip("#"), 16)
    r, g, b = (int(round(255 * float(c))) for c in color[:3])
    return (r << 16) | (g << 8) | b


class _Ids:
    """Deterministic uuids for meshcat's scene elements (its own are uuid1: time and the host's MAC address)."""

    def __init__(self) -> None:
        self.count = 0

    def __call__(self, *elements):
        for e in elements:
            self.count += 1
            e.uuid = f"tl-{self.count:06d}"
        return elements[0]


def _mesh_geometry(part, ids):
    import meshcat.geometry as mg

    class NormalMesh(mg.TriangularMeshGeometry):
        """meshcat's triangle mesh with its vertex normals (three.js draws one without them unlit)."""

        def lower(self, object_data):
            out = super().lower(object_data)
            out["data"]["attributes"]["normal"] = mg.pack_numpy_array(part.normals.astype(np.float32).T)
            return out

    return ids(NormalMesh(part.vertices, part.faces))


def _part_object(part, ids, opacity: float):
    import meshcat.geometry as mg

    if part.shape == "mesh":
        geometry = _mesh_geometry(part, ids)
    elif part.shape == "box":
        geometry = ids(mg.Box(list(part.size)))
    elif part.shape == "cylinder":
        geometry = ids(mg.Cylinder(float(part.size[0]), float(part.size[1])))
    else:
        geometry = ids(mg.Sphere(float(part.size[0])))
    alpha = float(part.color[3]) * opacity if len(part.color) > 3 else opacity
    material = ids(mg.MeshPhongMaterial(color=_hex(part.color), opacity=alpha))
    return ids(mg.Mesh(geometry, material))


def _line(points: np.ndarray, color: int, ids):
    import meshcat.geometry as mg

    geometry = ids(mg.PointsGeometry(np.asarray(points, dtype=np.float32).T))
    return ids(mg.Line(geometry, ids(mg.LineBasicMaterial(color=color))))


def _triad(scale: float, ids):
    import meshcat.geometry as mg

    obj = mg.triad(scale)
    return ids(obj, obj.geometry, obj.material)


def _quaternions(rotations: np.ndarray) -> np.ndarray:
    """(F, 4) quaternions (x, y, z, w) of rotation matrices (F, 3, 3), sign-continuous along F."""
    from scipy.spatial.transform import Rotation

    quat = Rotation.from_matrix(rotations).as_quat()
    for k in range(1, quat.shape[0]):  # the same rotation, the nearer sign: slerp between keys takes the short way
        if quat[k] @ quat[k - 1] < 0:
            quat[k] = -quat[k]
    return quat


def _track(name: str, kind: str, times, values):
    from meshcat.animation import AnimationTrack

    return AnimationTrack(name, kind, frames=[float(t) for t in times], values=values)


def _changes(times: np.ndarray, flags: np.ndarray):
    """Key frames of a boolean track: the first frame and each change."""
    keep = np.r_[True, flags[1:] != flags[:-1]]
    return times[keep], [bool(f) for f in flags[keep]]


class _Builder:
    """The meshcat commands of a view: one run after another, then one animation of them all."""

    def __init__(self) -> None:
        from meshcat.animation import Animation

        self.ids = _Ids()
        self.commands: list = []
        self.animation = Animation(default_framerate=1)  # key frame "times" are then seconds
        self.duration = 0.0
        self.reach = 0.2
        self.lo, self.hi = np.full(3, np.inf), np.full(3, -np.inf)  # [m] what the arms sweep, in the world

    def clip(self, path):
        from meshcat.animation import AnimationClip

        clip = AnimationClip(fps=1)
        self.animation.clips[path] = clip
        return clip

    def add_run(self, key: str, frames, parts, *, offset: np.ndarray, opacity: float) -> dict:
        """Add one run's arm (``parts``), animated along ``frames`` (:class:`RunFrames`), at ``offset`` [m]."""
        from meshcat.commands import SetObject, SetTransform
        from meshcat.path import Path

        root = ("torquelab", key)
        self.commands.append(SetTransform(np.vstack([np.c_[np.eye(3), offset], [0, 0, 0, 1]]), Path(root)))
        points = frames.joints[:, :, :3, 3].reshape(-1, 3)
        self.reach = max(self.reach, float(np.abs(points).max()), float(np.abs(frames.tool).max()))
        seen = np.vstack([points, frames.tool]) + offset
        self.lo = np.minimum(self.lo, seen.min(axis=0))
        self.hi = np.maximum(self.hi, seen.max(axis=0))
        joint_path = {j: Path(root + ("robot", f"j{j}")) for j in range(frames.joints.shape[1])}
        for part in parts:
            path = joint_path[part.joint].append(re.sub(r"[^A-Za-z0-9_.-]", "_", part.name))
            self.commands.append(SetObject(_part_object(part, self.ids, opacity), path=path))
            self.commands.append(SetTransform(part.placement, path))
        scale = max(0.05, 0.08 * self.reach)
        tool_path = joint_path[frames.tool_joint].append("tool")
        self.commands.append(SetObject(_triad(scale, self.ids), path=tool_path))
        self.commands.append(SetTransform(frames.tool_placement, tool_path))
        times = frames.time
        self.duration = max(self.duration, float(times[-1]))
        for j in range(1, frames.joints.shape[1]):
            clip = self.clip(joint_path[j])
            clip.tracks["position"] = _track("position", "vector3", times, frames.joints[:, j, :3, 3].tolist())
            clip.tracks["quaternion"] = _track("quaternion", "quaternion", times,
                                               _quaternions(frames.joints[:, j, :3, :3]).tolist())
        limits = self._limits(frames, joint_path, scale)
        paths = Path(root + ("paths",))
        actual = _line(frames.tool, _hex(PATH_COLORS[0]), self.ids)
        self.commands.append(SetObject(actual, path=paths.append("actual")))
        if frames.reference is not None:
            self.commands.append(SetObject(_line(frames.reference, _hex(PATH_COLORS[1]), self.ids),
                                           path=paths.append("reference")))
        if frames.target is not None:
            target = Path(root + ("target",))
            self.commands.append(SetObject(_triad(1.6 * scale, self.ids), path=target))
            clip = self.clip(target)
            clip.tracks["position"] = _track("position", "vector3", times, frames.target[:, :3, 3].tolist())
            clip.tracks["quaternion"] = _track("quaternion", "quaternion", times,
                                               _quaternions(frames.target[:, :3, :3]).tolist())
        return {"tool": list(tool_path.entries), "frames": int(times.shape[0]), "limits": limits}

    def _limits(self, frames, joint_path, scale: float) -> dict[str, list[str]]:
        """The spheres of the joints that reach a limit, shown only then; returns ``{joint index: path}``."""
        import meshcat.geometry as mg
        from meshcat.commands import SetObject, SetProperty

        out = {}
        for k in range(frames.at_limit.shape[1]):
            flags = frames.at_limit[:, k]
            if not flags.any():
                continue  # never at a limit: nothing to draw
            path = joint_path[k + 1].append("limit")
            sphere = self.ids(mg.Mesh(self.ids(mg.Sphere(0.5 * scale)),
                                      self.ids(mg.MeshPhongMaterial(color=LIMIT_COLOR, opacity=0.75))))
            self.commands.append(SetObject(sphere, path=path))
            self.commands.append(SetProperty("visible", bool(flags[0]), path))
            times, values = _changes(frames.time, flags)
            clip = self.clip(path)
            clip.tracks["visible"] = _track("visible", "bool", times, values)
            out[str(k)] = list(path.entries)
        return out

    def camera_target(self) -> tuple[list[float], float]:
        """(The middle of what the arms sweep in three.js's y-up frame, the distance scale [m])."""
        if not np.all(np.isfinite(self.lo)):
            return [0.0, 0.0, 0.0], self.reach
        c = (self.lo + self.hi) / 2
        size = float(np.max(self.hi - self.lo))
        return [float(c[0]), float(c[2]), float(-c[1])], max(0.3, 0.9 * size)

    def packed(self) -> list[str]:
        import umsgpack
        from meshcat.commands import SetAnimation, SetProperty
        from meshcat.path import Path

        target, r = self.camera_target()
        # meshcat's camera frame is three.js's, y up: from the middle of what the arms sweep, 1.5 r along x,
        # 1.2 r along -y and 0.9 r up
        camera = SetProperty("position", [target[0] + 1.5 * r, target[1] + 0.9 * r, target[2] + 1.2 * r],
                             Path(("Cameras", "default", "rotated", "<object>")))
        commands = self.commands + [camera]
        if self.animation.clips:
            commands.append(SetAnimation(self.animation, play=True, repetitions=1))
        return [base64.b64encode(umsgpack.packb(c.lower(), force_float_precision="single")).decode()
                for c in commands]


class View3D:
    """A 3-D view of one or more runs: an HTML page (``.html``) that Jupyter shows and :meth:`save` writes.

    Attributes
    ----------
    html : str
        The self-contained page.
    notes : tuple of str
        What the view could not show as asked (meshes that were missing).
    duration : float
        The animation's length [s] (the longest run's).
    frames : tuple of int
        Key frames of each run.
    """

    def __init__(self, html: str, notes: tuple[str, ...], duration: float, frames: tuple[int, ...]) -> None:
        self.html = html
        self.notes = notes
        self.duration = duration
        self.frames = frames

    def save(self, path: str | os.PathLike) -> str:
        """Write the page (atomically).

        Parameters
        ----------
        path : str or path-like

        Returns
        -------
        str
            The path written.
        """
        data = self.html.encode("utf-8")
        return atomic_write(os.fspath(path), lambda fh: fh.write(data))

    def iframe(self, *, height: int = 520) -> str:
        """The page in an ``<iframe srcdoc=...>`` (what a notebook or a report embeds).

        Parameters
        ----------
        height : int
            [CSS px].

        Returns
        -------
        str
        """
        return (f'<iframe class="torquelab-view3d" srcdoc="{escape(self.html, quote=True)}" '
                f'style="width: 100%; height: {int(height)}px; border: 1px solid #ddd;" '
                'title="3-D view of the run"></iframe>')

    def _repr_html_(self) -> str:
        return self.iframe()

    def __repr__(self) -> str:
        return f"View3D({len(self.frames)} run(s), {self.duration:g} s, {len(self.html) / 1e6:.1f} MB)"


class ArmParts:
    """A robot's drawn parts (meshes loaded and decimated, or primitives), kept to draw it again quickly.

    Attributes
    ----------
    parts : tuple
        The pieces, each fixed in one joint's frame.
    note : str or None
        Why the arm is drawn with primitives although it has a URDF (its meshes are missing).
    """

    def __init__(self, parts, note: str | None) -> None:
        self.parts = tuple(parts)
        self.note = note

    def __repr__(self) -> str:
        return f"ArmParts({len(self.parts)} parts{', ' + repr(self.note) if self.note else ''})"


def arm_parts(robot, *, max_faces: int = MAX_FACES) -> ArmParts:
    """Load and decimate ``robot``'s visual meshes once (primitives for a DH robot), for :func:`view3d_samples`.

    Parameters
    ----------
    robot : Robot
    max_faces : int
        Triangles of all meshes together at most, >= 100.

    Returns
    -------
    ArmParts
    """
    from .._validation import check_int
    from ..robot import check_robot

    return ArmParts(*robot_parts(check_robot(robot, "robot"), max_faces=check_int(max_faces, "max_faces",
                                                                                   minimum=100)))


def view3d_samples(robot, t, q, *, q_des=None, target=None, frame: str | None = None, parts: ArmParts | None = None,
                   notes=(), live: bool = False, title: str = "run", fps: int = FPS,
                   max_frames: int = MAX_FRAMES) -> View3D:
    """A 3-D view of samples that are not (yet) a Result: a run as it simulates (``torquelab run --live``).

    Parameters
    ----------
    robot : Robot
    t : array_like, shape (T,)
        Sample times [s], increasing.
    q : array_like, shape (T, n)
        Joint positions [rad or m].
    q_des : array_like, shape (T, n), optional
        A joint reference: the tool's reference path is its forward kinematics.
    target : array_like, shape (T, 4, 4), optional
        A task reference: the desired pose of ``frame`` (drawn as a moving triad, its origin as the path).
    frame : str, optional
        The frame whose path is drawn (default the tool frame).
    parts : ArmParts, optional
        From :func:`arm_parts` (default: loaded now).
    notes : sequence of str
        Lines shown above the view.
    live : bool
        The page reloads itself every second and opens at its last sample (see :func:`view3d_page`).
    title : str
    fps : int
        Key frames per second at most, >= 1.
    max_frames : int
        Key frames at most, >= 2.

    Returns
    -------
    View3D
    """
    from .._validation import check_int
    from ..robot import check_robot

    robot = check_robot(robot, "robot")
    fps = check_int(fps, "fps", minimum=1)
    max_frames = check_int(max_frames, "max_frames", minimum=2)
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if t.ndim != 1 or t.shape[0] < 1:
        raise ValueError(f"t: expected shape (T,) with T >= 1, got {t.shape}")
    if q.shape != (t.shape[0], robot.n):
        raise ValueError(f"q: expected shape ({t.shape[0]}, {robot.n}), got {q.shape}")
    idx = frame_indices(t, fps=fps, max_frames=max_frames)
    if q_des is not None:
        q_des = np.asarray(q_des, dtype=float)
        if q_des.shape != q.shape:
            raise ValueError(f"q_des: expected shape {q.shape}, got {q_des.shape}")
        q_des = q_des[idx]
    if target is not None:
        target = np.asarray(target, dtype=float)
        if target.shape != (t.shape[0], 4, 4):
            raise ValueError(f"target: expected shape ({t.shape[0]}, 4, 4), got {target.shape}")
        target = target[idx]
    parts = arm_parts(robot) if parts is None else parts
    frames = poses_at(robot, t[idx], q[idx], q_des=q_des, target=target, frame=frame, t0=float(t[0]))
    builder = _Builder()
    info = builder.add_run("run0", frames, parts.parts, offset=np.zeros(3), opacity=1.0)
    notes = ([parts.note] if parts.note else []) + [str(n) for n in notes]
    page = view3d_page(builder.packed(), [{"label": title, **info}], notes, builder.duration, float(t[0]), title,
                       live=live, target=builder.camera_target()[0])
    return View3D(page, tuple(notes), builder.duration, (info["frames"],))


def _runs(results, robot):
    from ..robot import Robot, check_robot
    from ..sim import Result

    if isinstance(results, Result):
        results = {"run": results}
    if not isinstance(results, Mapping) or not results:
        raise ValueError(f"result: expected a Result or a non-empty mapping of label to Result, got "
                         f"{type(results).__name__}")
    out = []
    for label, result in results.items():
        if not isinstance(result, Result):
            raise ValueError(f"result[{label!r}]: expected a Result, got {type(result).__name__}")
        plant = robot.get(label) if isinstance(robot, Mapping) else robot
        if plant is None:
            if result.spec is None or "robot" not in result.spec:
                raise ValueError(f"robot: result {label!r} has no spec to rebuild its robot from; pass robot=")
            plant = Robot.from_spec(result.spec["robot"])
        plant = check_robot(plant, "robot")
        if plant.n != result.n:
            raise ValueError(f"robot: has {plant.n} joints, result {label!r} has {result.n}")
        out.append((str(label), result, plant))
    return out


def view3d(result, robot=None, *, layout: str = "ghost", fps: int = FPS, max_frames: int = MAX_FRAMES,
           max_faces: int = MAX_FACES, title: str | None = None) -> View3D:
    """A 3-D view of a run (or several): the arm with its visual meshes, animated over the run's time.

    The arm is drawn with its URDF's visual meshes (decimated to at most
    ``max_faces`` triangles), a DH robot with boxes and cylinders sized
    from its links; a URDF whose meshes cannot be found is drawn with
    those primitives and a note. With the tool's actual path and its
    reference path as lines, a task run's desired frame as a moving triad,
    and a red sphere on each joint while it is at a position limit. The
    page has play/pause and a time slider, opens offline (nothing fetched)
    and shows in Jupyter.

    Parameters
    ----------
    result : Result or mapping of str to Result
        The run, or labelled runs to compare (drawn together in one animation).
    robot : Robot or mapping of str to Robot, optional
        The plant of each run (default: rebuilt from ``result.spec``).
    layout : {"ghost", "side"}
        Several runs: "ghost" draws them on one base, the first solid and
        the others translucent; "side" draws them side by side along y.
    fps : int
        Key frames per second of run time at most, >= 1.
    max_frames : int
        Key frames per run at most, >= 2 (a long run is sampled more sparsely).
    max_faces : int
        Triangles of the first arm at most, >= 100 (the others of a comparison: a quarter of that).
    title : str, optional
        The page's title.

    Returns
    -------
    View3D
    """
    from .._validation import check_int

    fps = check_int(fps, "fps", minimum=1)
    max_frames = check_int(max_frames, "max_frames", minimum=2)
    max_faces = check_int(max_faces, "max_faces", minimum=100)
    if layout not in ("ghost", "side"):
        raise ValueError(f"layout: expected 'ghost' or 'side', got {layout!r:.40}")
    runs = _runs(result, robot)
    builder = _Builder()
    notes, infos, t0 = [], [], float(runs[0][1].t[0]) if len(runs[0][1].t) else 0.0
    parts_of: dict = {}
    spacing = 0.0
    for k, (label, res, plant) in enumerate(runs):
        spec = plant.spec()  # the same robot rebuilt per run (a comparison): its meshes loaded once
        same = json.dumps(spec, sort_keys=True, default=repr) if spec is not None else id(plant)
        if same not in parts_of:
            parts_of[same] = robot_parts(plant, max_faces=max_faces)
        parts, note = parts_of[same]
        if k > 0:  # the second and later arms of a comparison: coarser meshes keep the page small
            parts = _coarser(parts, max(100, max_faces // _LATER_FACES_DIVISOR))
        if note and note not in notes:
            notes.append(note)
        offset = np.array([0.0, spacing * k, 0.0])
        key = f"run{k}"
        frames = run_frames(res, plant, fps=fps, max_frames=max_frames)
        info = builder.add_run(key, frames, parts, offset=offset, opacity=1.0 if layout == "side" or k == 0
                               else _GHOST_OPACITY)
        if layout == "side" and k == 0:
            spacing = 2.5 * builder.reach
        infos.append({"label": label, **info})
    page = view3d_page(builder.packed(), infos, notes, builder.duration, t0,
                       title or (runs[0][0] if len(runs) == 1 else "comparison"), target=builder.camera_target()[0])
    return View3D(page, tuple(notes), builder.duration, tuple(i["frames"] for i in infos))
