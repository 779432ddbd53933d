# A robot from a URDF file (the path is relative to this file), given motors and gears here.
name: two_link_urdf
description: A two-link arm from two_link.urdf with geared DC motors, PD + gravity along a cubic
robot:
  urdf: two_link.urdf
  actuators:                                             # one motor model for every joint
    - {J_m: 2.0e-5, B_m: 1.0e-5, K_m: 0.05, K_b: 0.05, R: 1.0, r: 50.0, V_max: 24.0}
controller: {name: PDGravity, bandwidth: 12.0}
reference: {kind: cubic, q_end: [0.6, -0.8], duration: 1.0}
duration: 1.5
