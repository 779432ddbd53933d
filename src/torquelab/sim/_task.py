"""What a task-space run adds to the one control period: a check at the start and the tool's log.

A law with ``reference_kind = "task"`` may declare ``frame`` (a frame name of
the plant, None for its tool frame) and ``position_only`` (True for a 3-row
position task); :class:`~torquelab.control.TaskSpaceInverseDynamics` and
:class:`~torquelab.control.OperationalSpace` do. Before the first sample, the
reference's pose is read at up to 201 instants over the run and refused
(ValueError naming ``reference``) where it is not a rigid transform or lies
outside the ball that holds every position of the frame
(:meth:`torquelab.Robot.reach`). After the run, the tool's actual pose and the
smallest singular value of its geometric Jacobian (its task rows) are
computed from q with the plant's own kernel: the Result carries them
(``pose``, ``sigma_min``) beside the reference, and the message says when
the arm came near a singularity.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..robot import check_pose

__all__ = ["TaskRun", "NEAR_SINGULAR", "relative_angles", "singular_note"]

#: A smallest singular value below this [m or rad per rad] is reported in the run's message.
NEAR_SINGULAR = 1e-2
_CHECKS = 201  # instants at which the reference's pose is checked before the run


class TaskRun:
    """The controlled frame of a task-space run, the start check and the logged tool motion."""

    def __init__(self, plant: Any, controller: Any) -> None:
        frame = getattr(controller, "frame", None)
        try:
            self.fid = plant.frame_id(frame)
        except ValueError:
            raise ValueError(f"controller: its frame {frame!r} is not a frame of the plant {plant.name!r} "
                             f"(frames: {list(plant.frame_names)})") from None
        self.frame = plant.tool_frame if frame is None else frame
        self.rows = 3 if getattr(controller, "position_only", False) is True else 6
        self.kernel = plant.kernel()
        self.center, self.radius = plant.reach(frame)
        self.plant_name = plant.name

    def check_start(self, reference: Any, t_final: float) -> None:
        """Refuse a reference whose pose is not rigid, or out of reach, somewhere in [0, t_final]."""
        end = min(t_final, getattr(reference, "duration", t_final) or 0.0)
        if not math.isfinite(end):
            end = t_final
        for t in np.unique(np.linspace(0.0, max(end, 0.0), _CHECKS)):
            pose = np.asarray(reference(float(t)).pose)
            try:
                pose = check_pose(pose, "pose")
            except ValueError as exc:
                raise ValueError(f"reference: at t = {t:g} s the pose is not a rigid transform ({exc})") from None
            dist = float(np.linalg.norm(pose[:3, 3] - self.center))
            if dist > self.radius:
                raise ValueError(
                    f"reference: at t = {t:g} s the pose puts frame {self.frame!r} at {pose[:3, 3].tolist()}, "
                    f"{dist:.4g} m from the first joint of {self.plant_name!r}, beyond its reach of "
                    f"{self.radius:.4g} m: the pose is outside the workspace")

    def log(self, q: np.ndarray) -> dict[str, Any]:
        """``task_frame``, ``pose`` (K, 4, 4) and ``sigma_min`` (K,) for the joint positions q (K, n)."""
        K = q.shape[0]
        poses = np.empty((K, 4, 4))
        sigma = np.empty(K)
        k, fid, rows = self.kernel, self.fid, self.rows
        for i in range(K):
            if not np.all(np.isfinite(q[i])):  # a blown-up sample: nothing to compute
                poses[i], sigma[i] = np.nan, np.nan
                continue
            poses[i] = k.frame_pose(q[i], fid)
            J = k.frame_jacobian(q[i], fid, "local_world_aligned")[:rows]
            s = np.linalg.svd(J, compute_uv=False)
            sigma[i] = s[-1] if s.size == rows else 0.0
        return {"task_frame": self.frame, "pose": poses, "sigma_min": sigma}


def singular_note(t: np.ndarray, sigma: np.ndarray) -> str | None:
    """"near a singularity ..." when the smallest singular value went below NEAR_SINGULAR, else None."""
    finite = np.isfinite(sigma)
    if not finite.any():
        return None
    k = int(np.argmin(np.where(finite, sigma, np.inf)))
    if sigma[k] >= NEAR_SINGULAR:
        return None
    return (f"near a singularity: the smallest singular value of the task Jacobian was {sigma[k]:.3g} "
            f"at t = {t[k]:g} s")


def relative_angles(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Angles of ``Ra[k]' Rb[k]`` for stacks of rotations (T, 3, 3), shape (T,) [rad] in [0, pi].

    atan2 of the rotation's sine (from its skew part) and cosine (from its
    trace): accurate at every angle, unlike acos of the trace near 0 and pi.
    """
    rel = np.einsum("kji,kjl->kil", Ra, Rb)
    s = 0.5 * np.sqrt((rel[:, 2, 1] - rel[:, 1, 2]) ** 2 + (rel[:, 0, 2] - rel[:, 2, 0]) ** 2
                      + (rel[:, 1, 0] - rel[:, 0, 1]) ** 2)
    c = 0.5 * (np.trace(rel, axis1=1, axis2=2) - 1.0)
    return np.arctan2(s, c)
