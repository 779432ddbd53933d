# PD + gravity compensation tracking a quintic; the gains come from a bandwidth
# (kp = M_ii omega^2, kd = 2 zeta omega M_ii - B_ii at the initial pose: docs/experiments.md).
name: planar2_pd_gravity
description: PD + gravity compensation along a quintic, default gains for omega = 15 rad/s
robot: {name: planar2}
initial: {q: down}                                       # a pose of the robot
controller: {name: PDGravity, bandwidth: 15.0}           # rad/s
reference: {kind: quintic, q_end: [0.0, 1.0], duration: 1.0}
duration: 1.5
