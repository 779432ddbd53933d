"""The arm moving: planar arms in 2-D, spatial arms as a 3-D stick figure, written as a GIF."""

from __future__ import annotations

import io
import os

import numpy as np

from .._io import atomic_write
from ._style import PALETTE, REFERENCE_STYLE

__all__ = ["arm_points", "animate"]

_PLANAR_TOL = 1e-9  # m: frame origins this close to one plane over the whole run make a planar arm


def _joint_frames(robot) -> list[int]:
    import pinocchio as pin

    model = robot.pinocchio_model()
    ids = [i for i, f in enumerate(model.frames) if f.type == pin.FrameType.JOINT]
    tool = robot.frame_id()
    return ids + ([tool] if tool not in ids else [])


def arm_points(robot, q: np.ndarray) -> np.ndarray:
    """Positions of the base, each joint and the tool frame for each row of q.

    Parameters
    ----------
    robot : Robot
        The plant.
    q : array_like, shape (T, n)
        Joint positions [rad or m].

    Returns
    -------
    ndarray, shape (T, n_points, 3) [m]
        World positions: the base origin first, then the joint frames, the tool frame last.
    """
    from ..robot import check_robot

    robot = check_robot(robot, "robot")
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != robot.n:
        raise ValueError(f"q: expected shape (T, {robot.n}), got {q.shape}")
    k = robot.kernel()
    frames = _joint_frames(robot)
    out = np.zeros((q.shape[0], len(frames) + 1, 3))
    for s, qs in enumerate(q):
        for j, fid in enumerate(frames):
            out[s, j + 1] = k.frame_pose(qs, fid)[:3, 3]
    return out


def _plane(points: np.ndarray):
    """(origin, 2 x 3 basis) of the plane the points lie in, or None when they do not."""
    flat = points.reshape(-1, 3)
    centre = flat.mean(axis=0)
    _, s, vt = np.linalg.svd(flat - centre, full_matrices=False)
    scale = max(float(np.abs(flat - centre).max()), 1e-12)
    if s.shape[0] < 3 or s[2] <= _PLANAR_TOL * np.sqrt(flat.shape[0]) * max(scale, 1.0):
        basis = vt[:2]
        # keep "up" up: for a vertical plane take the axis with the larger z component second
        if abs(basis[0, 2]) > abs(basis[1, 2]):
            basis = basis[::-1]
        if basis[1, 2] < 0:
            basis[1] = -basis[1]
        return centre, basis
    return None


def animate(result, robot, path: str | os.PathLike, *, frames: int = 30, fps: int = 10, dpi: int = 75) -> str:
    """Write a GIF of the arm along ``result`` with the tool's reference path.

    Planar arms (every frame origin in one plane over the run) are drawn in
    that plane; others as a 3-D stick figure. The reference path is the tool
    frame along q_des (joint references).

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
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from .._validation import check_int

    frames = check_int(frames, "frames", minimum=2)
    fps = check_int(fps, "fps", minimum=1)
    if len(result.t) < 1:
        raise ValueError("result: has no samples to animate")
    idx = np.unique(np.linspace(0, len(result.t) - 1, frames).round().astype(int))
    q = result.q[idx]
    finite = np.all(np.isfinite(q), axis=1)
    idx, q = idx[finite], q[finite]
    pts = arm_points(robot, q)
    step = max(1, len(result.t) // 400)  # the reference path: at most about 400 points
    ref = arm_points(robot, result.q_des[::step])[:, -1] if result.reference_kind == "joint" else None
    plane = _plane(pts)
    fig = Figure(figsize=(4.5, 4.5))  # a fixed layout: constrained layout would be redone for every frame
    FigureCanvasAgg(fig)
    if plane is not None:
        centre, basis = plane
        P = (pts - centre) @ basis.T
        R = None if ref is None else (ref - centre) @ basis.T
        ax = fig.add_axes((0.17, 0.12, 0.78, 0.78))
        ax.set_aspect("equal")
        reach = np.abs(P).max() * 1.15 + 1e-6
        ax.set_xlim(-reach, reach)
        ax.set_ylim(-reach, reach)
        ax.set_xlabel("x in the arm's plane [m]")
        ax.set_ylabel("y in the arm's plane [m]")
        ax.grid(True, alpha=0.3)
        if R is not None:
            ax.plot(R[:, 0], R[:, 1], label="tool reference", **REFERENCE_STYLE)
        (trail,) = ax.plot([], [], color=PALETTE[1], linewidth=1.0, label="tool path")
        (arm,) = ax.plot([], [], "-o", color=PALETTE[0], linewidth=3, markersize=5, label="arm")

        def draw(k):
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

        def draw(k):
            arm.set_data_3d(pts[k, :, 0], pts[k, :, 1], pts[k, :, 2])
            trail.set_data_3d(pts[: k + 1, -1, 0], pts[: k + 1, -1, 1], pts[: k + 1, -1, 2])
    ax.legend(fontsize="x-small", loc="upper right")
    title = fig.text(0.5, 0.96, "", ha="center", va="top")
    for artist in (arm, trail, title):
        artist.set_animated(True)  # left out of the background, drawn per frame
    images = _frames(fig, (arm, trail, title), draw, lambda k: title.set_text(f"t = {result.t[idx[k]]:.2f} s"),
                     len(idx), dpi)
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    data = buf.getvalue()
    return atomic_write(os.fspath(path), lambda fh: fh.write(data))


def _frames(fig, animated, draw, label, count: int, dpi: int):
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
        label(k)
        for artist in animated:
            fig.draw_artist(artist)
        rgba = np.asarray(canvas.buffer_rgba())
        images.append(Image.fromarray(rgba[..., :3].copy()).quantize(colors=64, method=Image.Quantize.MEDIANCUT))
    return images
