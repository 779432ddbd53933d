"""Bad input at the public boundary: a ValueError (or FileNotFoundError) that
names the argument, never a NumPy or Pinocchio traceback."""

import numpy as np
import pytest

import torquelab as tl


@pytest.fixture(scope="module")
def planar2():
    return tl.robots.load("planar2")


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda r: r.mass_matrix([0.1]), r"q: expected shape \(2,\), got shape \(1,\)"),
        (lambda r: r.mass_matrix([0.1, np.nan]), "q: expected finite"),
        (lambda r: r.coriolis_matrix([0, 0], [1, 2, 3]), r"qd: expected shape \(2,\)"),
        (lambda r: r.gravity_torque("ab"), "q: expected"),
        (lambda r: r.inverse_dynamics([0, 0], [0, 0], [[1, 2]]), r"qdd: expected shape \(2,\)"),
        (lambda r: r.forward_dynamics([0, 0], [0, 0], [np.inf, 0]), "u: expected finite"),
        (lambda r: r.state_derivative(0.0, [0, 0, 0], [0, 0]), r"z: expected shape \(4,\)"),
        (lambda r: r.frame_pose([0, 0], "nope"), "frame: expected one of"),
        (lambda r: r.jacobian([0, 0], kind="spatial"), "kind: expected one of"),
        (lambda r: r.frame_pose([0, 0], frame_name="tool"), r"unknown keyword argument\(s\) \['frame_name'\]"),
    ],
)
def test_robot_queries_validate(planar2, call, match):
    with pytest.raises(ValueError, match=match):
        call(planar2)


def test_unknown_robot_lists_the_names():
    with pytest.raises(ValueError, match=r"name: expected one of \['panda', 'pendulum', 'planar2', 'puma560', 'ur5'\], got 'puma'"):
        tl.robots.load("puma")


def test_unknown_robot_option_is_refused():
    with pytest.raises(ValueError, match="motors"):
        tl.robots.load("puma560", motors=False)


@pytest.mark.parametrize(
    "link, match",
    [
        (dict(mass=-1.0), "mass: expected a number >= 0"),
        (dict(inertia=np.diag([1.0, -1.0, 1.0])), "inertia: expected a positive semi-definite"),
        (dict(inertia=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]), "inertia: expected a symmetric"),
        (dict(com=(0, 0)), r"com: expected shape \(3,\)"),
        (dict(joint="spherical"), "joint: expected 'revolute' or 'prismatic'"),
        (dict(a=float("nan")), "a: expected a finite number"),
    ],
)
def test_dh_rows_validate(link, match):
    with pytest.raises(ValueError, match=match):
        tl.robot.from_dh([tl.DHLink(**link)])


def test_dh_table_validates_as_a_whole():
    with pytest.raises(ValueError, match="convention"):
        tl.robot.from_dh([tl.DHLink()], convention="craig")
    with pytest.raises(ValueError, match="links: expected a non-empty"):
        tl.robot.from_dh([])
    with pytest.raises(ValueError, match=r"links\[0\]"):
        tl.robot.from_dh([{"a": 1.0, "bogus": 2}])
    with pytest.raises(ValueError, match=r"links\[0\].mass"):
        tl.robot.from_dh([{"a": 1.0, "mass": -2}])
    with pytest.raises(ValueError, match="tool: expected a homogeneous transform"):
        tl.robot.from_dh([tl.DHLink()], tool=np.ones((4, 4)))
    with pytest.raises(ValueError, match="gravity"):
        tl.robot.from_dh([tl.DHLink()], gravity=(0, 0))


def test_missing_urdf_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="path: no URDF file"):
        tl.robot.from_urdf(tmp_path / "nope.urdf")


def test_broken_urdf_is_a_value_error(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'><joint oops")
    with pytest.raises(ValueError, match="path: could not parse URDF"):
        tl.robot.from_urdf(bad)


def test_robot_is_immutable_where_it_matters(planar2):
    with pytest.raises(ValueError):
        planar2.poses["down"][0] = 1.0
    with pytest.raises(TypeError):
        planar2.poses["new"] = np.zeros(2)
    B = planar2.damping
    B[0, 0] = 5.0
    assert planar2.damping[0, 0] == 0.0


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: tl.Actuator(J_m=1, B_m=1, K_m=1, K_b=1, R=1, r=1, Vmax=3), r"unknown keyword argument\(s\) \['Vmax'\]"),
        (lambda: tl.DHLink(aa=1.0), r"unknown keyword argument\(s\) \['aa'\]"),
        (lambda: tl.DHLink(q_limits=1.0), r"q_limits: expected \(lower, upper\)"),
        (lambda: tl.robot.from_urdf(None), "path: expected a file path"),
        (lambda: tl.robots.load(["planar2"]), "name: expected one of"),
        (lambda: tl.robots.load("planar2", actuators="no"), "actuators: expected True or False"),
        (lambda: tl.robot.from_dh([tl.DHLink()], name=3), "name: expected a str"),
        (lambda: tl.Robot(tl.robots.load("planar2").pinocchio_model(), poses=[1, 2]), "poses: expected a mapping"),
        (lambda: tl.Robot(tl.robots.load("planar2").pinocchio_model(), actuators=5), "actuators: expected a sequence"),
        (lambda: tl.robots.load("planar2").jacobian([0, 0], kind=[]), "kind: expected one of"),
        (lambda: tl.robots.load("planar2").state_derivative("abc", [0, 0, 0, 0], [0, 0]), "t: expected a real number"),
        (lambda: tl.control.ConstantTorque([]), "u0: expected one torque per joint"),
        (lambda: tl.control.check_controller(tl.control.PD(1.0, 1.0), None), "robot: expected a torquelab Robot"),
        (lambda: tl.control.check_controller(tl.control.PD(1.0, 1.0), tl.robots.load("planar2"), n_trials="a"), "n_trials: expected an int"),
    ],
)
def test_more_bad_input_is_named(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_robot_attributes_cannot_be_reassigned(planar2):
    with pytest.raises(AttributeError, match="immutable"):
        planar2.tool_frame = "link1"
    with pytest.raises(AttributeError, match="immutable"):
        planar2.n = 3


def test_locked_joints_as_a_string_is_refused():
    import os

    path = os.path.join(tl.robots.example_robot_data_dir(), "panda_description", "urdf", "panda.urdf")
    with pytest.raises(ValueError, match="locked_joints: expected a list of joint names"):
        tl.robot.from_urdf(path, locked_joints="panda_finger_joint1")
