# torquelab compare flexible_joint_compare.yaml: rigid-model laws on an arm whose gears are springs,
# against the flexible-joint feedback linearization (Spong's reduced model, relative degree 4).
name: flexible_joint_compare
description: PD, PD + gravity and computed torque (rigid models, link encoders) vs feedback linearization on planar2 with elastic joints
robot:
  name: planar2
  # K = 400 N m/rad, J = 0.05 kg m^2: the motor-spring mode near sqrt(K/J) = 90 rad/s. With nothing
  # damping the springs, feedback of the link angle through them is unstable at any K (the Routh argument
  # in docs/lecture_notes.md); the rigid laws blow up, the flexible-joint law tracks
  elasticity: {stiffness: 400.0, motor_inertia: 0.05, measured: link}
initial: {q: [0.0, 0.0]}
controller: {name: FlexibleFeedbackLinearization, pole: 15.0}
compare:
  - {name: PD}                                           # default gains, omega = 10 rad/s, on the rigid limit
  - {name: PDGravity}
  - {name: ComputedTorque, bandwidth: 20.0}
  - {name: FlexibleFeedbackLinearization, pole: 15.0}
reference: {kind: quintic, q_end: [0.8, 0.5], duration: 1.0}
duration: 1.5
control_period: 0.0005
