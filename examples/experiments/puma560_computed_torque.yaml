# Computed torque (joint-space inverse dynamics) on the Puma 560 with its motors and gears:
# the model cancels M, C, B and g, so the error obeys e'' + kd e' + kp e = 0 per joint.
name: puma560_computed_torque
description: Computed torque on the Puma 560 along a quintic from qz to qn (omega = 20 rad/s)
robot: {name: puma560}
initial: {q: qz}
controller: {name: ComputedTorque, bandwidth: 20.0}      # kp = omega^2, kd = 2 zeta omega
reference: {kind: quintic, q_end: qn, duration: 1.5}     # s
duration: 2.0
control_period: 0.001
