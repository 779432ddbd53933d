# The motors' own input: VoltageDrive turns PD + gravity's torques into armature voltages
# V = R / (r K_m) u; the amplifiers clip at 40 V (voltages.png shows the limits).
name: puma560_voltage_drive
description: PD + gravity through the motor amplifiers (voltage commands)
robot: {name: puma560}
initial: {q: qz}
controller:
  name: VoltageDrive
  torque_controller: {name: PDGravity, kp: [1000.0, 2000.0, 1000.0, 100.0, 100.0, 100.0], kd: [50.0, 50.0, 30.0, 2.0, 2.0, 2.0]}
reference: {kind: trapezoidal, q_end: qn, qd_max: 1.5, qdd_max: 4.0}   # rad/s, rad/s^2
duration: 1.5
