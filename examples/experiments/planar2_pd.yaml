# Independent-joint PD on Spong's planar elbow arm: under gravity it settles at an offset,
# where Kp e = -g(q_des + e) (the report's metrics show the final error).
name: planar2_pd
description: PD regulation of planar2 to a setpoint; gravity leaves an offset
robot: {name: planar2}
initial: {q: [0.0, 0.0]}                                 # rad
controller: {name: PD, kp: [100.0, 50.0], kd: [20.0, 8.0]}   # N m/rad, N m s/rad
reference: {kind: setpoint, q: [0.785, 0.524]}           # rad
duration: 2.0                                            # s
