# Task space: the UR5 draws a 3 cm circle in the horizontal plane through its tool's start,
# the tool's orientation held, under the lecture's task-space inverse dynamics (geometric
# Jacobian, proper rotation error). It starts on the circle at the circle's speed.
name: ur5_task_circle
description: UR5 tool on a 3 cm circle in 1 s, orientation held, task-space inverse dynamics (omega = 20 rad/s)
robot: {name: ur5}
initial: {q: [0.3, -1.2, 1.5, -1.9, -0.8, 0.4]}          # rad: away from the wrist singularity
controller: {name: TaskSpaceInverseDynamics, bandwidth: 20.0}
reference: {kind: circle, radius: 0.03, period: 1.0}     # m, s; the plane's normal is world z
duration: 1.0
