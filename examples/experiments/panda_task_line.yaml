# Task space on a redundant arm: the Panda's hand moves 10 cm along world x and turns 0.3 rad
# about world z, rest to rest, under Khatib's operational-space law; the extra joint is left
# to the law's null space.
name: panda_task_line
description: Panda hand 10 cm along x and 0.3 rad about z in 1 s, operational-space control
robot: {name: panda}
initial: {q: ready}
controller: {name: OperationalSpace, bandwidth: 15.0}
reference: {kind: line, offset: [0.1, 0.0, 0.0], rotation: [0.0, 0.0, 0.3], duration: 1.0}   # m, rad, s
duration: 1.2
