# torquelab demo, part 1: Spong's planar elbow arm regulated to a setpoint under gravity.
# Plain PD settles at an offset (Kp e = -g(q_des + e)); PD + gravity compensation removes it.
name: planar2
description: planar2 regulated to a setpoint under PD and under PD + gravity compensation
robot: {name: planar2}
initial: {q: [0.0, 0.0]}
reference: {kind: setpoint, q: [0.7853981633974483, 0.5235987755982988]}   # [pi/4, pi/6] rad
controller: {name: PD, label: PD, kp: [100.0, 50.0], kd: [20.0, 8.0]}
compare:
  - {name: PD, label: PD, kp: [100.0, 50.0], kd: [20.0, 8.0]}                # N m/rad, N m s/rad
  - {name: PDGravity, label: PD+gravity, kp: [100.0, 50.0], kd: [20.0, 8.0]}
duration: 4.0            # s
control_period: 0.001    # s
