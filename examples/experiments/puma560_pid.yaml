# PID on the Puma 560 with its motors (|V| <= 40 V): the integral supplies the gravity torque
# that PD could only get from an offset; back-calculation anti-windup at the motors' limits.
name: puma560_pid
description: PID regulation of the Puma 560 with output limits and anti-windup
robot: {name: puma560}
initial: {q: qz}
controller:
  name: PID
  bandwidth: 8.0                                         # rad/s: kp, ki, kd from it
  u_max: [200.0, 400.0, 200.0, 30.0, 30.0, 30.0]         # N m
  anti_windup: back_calculation
reference: {kind: setpoint, q: [0.3, 0.785, -2.0, 0.2, 0.785, 0.1]}
duration: 1.5
