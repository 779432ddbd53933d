# How stiff must planar2's joints be before a rigid-model PD + gravity stops noticing the springs, and
# where should its encoders sit? A grid over the joint stiffness K (motor inertia 0.05 kg m^2: the
# motor-spring mode at sqrt(K / J)) and the encoder side. On the link side (non-collocated) the loop is
# unstable at every K when nothing damps the springs: the two-mass loop's characteristic polynomial
# I J s^4 + K (I + J) s^2 + K kd s + K kp has no s^3 term; it only grows more slowly as K rises.
# On the motor side it is stable, and the link sags by the springs' deflection K^-1 g(q), which falls with K.
name: flexible_joint_stiffness
description: PD + gravity (rigid model) on planar2 with elastic joints, a grid over K and the encoder side
robot:
  name: planar2
  elasticity: {stiffness: 400.0, motor_inertia: 0.05, measured: link}
initial: {q: [0.0, 0.0]}
controller: {name: PDGravity, bandwidth: 10.0}
reference: {kind: quintic, q_end: [0.6, 0.4], duration: 0.4}
duration: 0.6                                       # s
control_period: 0.0005                              # s
sweep:
  grid:
    robot.elasticity.stiffness: [400.0, 1600.0, 6400.0, 25600.0]   # N m/rad
    robot.elasticity.measured: [link, motor]
  metrics: [rms_error, max_error, final_error, effort]
  success: {max_error: 0.1}                         # rad
