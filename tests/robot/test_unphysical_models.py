"""Robot models that are not physical are refused, naming the link or joint (issue 8, section 4).

URDF: Pinocchio's parser reads ``mass="abc"`` or ``"nan"`` as a massless link and
accepts a negative mass, a negative moment or a zero axis; torquelab checks the
file's own text first. DH: a singular, infinite or absurdly conditioned M and
oversized tables. The checked forward dynamics never returns inf silently.
"""

import time

import numpy as np
import pytest

import torquelab as tl


def one_joint_urdf(mass="1.0", inertia=("0.1", "0.1", "0.02", "0", "0", "0"), axis="0 0 1",
                   limit='effort="5" velocity="3" lower="-1" upper="1"', dynamics="", origin="0 0 0.1",
                   extra_link=""):
    ixx, iyy, izz, ixy, ixz, iyz = inertia
    return f"""<robot name="one">
  <link name="base"/>
  <link name="arm"><inertial><origin xyz="0 0 0.2"/><mass value="{mass}"/>
    <inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="{ixy}" ixz="{ixz}" iyz="{iyz}"/></inertial></link>
  {extra_link}
  <joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/>
    <origin xyz="{origin}"/><axis xyz="{axis}"/><limit {limit}/>{dynamics}</joint>
</robot>"""


def build(tmp_path, text):
    path = tmp_path / "robot.urdf"
    path.write_text(text)
    return tl.robot.from_urdf(path)


def test_the_reference_file_builds(tmp_path):
    robot = build(tmp_path, one_joint_urdf())
    # Izz about the axis plus m d^2 with the centre 0 m off the z axis: 0.02 kg m^2
    np.testing.assert_allclose(robot.mass_matrix([0.0]), [[0.02]], rtol=1e-12)


@pytest.mark.parametrize("change, match", [
    (dict(mass="-1"), r"link 'arm' mass: expected a number >= 0 \[kg\], got -1"),
    (dict(mass="abc"), r"link 'arm' mass: expected a finite number, got 'abc'"),
    (dict(mass="nan"), r"link 'arm' mass: expected a finite number, got 'nan'"),
    (dict(mass="inf"), r"link 'arm' mass: expected a finite number, got 'inf'"),
    (dict(mass="1e400"), r"link 'arm' mass: expected a finite number, got '1e400' \(overflows"),
    (dict(mass="1_0"), r"link 'arm' mass: expected a finite number, got '1_0'"),
    (dict(inertia=("-5", "0.1", "0.02", "0", "0", "0")), r"link 'arm' inertia: expected a positive semi-definite"),
    (dict(inertia=("0.1", "0.1", "0.3", "0", "0", "0")), r"link 'arm' inertia: .* violate the triangle inequality"),
    (dict(inertia=("0.1", "0.1", "0.1", "0.5", "0", "0")), r"link 'arm' inertia: expected a positive semi-definite"),
    (dict(inertia=("0.1", "nan", "0.1", "0", "0", "0")), r"link 'arm' inertia iyy: expected a finite number"),
    (dict(mass="0"), r"link 'arm' inertia: a massless link \(a frame\) must have zero inertia"),
    (dict(axis="0 0 0"), r"joint 'hinge' axis: expected a nonzero axis"),
    (dict(axis="0 0 x"), r"joint 'hinge' axis: expected a finite number, got 'x'"),
    (dict(axis="0 1"), r"joint 'hinge' axis: expected three numbers, got '0 1'"),
    (dict(limit='effort="5" velocity="3" lower="1" upper="-1"'), r"joint 'hinge' limit: expected lower <= upper, got lower = 1, upper = -1"),
    (dict(limit='effort="-5" velocity="3"'), r"joint 'hinge' limit effort: expected a number >= 0"),
    (dict(limit='effort="5" velocity="-3"'), r"joint 'hinge' limit velocity: expected a number >= 0"),
    (dict(limit='effort="5" velocity="nan"'), r"joint 'hinge' limit velocity: expected a finite number"),
    (dict(dynamics='<dynamics damping="-0.1"/>'), r"joint 'hinge' dynamics damping: expected a number >= 0"),
    (dict(dynamics='<dynamics friction="abc"/>'), r"joint 'hinge' dynamics friction: expected a finite number"),
    (dict(origin="0 nan 0"), r"joint 'hinge' origin xyz: expected a finite number"),
])
def test_unphysical_urdf_numbers_name_the_link_or_joint(tmp_path, change, match):
    with pytest.raises(ValueError, match="path: " + match):
        build(tmp_path, one_joint_urdf(**change))


def test_what_urdf_files_commonly_hold_is_accepted(tmp_path):
    # a massless frame link with zero inertia (panda_link8, ur5's tool0), a thin-disk tensor
    # printed to 6 digits (Ixx + Iyy = Izz up to rounding), a non-unit axis (normalised),
    # lower == upper (exporters' placeholder 0, 0)
    frame = '<link name="frame"><inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>' \
            '<joint name="fix" type="fixed"><parent link="arm"/><child link="frame"/></joint>'
    robot = build(tmp_path, one_joint_urdf(inertia=("0.00333333", "0.00333333", "0.00666667", "0", "0", "0"),
                                           axis="0 0 2", limit='effort="5" velocity="3" lower="0" upper="0"',
                                           extra_link=frame))
    np.testing.assert_allclose(robot.mass_matrix([0.0]), [[0.00666667]], rtol=1e-12)
    # the axis is normalised: one radian of q turns the arm one radian
    R = robot.frame_pose([1.0], "arm")[:3, :3]
    np.testing.assert_allclose(np.arctan2(R[1, 0], R[0, 0]), 1.0, rtol=1e-12)


def test_a_urdf_whose_moving_links_are_all_massless_is_refused(tmp_path):
    massless = one_joint_urdf(mass="0", inertia=("0",) * 6)
    with pytest.raises(ValueError, match="path: the mass matrix M at the zero configuration is singular"):
        build(tmp_path, massless)


BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE robot [
  <!ENTITY a "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa">
  <!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">
  <!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">
  <!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;">
  <!ENTITY e "&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;">
  <!ENTITY f "&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;">
]>
<robot name="&f;"><link name="base"/></robot>
"""

EXTERNAL = """<?xml version="1.0"?>
<!DOCTYPE robot [<!ENTITY secret SYSTEM "file:///etc/passwd">]>
<robot name="&secret;"><link name="base"/></robot>
"""


@pytest.mark.parametrize("text", [BILLION_LAUGHS, EXTERNAL], ids=["billion-laughs", "external-entity"])
def test_entity_declarations_are_refused_quickly(tmp_path, text):
    start = time.perf_counter()
    with pytest.raises(ValueError, match=r"declares XML entities"):
        build(tmp_path, text)
    assert time.perf_counter() - start < 1.0


def test_too_many_urdf_joints_are_refused_before_pinocchio_builds_them(tmp_path):
    links = "".join(f'<link name="l{k}"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" '
                    'ixy="0" ixz="0" iyz="0"/></inertial></link>' for k in range(202))
    joints = "".join(f'<joint name="j{k}" type="revolute"><parent link="l{k}"/><child link="l{k + 1}"/>'
                     '<axis xyz="0 0 1"/><limit effort="1" velocity="1" lower="-1" upper="1"/></joint>'
                     for k in range(201))
    with pytest.raises(ValueError, match="has 201 moving joints; torquelab builds robots of at most 200"):
        build(tmp_path, f'<robot name="snake">{links}{joints}</robot>')


def rod(mass):
    i = mass / 12.0
    return tl.DHLink(a=1.0, mass=mass, com=(-0.5, 0, 0), inertia=np.diag([0.0, i, i]))


@pytest.mark.parametrize("links, match", [
    ([rod(1e300)], r"links: the mass matrix M at the zero configuration is not finite or has entries above 1e\+12"),
    ([tl.DHLink(a=1.0), tl.DHLink(a=1.0)], "links: the mass matrix M at the zero configuration is singular"),
    ([rod(1e8), rod(1e-8)], r"links: the mass matrix M at the zero configuration has condition number"),
    ([rod(1.0)] * 201, r"links: expected at most 200 rows \(joints\), got 201"),
])
def test_dh_tables_with_unusable_mass_matrices_or_too_many_rows_are_refused(links, match):
    with pytest.raises(ValueError, match=match):
        tl.robot.from_dh(links)


def test_a_massless_dh_link_driven_through_a_rotor_is_fine():
    motor = tl.Actuator(J_m=1e-5, B_m=0.0, K_m=0.05, K_b=0.05, R=1.0, r=50.0)
    robot = tl.robot.from_dh([tl.DHLink(a=1.0)], actuators=[motor])
    np.testing.assert_allclose(robot.mass_matrix([0.0]), [[50.0**2 * 1e-5]], rtol=1e-12)


def test_checked_forward_dynamics_refuses_an_overflow_the_kernel_returns():
    robot = tl.robots.load("planar2")
    with pytest.raises(ValueError, match=r"u, qd: the acceleration overflows float64 .* \|u\| up to 1e\+308 N m"):
        robot.forward_dynamics([0, 0], [0, 0], [1e308, 1e308])
    with np.errstate(all="ignore"):
        raw = robot.kernel().forward(np.zeros(2), np.zeros(2), np.full(2, 1e308))
    assert not np.all(np.isfinite(raw))  # the kernel stays unchecked (the fast path)


def test_a_padded_mass_is_refused_as_urdfdom_would(tmp_path):
    """urdfdom drops an inertial whose mass reads ' 1 ' (and M becomes singular): say so up front."""
    with pytest.raises(ValueError, match=r"link 'arm' mass: expected a finite number, got ' 1 '"):
        build(tmp_path, one_joint_urdf(mass=" 1 "))
