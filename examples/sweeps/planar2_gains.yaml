# A 3 x 3 grid over the PD + gravity bandwidth and damping ratio on planar2: which (omega, zeta)
# tracks this quintic best? `torquelab sweep` writes a heat map per metric into report.html.
name: planar2_gains
description: PD + gravity on planar2 along a quintic, a grid over the default gains' omega and zeta
robot: {name: planar2}
initial: {q: [0.0, 0.0]}
controller: {name: PDGravity, bandwidth: 10.0}
reference: {kind: quintic, q_end: [0.6, 0.4], duration: 0.4}
duration: 0.5                                       # s
sweep:
  grid:
    controller.bandwidth: [5.0, 10.0, 20.0]         # rad/s
    controller.damping_ratio: [0.5, 1.0, 1.5]       # -
  metrics: [rms_error, max_error, settling_time, effort]
  success: {max_error: 0.1}                         # rad
