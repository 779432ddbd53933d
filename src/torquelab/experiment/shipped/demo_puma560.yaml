# torquelab demo, part 2: the Puma 560 with its motors and gears (|V| <= 40 V). Gains sized for its
# reflected rotor inertias and back-emf damping (B_22 is about 300 N m s/rad).
name: puma560
description: puma560 regulated to a setpoint under PD and under PD + gravity compensation
robot: {name: puma560}
initial: {q: [0.0, 0.0, -1.5707963267948966, 0.0, 0.0, 0.0]}
reference:
  kind: setpoint
  q: [0.3, 0.7853981633974483, -2.5132741228718345, 0.2, 0.7853981633974483, 0.1]   # rad
controller: {name: PD, label: PD, kp: [1000.0, 2000.0, 1000.0, 100.0, 100.0, 100.0], kd: [50.0, 50.0, 30.0, 2.0, 2.0, 2.0]}
compare:
  - {name: PD, label: PD, kp: [1000.0, 2000.0, 1000.0, 100.0, 100.0, 100.0], kd: [50.0, 50.0, 30.0, 2.0, 2.0, 2.0]}
  - {name: PDGravity, label: PD+gravity, kp: [1000.0, 2000.0, 1000.0, 100.0, 100.0, 100.0], kd: [50.0, 50.0, 30.0, 2.0, 2.0, 2.0]}
duration: 2.0
control_period: 0.001
