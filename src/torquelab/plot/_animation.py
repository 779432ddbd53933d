"""The arm moving: planar arms in 2-D, spatial arms as a 3-D stick figure, written as a GIF."""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .._io import atomic_write
from ._style import PALETTE, REFERENCE_STYLE

__all__ = ["arm_points", "animate"]

_PLANAR_TOL = 1e-9  # m: frame origins this close to one plane over the whole run make a planar arm
_AXIS_TOL = 1e-9  # a drawing axis this close to a world axis (1 - |cos|) is labelled with that axis's name


def arm_points(robot, q: np.ndarray) -> np.ndarray:
    """The arm as a chain of points: the base, the origin of every joint, the tool frame; for each row of q.

    Link i is the segment from joint i's origin to joint i+1's (the last link
    ends at the tool frame), every joint at its true pose from the forward
    kinematics of the plant's Pinocchio model (``data.oMi``).

    Parameters
    ----------
    robot : Robot
        The plant (a serial arm).
    q : array_like, shape (T, n)
        Joint positions [rad or m].

    Returns
    -------
    ndarray, shape (T, n + 2, 3) [m]
        World positions: the base origin first, then joints 1..n, the tool frame last.
    """
    import pinocchio as pin

    from ..robot import check_robot

    robot = check_robot(robot, "robot")
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != robot.n:
        raise ValueError(f"q: expected shape (T, {robot.n}), got {q.shape}")
    model = robot.pinocchio_model()
    data = model.createData()
    tool = robot.frame_id()
    out = np.zeros((q.shape[0], robot.n + 2, 3))
    for s, qs in enumerate(q):
        pin.forwardKinematics(model, data, qs)
        for j in range(1, model.njoints):  # joint 0 is the universe (the base, at the origin)
            out[s, j] = data.oMi[j].translation
        out[s, -1] = pin.updateFramePlacement(model, data, tool).translation
    return out


def _plane(points: np.ndarray, up: np.ndarray):
    """(origin, 2 x 3 basis, axis names) of the plane the points lie in, or None when they do not.

    The origin is the base (``points[0, 0]``). The drawing's vertical axis is
    ``up`` (against gravity) projected on the plane, the horizontal one a
    world axis' direction where it can be, so an arm in a coordinate plane is
    drawn in world coordinates (planar2, gravity along -y: x right, y up).
    A plane across ``up`` is seen from above: x right where x lies in it.
    """
    flat = points.reshape(-1, 3)
    centre = flat.mean(axis=0)
    _, s, vt = np.linalg.svd(flat - centre, full_matrices=False)
    scale = _PLANAR_TOL * np.sqrt(flat.shape[0]) * max(float(np.abs(flat - centre).max()), 1.0)
    if s.shape[0] >= 3 and s[2] > scale:
        return None
    world = np.eye(3)
    if s[1] <= scale:  # the points lie on one line all run: the plane through it that holds "up" (else z, else y)
        line = vt[0] if s[0] > scale else world[0]
        for w in (up, world[2], world[1]):
            normal = np.cross(line, w)
            if np.linalg.norm(normal) > 1e-6:
                break
    else:
        normal = vt[2]
    normal = normal / np.linalg.norm(normal)
    vertical = up - (up @ normal) * normal
    if np.linalg.norm(vertical) > 1e-6:  # the plane holds some of "up": draw it upward
        e2 = vertical / np.linalg.norm(vertical)
        e1 = np.cross(e2, normal)
    else:  # across "up": seen from above, the first world axis in the plane rightward
        normal = normal if normal @ up > 0 else -normal
        lead = next(w for w in world if np.linalg.norm(w - (w @ normal) * normal) > 1e-6)
        e1 = lead - (lead @ normal) * normal
        e1 = e1 / np.linalg.norm(e1)
        e2 = np.cross(normal, e1)
    lead = max(world, key=lambda w: abs(e1 @ w))  # rightward: along the world axis it is closest to
    if e1 @ lead < 0:
        e1 = -e1
    basis = np.vstack([e1, e2])
    names = []
    for e, fallback in zip(basis, ("x in the arm's plane", "y in the arm's plane")):
        hit = [a for a, w in zip("xyz", world) if 1 - e @ w < _AXIS_TOL]
        names.append(hit[0] if hit else fallback)
    return points[0, 0], basis, names


def _up(robot) -> np.ndarray:
    """The unit vector against the plant's gravity (world z without gravity)."""
    g = np.array(robot.pinocchio_model().gravity.linear, dtype=float)
    norm = np.linalg.norm(g)
    return -g / norm if norm > 0 else np.array([0.0, 0.0, 1.0])


def animate(result, robot, path: str | os.PathLike, *, frames: int = 30, fps: int = 10, dpi: int = 75) -> str:
    """Write a GIF of the arm along ``result`` with the tool's reference path.

    Every link is drawn at its true pose (:func:`arm_points`: base, joint
    origins, tool). Planar arms (every joint origin in one plane over the run)
    are drawn in that plane, from the base, with the world axes that lie in
    it (planar2: x right, y up, as in the book's figures); others as a 3-D
    stick figure. The reference path is the tool frame along q_des (joint
    references).

    Parameters
    ----------
    result : Result
        The run.
    robot : Robot
        Its plant.
    path : str or path-like
        The GIF to write (atomically).
    frames : int
        Number of frames, >= 2 (samples evenly spaced in the run).
    fps : int
        Frames per second of the GIF, >= 1.
    dpi : int
        Resolution [dots per inch].

    Returns
    -------
    str
        The path written.
    """
    from .._validation import check_int

    frames = check_int(frames, "frames", minimum=2)
    fps = check_int(fps, "fps", minimum=1)
    dpi = check_int(dpi, "dpi", minimum=10)
    scene = _scene(result, robot, frames)
    images = _frames(scene.fig, scene.animated, scene.draw, len(scene.idx), dpi)
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    data = buf.getvalue()
    return atomic_write(os.fspath(path), lambda fh: fh.write(data))


@dataclass
class _Scene:
    """The animation's figure: ``draw(k)`` puts frame k (the sample ``idx[k]``) on the animated artists."""

    fig: Any
    ax: Any
    arm: Any
    trail: Any
    animated: tuple
    draw: Callable[[int], None]
    idx: np.ndarray
    points: np.ndarray  # (frames, n + 2, 3) world positions [m]
    plane: tuple | None  # (origin, basis (2, 3), axis names) of a planar arm


def _scene(result, robot, frames: int) -> _Scene:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if len(result.t) < 1:
        raise ValueError("result: has no samples to animate")
    idx = np.unique(np.linspace(0, len(result.t) - 1, frames).round().astype(int))
    q = result.q[idx]
    finite = np.all(np.isfinite(q), axis=1)
    idx, q = idx[finite], q[finite]
    pts = arm_points(robot, q)
    step = max(1, len(result.t) // 400)  # the reference path: at most about 400 points
    ref = arm_points(robot, result.q_des[::step])[:, -1] if result.reference_kind == "joint" else None
    plane = _plane(pts, _up(robot))
    fig = Figure(figsize=(4.5, 4.5))  # a fixed layout: constrained layout would be redone for every frame
    FigureCanvasAgg(fig)
    if plane is not None:
        origin, basis, names = plane
        P = (pts - origin) @ basis.T
        R = None if ref is None else (ref - origin) @ basis.T
        ax = fig.add_axes((0.17, 0.12, 0.78, 0.78))
        ax.set_aspect("equal")
        reach = np.abs(P).max() * 1.15 + 1e-6
        ax.set_xlim(-reach, reach)
        ax.set_ylim(-reach, reach)
        ax.set_xlabel(f"{names[0]} [m]")
        ax.set_ylabel(f"{names[1]} [m]")
        ax.grid(True, alpha=0.3)
        if R is not None:
            ax.plot(R[:, 0], R[:, 1], label="tool reference", **REFERENCE_STYLE)
        (trail,) = ax.plot([], [], color=PALETTE[1], linewidth=1.0, label="tool path")
        (arm,) = ax.plot([], [], "-o", color=PALETTE[0], linewidth=3, markersize=5, label="arm")

        def place(k):
            arm.set_data(P[k, :, 0], P[k, :, 1])
            trail.set_data(P[: k + 1, -1, 0], P[: k + 1, -1, 1])
    else:
        ax = fig.add_axes((0.02, 0.02, 0.92, 0.9), projection="3d")
        lo, hi = pts.reshape(-1, 3).min(axis=0), pts.reshape(-1, 3).max(axis=0)
        mid, half = (lo + hi) / 2, (hi - lo).max() / 2 * 1.1 + 1e-6
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_zlim(mid[2] - half, mid[2] + half)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        if ref is not None:
            ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], label="tool reference", **REFERENCE_STYLE)
        (trail,) = ax.plot([], [], [], color=PALETTE[1], linewidth=1.0, label="tool path")
        (arm,) = ax.plot([], [], [], "-o", color=PALETTE[0], linewidth=3, markersize=4, label="arm")

        def place(k):
            arm.set_data_3d(pts[k, :, 0], pts[k, :, 1], pts[k, :, 2])
            trail.set_data_3d(pts[: k + 1, -1, 0], pts[: k + 1, -1, 1], pts[: k + 1, -1, 2])
    ax.legend(fontsize="x-small", loc="upper right")
    title = fig.text(0.5, 0.96, "", ha="center", va="top")
    for artist in (arm, trail, title):
        artist.set_animated(True)  # left out of the background, drawn per frame

    def draw(k):
        place(k)
        title.set_text(f"t = {result.t[idx[k]]:.2f} s")

    return _Scene(fig, ax, arm, trail, (arm, trail, title), draw, idx, pts, plane)


def _frames(fig, animated, draw, count: int, dpi: int):
    """The frames as PIL images: the static background is drawn once, each frame only adds the
    animated artists on it (blitting; what matplotlib's PillowWriter would redraw whole every frame)."""
    from PIL import Image

    fig.set_dpi(dpi)
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in range(count):
        canvas.restore_region(background)
        draw(k)
        for artist in animated:
            fig.draw_artist(artist)
        rgba = np.asarray(canvas.buffer_rgba())
        images.append(Image.fromarray(rgba[..., :3].copy()).quantize(colors=64, method=Image.Quantize.MEDIANCUT))
    return images
