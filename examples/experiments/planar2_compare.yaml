# torquelab compare planar2_compare.yaml: one quintic, four laws, one table and one report.
name: planar2_compare
description: PD, PD + gravity, PID and computed torque on the same move
robot: {name: planar2}
initial: {q: [0.0, 0.0]}
controller: {name: PDGravity}
compare:
  - {name: PD}                                           # default gains, omega = 10 rad/s
  - {name: PDGravity}
  - {name: PID}
  - {name: ComputedTorque}
reference: {kind: quintic, q_end: [0.8, 0.5], duration: 1.0}
duration: 1.5
