# A law of your own in an experiment: my_laws.py beside this file defines SaturatedPDGravity, a
# CompiledLaw; naming it module:Class imports that file (it runs its code) and runs it compiled.
name: puma560_saturated_pd
description: PD + gravity with the proportional term clipped at 0.2 rad, a step from qz to qn
robot: {name: puma560}
initial: {q: qz}
controller: {name: "my_laws:SaturatedPDGravity", kp: [3000, 6000, 3000, 200, 200, 200],
             kd: [200, 300, 60, 5, 5, 5], e_max: 0.2}      # N m/rad, N m s/rad, rad
reference: {kind: setpoint, q: qn}
duration: 3.0                               # s (joint 3 turns by pi, at its 40 V limit a third of the time)
