"""URDF robots keep what their file says (issue 14): joint damping in B, friction as
the Coulomb term, effort as torque limits, velocity as speed limits; ``limits=False`` /
``friction=False`` give the bare rigid-body model.

The expected numbers are read from the URDF files with xml.etree here, independently
of Pinocchio's parser that the library uses.
"""

import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import torquelab as tl


def urdf_joint_values(path, names):
    """{joint name: {effort, velocity, damping, friction}} as the file writes them."""
    root = ET.parse(path).getroot()
    out = {}
    for joint in root.findall("joint"):
        if joint.get("name") not in names:
            continue
        limit, dyn = joint.find("limit"), joint.find("dynamics")
        out[joint.get("name")] = {
            "effort": float(limit.get("effort")),
            "velocity": float(limit.get("velocity")),
            "damping": float(dyn.get("damping", 0.0)) if dyn is not None else 0.0,
            "friction": float(dyn.get("friction", 0.0)) if dyn is not None else 0.0,
        }
    return [out[j] for j in names]


def library_urdf(*parts):
    return os.path.join(tl.robots.example_robot_data_dir(), *parts)


@pytest.mark.parametrize("name, path", [
    ("panda", ("panda_description", "urdf", "panda.urdf")),
    ("ur5", ("ur_description", "urdf", "ur5_robot.urdf")),
])
def test_builtin_urdf_robots_have_their_files_limits_and_damping(name, path):
    robot = tl.robots.load(name)
    file = urdf_joint_values(library_urdf(*path), robot.joint_names)
    np.testing.assert_array_equal(robot.torque_limits, [j["effort"] for j in file])
    assert robot.torque_limit_kinds == ("effort",) * robot.n
    np.testing.assert_array_equal(robot.velocity_limits, [j["velocity"] for j in file])
    np.testing.assert_array_equal(np.diag(robot.damping), [j["damping"] for j in file])
    np.testing.assert_array_equal(robot.coulomb, [j["friction"] for j in file])


def test_panda_numbers_are_the_ones_the_issue_quotes():
    robot = tl.robots.load("panda")
    np.testing.assert_array_equal(robot.torque_limits, [87, 87, 87, 87, 12, 12, 12])
    assert np.all(np.diag(robot.damping) == 0.003)


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_builtin_without_limits_and_friction_is_the_bare_rigid_body_model(name):
    full, bare = tl.robots.load(name), tl.robots.load(name, limits=False, friction=False)
    assert np.all(np.isinf(bare.torque_limits)) and bare.torque_limit_kinds == ("none",) * bare.n
    assert np.all(np.isinf(bare.velocity_limits))
    assert not np.any(bare.damping) and not np.any(bare.coulomb)
    q = np.linspace(-0.5, 0.5, full.n)
    np.testing.assert_array_equal(bare.mass_matrix(q), full.mass_matrix(q))
    # the only difference in the dynamics is B qd
    qd = np.linspace(1.0, -1.0, full.n)
    np.testing.assert_allclose(full.inverse_dynamics(q, qd, 0 * q) - bare.inverse_dynamics(q, qd, 0 * q),
                               full.damping @ qd, rtol=0, atol=1e-12)


HAND_WRITTEN = """<?xml version="1.0"?>
<robot name="two">
  <link name="base"/>
  <link name="arm">
    <inertial><origin xyz="0.25 0 0"/><mass value="2.0"/>
      <inertia ixx="0.001" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="slider">
    <inertial><mass value="0.5"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="tip"><inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit effort="40" velocity="3.5" lower="-2" upper="2.5"/>
    <dynamics damping="0.7" friction="1.5"/>
  </joint>
  <joint name="extend" type="prismatic">
    <parent link="arm"/><child link="slider"/><origin xyz="0.5 0 0"/><axis xyz="1 0 0"/>
    <limit effort="0" velocity="0" lower="0" upper="0.3"/>
    <dynamics damping="4.0"/>
  </joint>
  <joint name="tool" type="fixed"><parent link="slider"/><child link="tip"/></joint>
</robot>
"""


@pytest.fixture
def two(tmp_path):
    path = tmp_path / "two.urdf"
    path.write_text(HAND_WRITTEN)
    return path


def test_hand_written_urdf_round_trips_into_the_robot(two):
    robot = tl.robot.from_urdf(two)
    assert robot.joint_names == ("shoulder", "extend")
    np.testing.assert_array_equal(np.diag(robot.damping), [0.7, 4.0])
    np.testing.assert_array_equal(robot.coulomb, [1.5, 0.0])
    # effort="0" velocity="0" is the exporters' placeholder: no limit
    np.testing.assert_array_equal(robot.torque_limits, [40.0, np.inf])
    assert robot.torque_limit_kinds == ("effort", "none")
    np.testing.assert_array_equal(robot.velocity_limits, [3.5, np.inf])
    lo, hi = robot.position_limits
    np.testing.assert_array_equal(lo, [-2.0, 0.0])
    np.testing.assert_array_equal(hi, [2.5, 0.3])
    # the friction terms act in the dynamics: u = M qdd + C qd + B qd + F_c sign(qd) + g
    q, qd = np.array([0.3, 0.1]), np.array([2.0, -0.5])
    extra = robot.inverse_dynamics(q, qd, [0, 0]) - tl.robot.from_urdf(two, friction=False).inverse_dynamics(q, qd, [0, 0])
    np.testing.assert_allclose(extra, [0.7 * 2.0 + 1.5, 4.0 * -0.5], rtol=0, atol=1e-12)
    again = tl.Robot.from_spec(robot.spec())
    np.testing.assert_array_equal(again.damping, robot.damping)
    np.testing.assert_array_equal(again.torque_limits, robot.torque_limits)


def test_user_friction_replaces_the_files_values(two):
    robot = tl.robot.from_urdf(two, joint_viscous=[0.1, 0.2], joint_coulomb={"extend": 0.4})
    np.testing.assert_array_equal(np.diag(robot.damping), [0.1, 0.2])
    np.testing.assert_array_equal(robot.coulomb, [1.5, 0.4])  # the mapping replaces only "extend"
    bare = tl.robot.from_urdf(two, friction=False, joint_coulomb={"extend": 0.4})
    np.testing.assert_array_equal(bare.coulomb, [0.0, 0.4])
    assert not np.any(bare.damping)


@pytest.mark.parametrize("options", [
    {},
    {"limits": False},
    {"friction": False},
    {"limits": False, "friction": False, "joint_viscous": {"shoulder": 0.25}},
])
def test_spec_rebuilds_every_urdf_option_exactly(two, options):
    robot = tl.robot.from_urdf(two, **options)
    again = tl.Robot.from_spec(robot.spec())
    for attr in ("damping", "coulomb", "torque_limits", "velocity_limits"):
        np.testing.assert_array_equal(getattr(again, attr), getattr(robot, attr), err_msg=attr)
    assert again.torque_limit_kinds == robot.torque_limit_kinds


def test_the_tighter_of_effort_and_actuator_limit_applies(two):
    # this motor's voltage limit is r K_m / R V_max = 50 * 0.05 / 1 * 24 = 60 N m
    motor = tl.Actuator(J_m=1e-5, B_m=1e-5, K_m=0.05, K_b=0.05, R=1.0, r=50.0, V_max=24.0)
    robot = tl.robot.from_urdf(two, actuators=[motor, motor])
    np.testing.assert_allclose(robot.torque_limits, [40.0, 60.0])
    assert robot.torque_limit_kinds == ("effort", "voltage")


@pytest.mark.parametrize("flag", ["limits", "friction"])
def test_flags_must_be_booleans(two, flag):
    with pytest.raises(ValueError, match=f"{flag}: expected True or False, got 'no'"):
        tl.robot.from_urdf(two, **{flag: "no"})


def test_fast_computed_torque_move_saturates_panda_joint1_at_its_effort_limit():
    robot = tl.robots.load("panda")
    q0 = robot.poses["ready"]
    q1 = q0 + np.array([2.0, 0, 0, 0, 0, 0, 0])
    # quintic peak acceleration 5.77 * 2 rad / (0.25 s)^2 = 185 rad/s^2 against M_11 ~ 0.53 kg m^2
    # asks for ~100 N m on joint 1, above its 87 N m
    ref = tl.trajectory.quintic(q0, q1, 0.25)
    law = tl.control.ComputedTorque.from_bandwidth(robot, 20.0)
    res = tl.simulate(robot, law, ref, t_final=0.4, q0=q0)
    assert res.success
    assert res.saturated[:, 0].any() and res.saturation_fraction[0] > 0
    assert np.abs(res.u_commanded[:, 0]).max() > 87.0
    assert np.abs(res.u[:, 0]).max() == 87.0  # clipped exactly at the file's effort
    np.testing.assert_array_equal(np.abs(res.u[res.saturated[:, 0], 0]), 87.0)
    assert "panda_joint1 was at its effort limit" in res.message
    # the same move on the bare model asks for and gets more
    bare = tl.robots.load("panda", limits=False)
    free = tl.simulate(bare, law, ref, t_final=0.4, q0=q0)
    assert not free.saturated.any() and np.abs(free.u[:, 0]).max() > 87.0


def test_builtin_options_round_trip_through_the_spec_and_pickle():
    import pickle

    bare = tl.robots.load("panda", limits=False, friction=False)
    for again in (tl.Robot.from_spec(bare.spec()), pickle.loads(pickle.dumps(bare))):
        assert np.all(np.isinf(again.torque_limits)) and not np.any(again.damping)
    full = pickle.loads(pickle.dumps(tl.robots.load("panda")))
    np.testing.assert_array_equal(full.torque_limits, [87, 87, 87, 87, 12, 12, 12])
