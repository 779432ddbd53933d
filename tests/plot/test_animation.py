"""The animation draws every link at its true pose (issue 19, item 6).

Checked against the planar elbow arm's closed-form forward kinematics (SHV
ch. 3: joint 2 at l1 (c1, s1), the tool at l1 (c1, s1) + l2 (c12, s12)), against
Pinocchio's link frames for the Puma 560, on the artists' data and on the
GIF's pixels.
"""


import numpy as np
import pytest
from PIL import Image

import torquelab as tl
from torquelab.plot import arm_points
from torquelab.plot._animation import _scene
from torquelab.plot._style import PALETTE

FK_TOL = 1e-12  # m: two float64 evaluations of the same few sines and cosines, metre-sized links
# Pixel check: the GIF is quantized to 64 colours, and the 3-point arm line is antialiased, so the arm's
# colour is looked for in a small window around each link's midpoint, within this RGB distance.
COLOR_TOL = 40.0
WINDOW = 2  # pixels either side
L1 = L2 = 1.0  # planar2's link lengths [m] (robot.library.planar2: Spong's elbow arm, l1 = l2 = 1 m)


def planar2_fk(q):
    """(T, 4, 2): base, joint 1, joint 2 and tool of the planar elbow arm, closed form."""
    q1, q12 = q[:, 0], q[:, 0] + q[:, 1]
    elbow = np.stack([L1 * np.cos(q1), L1 * np.sin(q1)], axis=1)
    tool = elbow + np.stack([L2 * np.cos(q12), L2 * np.sin(q12)], axis=1)
    zero = np.zeros_like(elbow)
    return np.stack([zero, zero, elbow, tool], axis=1)


def joint_result(q, t):
    T, n = q.shape
    zeros = np.zeros((T, n))
    return tl.Result(t=t, q=q, qd=zeros, u=zeros, u_commanded=zeros, z=np.zeros((T, 0)),
                     reference={"q": q, "qd": zeros, "qdd": zeros}, success=True, message="")


def test_arm_points_planar2_closed_form():
    robot = tl.robots.load("planar2")
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (20, 2))
    pts = arm_points(robot, q)
    assert pts.shape == (20, 4, 3)
    np.testing.assert_allclose(pts[:, :, :2], planar2_fk(q), atol=FK_TOL)
    np.testing.assert_allclose(pts[:, :, 2], 0.0, atol=FK_TOL)


def test_arm_points_puma_joint_origins_are_link_frames():
    # standard DH: joint i+1 turns about z_i, whose origin is link i's frame (robot.frame_pose, Pinocchio's frames)
    robot = tl.robots.load("puma560")
    q = np.random.default_rng(1).uniform(-1.5, 1.5, (5, 6))
    pts = arm_points(robot, q)
    for s, qs in enumerate(q):
        for i in range(1, 6):
            np.testing.assert_allclose(pts[s, i + 1], robot.frame_pose(qs, f"link{i}")[:3, 3], atol=FK_TOL)
        np.testing.assert_allclose(pts[s, -1], robot.frame_pose(qs)[:3, 3], atol=FK_TOL)
    np.testing.assert_allclose(pts[:, :2], 0.0, atol=FK_TOL)  # base, and joint 1 on it (d1 = 0 in Corke's table)


def test_arm_points_bad_q():
    with pytest.raises(ValueError, match=r"q: expected shape \(T, 2\), got \(3,\)"):
        arm_points(tl.robots.load("planar2"), np.zeros(3))


def planar2_run():
    t = np.linspace(0.0, 2.0, 21)
    q = np.stack([0.8 * t, -0.5 * t], axis=1)  # starts at q = 0: the arm straight along +x
    return joint_result(q, t)


def test_planar2_drawn_in_world_coordinates():
    robot = tl.robots.load("planar2")
    res = planar2_run()
    scene = _scene(res, robot, 5)
    assert scene.plane is not None
    assert scene.ax.get_xlabel() == "x [m]" and scene.ax.get_ylabel() == "y [m]"  # gravity along -y: y up
    fk = planar2_fk(res.q[scene.idx])
    for k in range(len(scene.idx)):
        scene.draw(k)
        x, y = scene.arm.get_data()
        np.testing.assert_allclose(np.stack([x, y], axis=1), fk[k], atol=FK_TOL)
    scene.draw(0)
    np.testing.assert_allclose(scene.arm.get_data()[1], 0.0, atol=FK_TOL)  # q = 0: level, not tilted


def _rgb(hex_color):
    return np.array([int(hex_color[i:i + 2], 16) for i in (1, 3, 5)], dtype=float)


def test_planar2_gif_pixels_on_every_link(tmp_path):
    robot = tl.robots.load("planar2")
    res = planar2_run()
    dpi, frames = 75, 5
    path = tl.plot.animate(res, robot, tmp_path / "arm.gif", frames=frames, dpi=dpi)
    scene = _scene(res, robot, frames)  # the same figure animate drew, for its data -> pixel transform
    scene.fig.set_dpi(dpi)
    scene.fig.canvas.draw()
    height = scene.fig.canvas.get_width_height()[1]
    gif = Image.open(path)
    arm = _rgb(PALETTE[0])
    fk = planar2_fk(res.q[scene.idx])
    for k in range(len(scene.idx)):
        gif.seek(k)
        rgb = np.asarray(gif.convert("RGB"), dtype=float)
        for a, b in ((1, 2), (2, 3)):  # link 1 and link 2
            for frac in (0.3, 0.7):
                x, y = scene.ax.transData.transform(fk[k, a] + frac * (fk[k, b] - fk[k, a]))
                col, row = int(round(x)), int(round(height - y))
                patch = rgb[row - WINDOW:row + WINDOW + 1, col - WINDOW:col + WINDOW + 1]
                dist = np.linalg.norm(patch - arm, axis=2).min()
                assert dist < COLOR_TOL, f"frame {k}, link {a}: no arm colour near pixel ({col}, {row})"
    # and the old drawing's place for link 1 at q = 0 (tilted by about -30 degrees) is empty
    gif.seek(0)
    rgb = np.asarray(gif.convert("RGB"), dtype=float)
    tilted = 0.5 * np.array([np.cos(-0.5), np.sin(-0.5)])
    x, y = scene.ax.transData.transform(tilted)
    patch = rgb[int(round(height - y)) - WINDOW:int(round(height - y)) + WINDOW + 1,
                int(round(x)) - WINDOW:int(round(x)) + WINDOW + 1]
    assert np.linalg.norm(patch - arm, axis=2).min() > COLOR_TOL


def test_pendulum_and_puma_scenes():
    # the pendulum swings in planar2's plane (a one-link arm); the Puma is drawn in 3-D through its joint origins
    pend = tl.robots.load("pendulum")
    t = np.linspace(0.0, 1.0, 11)
    scene = _scene(joint_result(np.stack([t], axis=1), t), pend, 3)
    scene.draw(2)
    x, y = scene.arm.get_data()
    np.testing.assert_allclose(x[-1], np.cos(1.0), atol=FK_TOL)
    np.testing.assert_allclose(y[-1], np.sin(1.0), atol=FK_TOL)
    puma = tl.robots.load("puma560")
    q = np.outer(t, [0.3, 0.5, -0.4, 0.2, 0.6, 0.1])
    scene = _scene(joint_result(q, t), puma, 3)
    assert scene.plane is None
    scene.draw(1)
    xs, ys, zs = scene.arm.get_data_3d()
    np.testing.assert_allclose(np.stack([xs, ys, zs], axis=1), arm_points(puma, q[scene.idx[1:2]])[0], atol=FK_TOL)
