"""The 3-D view without a browser: its parts, its key frames, its scene data, its page, its failures.

The parts and poses are checked against independent paths: Pinocchio's own
geometry placements (``updateGeometryPlacements``, what MeshcatVisualizer
draws) for the URDF meshes, ``Robot.frame_pose`` for the tool, the link
lengths of the DH table for the primitives.
"""

import base64
import json
import re

import numpy as np
import pytest
from view3d_helpers import joint_run, sweep_q

import torquelab as tl
from torquelab.plot._meshes import cluster, decimate, vertex_normals
from torquelab.plot._view3d_scene import (LIMIT_TOL, frame_indices, primitive_parts, robot_parts, run_frames)

POSE_TOL = 1e-12  # m: the same Pinocchio forward kinematics evaluated twice in float64
PAGE_LIMIT_BYTES = 15e6  # the bound on a report; one view of the heaviest built-in arm is far below


def _sphere(n=40):
    """A closed UV sphere of radius 1 (an oracle with known normals: the positions themselves)."""
    th, ph = np.meshgrid(np.linspace(0, np.pi, n), np.linspace(0, 2 * np.pi, 2 * n, endpoint=False), indexing="ij")
    v = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=-1).reshape(-1, 3)
    faces = []
    for i in range(n - 1):
        for j in range(2 * n):
            a, b = i * 2 * n + j, i * 2 * n + (j + 1) % (2 * n)
            c, d = a + 2 * n, b + 2 * n
            faces += [[a, c, b], [b, c, d]]
    return v, np.array(faces)


def test_decimation_keeps_the_shape_within_a_cell_and_the_budget():
    v, f = _sphere()
    small_v, small_f = decimate(v, f, 500)
    assert 50 < small_f.shape[0] <= 500
    radius = np.linalg.norm(small_v, axis=1)
    # vertex clustering moves a vertex by less than a grid cell; a cell of the grid that gives <= 500
    # triangles of a unit sphere is well under 0.25 of its diameter
    assert np.all(np.abs(radius - 1) < 0.25)
    assert small_f.max() < small_v.shape[0] and np.all(np.diff(np.sort(small_f, axis=1), axis=1) > 0)


def test_decimation_leaves_a_small_mesh_alone():
    v, f = _sphere(8)
    out_v, out_f = decimate(v, f, 10_000)
    assert out_v is not None and np.array_equal(out_f, f) and np.array_equal(out_v, v)


def test_cluster_of_one_cell_is_nothing_and_normals_point_outward():
    v, f = _sphere(12)
    cv, cf = cluster(v, f, 1)
    assert cf.shape[0] == 0
    normals = vertex_normals(v, f)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-12)
    assert np.all(np.einsum("ij,ij->i", normals, v) > 0.9)  # a sphere's normal is its position (coarse mesh)


def test_frame_indices_bound_the_rate_and_the_count():
    t = np.linspace(0.0, 10.0, 10_001)
    idx = frame_indices(t)
    assert idx[0] == 0 and idx[-1] == 10_000 and len(idx) == 301  # 30 per second of run time
    assert len(frame_indices(np.linspace(0, 1000, 100_001))) == 2000  # and 2000 at most
    assert np.array_equal(frame_indices(np.linspace(0, 1, 5)), np.arange(5))


def test_dh_primitives_are_sized_from_the_links():
    robot = tl.robots.load("puma560")
    parts = primitive_parts(robot)
    boxes = [p for p in parts if p.shape == "box"]
    cylinders = [p for p in parts if p.shape == "cylinder"]
    assert len(cylinders) == robot.n
    model = robot.pinocchio_model()
    lengths = sorted(np.linalg.norm(model.jointPlacements[j].translation) for j in range(1, model.njoints))
    lengths = [x for x in lengths if x > 1e-9]
    drawn = sorted(p.size[1] for p in boxes)
    for x in lengths:  # every nonzero link offset of the table has its box, that long
        assert min(abs(d - x) for d in drawn) < 1e-12


def test_urdf_meshes_sit_where_pinocchio_places_its_geometry():
    # the independent path: Pinocchio's own visual model, placed by updateGeometryPlacements
    import os

    import pinocchio as pin

    from torquelab.robot.library import example_robot_data_dir, urdf_file

    robot = tl.robots.load("ur5")
    parts, note = robot_parts(robot)
    assert note is None and all(p.shape == "mesh" for p in parts)
    assert sum(p.faces.shape[0] for p in parts) <= 60_000
    path, _ = urdf_file("ur5")
    model = pin.buildModelFromUrdf(path)
    geom = pin.buildGeomFromUrdf(model, path, pin.GeometryType.VISUAL,
                                 package_dirs=[os.path.dirname(os.path.dirname(example_robot_data_dir()))])
    q = sweep_q(robot, np.array([0.7]))[0]
    data, gdata = model.createData(), geom.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, geom, gdata)
    t = np.array([0.0, 0.7])
    frames = run_frames(joint_run(robot, np.vstack([q, q]), t), robot)
    by_name = {p.name: p for p in parts}
    for k, obj in enumerate(geom.geometryObjects):
        part = by_name[obj.name]
        drawn = frames.joints[-1, part.joint] @ part.placement
        np.testing.assert_allclose(drawn, gdata.oMg[k].homogeneous, atol=POSE_TOL)
    np.testing.assert_allclose(frames.joints[-1, frames.tool_joint] @ frames.tool_placement,
                               robot.frame_pose(q), atol=POSE_TOL)


def test_joints_at_a_limit_are_flagged():
    robot = tl.robots.load("ur5")
    lower, upper = robot.position_limits
    t = np.linspace(0, 1, 31)
    q = np.zeros((31, robot.n))
    q[10:20, 0] = upper[0] - LIMIT_TOL / 2  # within the tolerance of the upper limit
    q[25:, 1] = lower[1] - 0.1  # past the lower one
    frames = run_frames(joint_run(robot, q, t), robot)
    assert np.array_equal(np.flatnonzero(frames.at_limit[:, 0]), np.arange(10, 20))
    assert np.array_equal(np.flatnonzero(frames.at_limit[:, 1]), np.arange(25, 31))
    assert not frames.at_limit[:, 2:].any()


def _commands(page):
    import umsgpack

    packed = json.loads(re.search(r"var COMMANDS = (\[.*?\]);</script>", page, re.S).group(1))
    return [umsgpack.unpackb(base64.b64decode(c)) for c in packed]


def test_the_page_holds_the_animation_paths_and_limit_tracks():
    robot = tl.robots.load("puma560")
    t = np.linspace(0.0, 2.0, 2001)
    q = sweep_q(robot, t, amplitude=3.0)  # wide swings: some joints reach their limits
    result = joint_run(robot, q, t, q_des=q + 0.01)
    view = tl.plot.view3d(result)
    assert view.frames == (61,) and view.duration == pytest.approx(2.0)
    assert "http://" not in view.html.replace("http://www.w3.org/1999/xhtml", "")
    cmds = _commands(view.html)
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    paths = {a["path"] for a in anim["animations"]}
    assert {f"/torquelab/run0/robot/j{j}" for j in range(1, 7)} <= paths
    limited = run_frames(result, robot).at_limit.any(axis=0)
    assert limited.any()
    assert {f"/torquelab/run0/robot/j{j + 1}/limit" for j in np.flatnonzero(limited)} == \
        {p for p in paths if p.endswith("/limit")}
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    assert {"/torquelab/run0/paths/actual", "/torquelab/run0/paths/reference"} <= objects
    # the key frames of joint 3's position track are its frame origin from forward kinematics (float32)
    track = next(a for a in anim["animations"] if a["path"] == "/torquelab/run0/robot/j3")["clip"]["tracks"]
    position = next(tr for tr in track if tr["name"] == ".position")
    idx = frame_indices(t)
    k = 20
    assert position["keys"][k]["time"] == pytest.approx(t[idx[k]], rel=1e-6)
    expected = robot.frame_pose(q[idx[k]], "link2")[:3, 3]  # standard DH: joint 3 turns about z_2
    np.testing.assert_allclose(position["keys"][k]["value"], expected, atol=1e-6)  # float32 storage


def test_a_task_run_shows_its_target_frame():
    robot = tl.robots.load("ur5")
    t = np.linspace(0, 1, 101)
    q = sweep_q(robot, t)
    poses = np.array([robot.frame_pose(x) for x in q])
    zeros6, zeros = np.zeros((101, 6)), np.zeros((101, robot.n))
    result = tl.Result(t=t, q=q, qd=zeros, u=zeros, u_commanded=zeros, z=np.zeros((101, 0)),
                       reference={"pose": poses, "velocity": zeros6, "acceleration": zeros6}, success=True,
                       message="", reference_kind="task", task_frame=robot.tool_frame, pose=poses,
                       sigma_min=np.ones(101), spec={"robot": robot.spec()})
    frames = run_frames(result, robot)
    np.testing.assert_allclose(frames.reference, frames.tool, atol=POSE_TOL)  # tracked exactly, by construction
    cmds = _commands(tl.plot.view3d(result, max_faces=2000).html)
    assert any(c["type"] == "set_object" and c["path"] == "/torquelab/run0/target" for c in cmds)


def test_a_comparison_is_one_page_under_the_size_bound():
    robot = tl.robots.load("panda")
    t = np.linspace(0, 1, 201)
    runs = {"a": joint_run(robot, sweep_q(robot, t), t), "b": joint_run(robot, sweep_q(robot, t, amplitude=0.3), t)}
    view = tl.plot.view3d(runs, layout="side")
    assert view.frames == (31, 31) and len(view.html) < PAGE_LIMIT_BYTES
    assert "runs: a, b" in view.html
    assert view._repr_html_().startswith('<iframe class="torquelab-view3d" srcdoc="')


def test_bad_arguments_are_named():
    robot = tl.robots.load("planar2")
    t = np.linspace(0, 1, 11)
    result = joint_run(robot, np.zeros((11, 2)), t)
    with pytest.raises(ValueError, match="layout: expected 'ghost' or 'side'"):
        tl.plot.view3d(result, layout="stacked")
    with pytest.raises(ValueError, match="fps"):
        tl.plot.view3d(result, fps=0)
    with pytest.raises(ValueError, match="result: expected a Result"):
        tl.plot.view3d([result])
    with pytest.raises(ValueError, match="robot: has 6 joints, result 'run' has 2"):
        tl.plot.view3d(result, tl.robots.load("puma560"))
    bare = tl.Result(t=t, q=np.zeros((11, 2)), qd=np.zeros((11, 2)), u=np.zeros((11, 2)),
                     u_commanded=np.zeros((11, 2)), z=np.zeros((11, 0)), reference={}, success=True, message="")
    with pytest.raises(ValueError, match="robot: result 'run' has no spec"):
        tl.plot.view3d(bare)
    nan = joint_run(robot, np.full((11, 2), np.nan), t)
    with pytest.raises(ValueError, match="no sample with finite joint positions"):
        tl.plot.view3d(nan)


def test_a_result_shows_its_view_in_jupyter():
    robot = tl.robots.load("planar2")
    t = np.linspace(0, 1, 11)
    result = joint_run(robot, sweep_q(robot, t), t)
    view = result.view3d(fps=5)
    assert isinstance(view, tl.plot.View3D) and view.frames == (6,)
    assert "result.view3d()" in result._repr_html_()  # the summary says how
    assert view._repr_html_().startswith("<iframe") and 'srcdoc="&lt;!DOCTYPE html&gt;' in view._repr_html_()


_ONE_LINK = """<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/>
  <link name="upper">
    <inertial><origin xyz="0.25 0 0"/><mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <visual><geometry><mesh filename="MESH"/></geometry></visual>
  </link>
  <link name="tool"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="0" velocity="0"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="upper"/><child link="tool"/><origin xyz="0.5 0 0"/></joint>
</robot>
"""


@pytest.mark.parametrize("mesh, why", [("big.stl", "more than MAX_MESH_BYTES"),
                                       ("/dev/zero", "not a regular file")])
def test_a_mesh_too_large_or_not_a_file_is_refused_before_it_is_read(tmp_path, mesh, why):
    if mesh == "big.stl":
        with open(tmp_path / mesh, "wb") as fh:  # sparse: 60 MB on paper, nothing on disk
            fh.truncate(60_000_000)
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(_ONE_LINK.replace("MESH", mesh))
    robot = tl.robot.from_urdf(urdf)
    parts, note = robot_parts(robot)
    assert why in note and "boxes and cylinders" in note
    assert {p.shape for p in parts} <= {"box", "cylinder"}


def test_a_urdf_mesh_beside_it_is_found_and_drawn(tmp_path):
    import trimesh  # writes the STL here (a box), as an exporter would

    trimesh.creation.box(extents=(0.5, 0.05, 0.05)).export(tmp_path / "upper.stl")
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(_ONE_LINK.replace("MESH", "upper.stl"))
    parts, note = robot_parts(tl.robot.from_urdf(urdf))
    assert note is None and [p.shape for p in parts] == ["mesh"]
    np.testing.assert_allclose(np.ptp(parts[0].vertices, axis=0), (0.5, 0.05, 0.05), atol=1e-6)  # float32 STL
