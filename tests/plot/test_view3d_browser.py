"""The 3-D view in a real browser (Debian's chromium, headless, offline, WebGL by SwiftShader).

What is checked: the page loads with no network and no console message; its
canvas is drawn (the pixels differ between two times of the animation); the
tool position the page draws at three times, read back from its scene graph
(the chain of animated joint frames times the tool's fixed placement), is
forward kinematics (``Robot.frame_pose``, an independent path: the page's
key frames hold every joint's frame, not the tool's); a URDF whose meshes
are missing still shows the arm, with a note.
"""

import json
import re

import numpy as np
import pytest
from PIL import Image
from view3d_helpers import BROWSER, chromium, console_errors, joint_run, sweep_q

import torquelab as tl

pytestmark = pytest.mark.skipif(BROWSER is None, reason="no chromium installed (.ci/run installs Debian's)")

# m: the page keeps key frames as float32 (three.js KeyframeTrack buffers): a relative rounding of
# 2^-24 ~ 6e-8 on metre-sized positions and on each quaternion, compounded over the 6 joint frames of
# a UR5 (about 1 m reach) and the tool placement: a few 1e-7 m at most (4e-8 m measured on the UR5, 7e-8 m
# on the Puma 560); 1e-6 m leaves room without hiding a wrong frame (one joint off is centimetres off).
DRAWN_TOL = 1e-6
# pixels: a different pose of a ~1 m arm seen from ~2 m moves hundreds of pixels of an 800 x 600 view
MOVED_PIXELS = 200


def _probe(page, times):
    out = chromium(page, "probe=" + ",".join(f"{t!r}" for t in times))
    found = re.search(r'<pre id="tl-probe">(.*?)</pre>', out.stdout, re.S)
    assert found and found.group(1), out.stdout[-2000:]
    return json.loads(found.group(1)), out


@pytest.fixture(scope="module")
def ur5_page(tmp_path_factory):
    robot = tl.robots.load("ur5")
    t = np.linspace(0.0, 2.0, 401)
    result = joint_run(robot, sweep_q(robot, t), t)
    view = tl.plot.view3d(result)
    page = tmp_path_factory.mktemp("view3d") / "view3d.html"
    view.save(page)
    return robot, result, view, page


def test_the_page_draws_the_tool_where_forward_kinematics_puts_it(ur5_page):
    robot, result, view, page = ur5_page
    assert view.notes == ()  # ur5's meshes found in example-robot-data
    # key frames are samples of the run (30 per second at most): pick three of them
    from torquelab.plot._view3d_scene import frame_indices

    idx = frame_indices(result.t)[[3, 25, -1]]
    times = [float(result.t[i] - result.t[0]) for i in idx]
    drawn, out = _probe(page, times)
    assert console_errors(out.stderr) == []
    assert 'data-view3d="ready"' in out.stdout
    for t, i in zip(times, idx):
        (run,) = drawn[repr(t)]
        np.testing.assert_allclose(run["tool"], robot.frame_pose(result.q[i])[:3, 3], atol=DRAWN_TOL)


def test_the_canvas_is_drawn_and_moves(ur5_page, tmp_path):
    _, result, _, page = ur5_page
    shots = []
    for k, t in enumerate((0.0, 1.0)):
        shot = tmp_path / f"t{k}.png"
        chromium(page, f"t={t}", screenshot=shot)
        with Image.open(shot) as im:
            shots.append(np.asarray(im.convert("RGB"), dtype=int))
    a, b = shots
    canvas = a[: a.shape[0] - 60]  # above the control bar
    assert len(np.unique(canvas.reshape(-1, 3), axis=0)) > 50  # shaded meshes, not a blank canvas
    assert (np.abs(a - b).sum(axis=2) > 30).sum() > MOVED_PIXELS


def test_a_urdf_with_missing_meshes_still_shows_the_arm_with_a_note(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text("""<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/>
  <link name="upper">
    <inertial><origin xyz="0.25 0 0"/><mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <visual><geometry><mesh filename="package://no_such_package/meshes/upper.stl"/></geometry></visual>
  </link>
  <link name="fore">
    <inertial><origin xyz="0.25 0 0"/><mass value="0.6"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="tool"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="0" velocity="0"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0.5 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="0" velocity="0"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="fore"/><child link="tool"/><origin xyz="0.5 0 0"/></joint>
</robot>
""")
    robot = tl.robot.from_urdf(urdf)
    t = np.linspace(0.0, 1.0, 101)
    result = joint_run(robot, sweep_q(robot, t), t)
    view = tl.plot.view3d(result)
    assert len(view.notes) == 1 and "upper.stl" in view.notes[0] and "boxes and cylinders" in view.notes[0]
    page = tmp_path / "view3d.html"
    view.save(page)
    drawn, out = _probe(page, [0.5])
    assert console_errors(out.stderr) == []
    assert "boxes and cylinders" in re.search(r'<div id="tl-notes">(.*?)</div>\s*<div id="meshcat', out.stdout,
                                              re.S).group(1)
    i = int(np.argmin(np.abs(result.t - 0.5)))
    np.testing.assert_allclose(drawn["0.5"][0]["tool"], robot.frame_pose(result.q[i])[:3, 3], atol=DRAWN_TOL)


def test_a_joint_at_its_limit_is_shown_only_while_it_is_there(tmp_path):
    robot = tl.robots.load("puma560")
    lower, upper = robot.position_limits
    t = np.linspace(0.0, 1.0, 31)  # 30 samples a second: every sample is a key frame
    q = np.zeros((31, robot.n))
    q[10:20, 1] = upper[1]  # joint 2 at its upper limit from t = 1/3 s to t = 19/30 s
    q[25:, 3] = lower[3]  # joint 4 at its lower limit from t = 5/6 s on
    page = tmp_path / "view3d.html"
    tl.plot.view3d(joint_run(robot, q, t)).save(page)
    times = [0.2, 0.5, 0.9]
    drawn, out = _probe(page, times)
    assert console_errors(out.stderr) == []
    assert [drawn[repr(x)][0]["at_limit"] for x in times] == [[], [1], [3]]


def test_a_live_page_opens_at_its_last_sample_and_reloads(tmp_path):
    # what `torquelab run --live` writes while a run goes on (plot.view3d_samples with live=True)
    robot = tl.robots.load("puma560")
    t = np.linspace(0.0, 0.5, 16)
    q = sweep_q(robot, t)
    view = tl.plot.view3d_samples(robot, t, q, q_des=q, notes=["live: t = 0.5 of 2 s simulated"], live=True)
    assert '<meta http-equiv="refresh" content="1">' in view.html
    # loaded once: a page that reloads every second never settles for --dump-dom's virtual time
    page = tmp_path / "live.html"
    page.write_text(view.html.replace('<meta http-equiv="refresh" content="1">', ""))
    out = chromium(page)  # no #t=: a live page shows its latest sample
    assert console_errors(out.stderr) == [] and 'data-view3d="ready"' in out.stdout
    assert re.search(r'<span id="tl-label">t = 0\.500 s</span>', out.stdout), out.stdout[-3000:]
