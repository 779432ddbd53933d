# Robust gains designed, not guessed: the controller's model is 4 % heavier than the arm, and all
# it is told is that each link's mass distribution is known to within 5 %. robust_design turns
# that set and the error wanted (|e| <= 0.02 rad) into rho and epsilon for each robust law
# (printed by `torquelab run`); computed torque on the same model is the baseline.
#   torquelab compare examples/experiments/planar2_robust_design.yaml
name: planar2_robust_design
description: Robust inverse dynamics and passivity-based robust control with rho and epsilon from a 5 % set
robot: {name: planar2}
model: {mass_scale: 1.04}                                 # every link's mass and inertia 4 % high
initial: {q: [0.3, 0.5], qd: [0.502654824574367, 0.502654824574367]}   # on the reference: A 2 pi f
controller: {name: ComputedTorque, kp: 100.0, kd: 20.0}
compare:
  - {name: ComputedTorque, kp: 100.0, kd: 20.0}
  - name: RobustInverseDynamics
    kp: 100.0
    kd: 20.0
    robust_design: {relative: 0.05, per: link, error_bound: 0.02, samples: 150}
  - name: PassivityBasedRobust
    lam: 10.0
    kd: 20.0
    robust_design: {relative: 0.05, per: link, error_bound: 0.02, samples: 150}
reference: {kind: sinusoid, amplitude: [0.5, 0.4], frequency: [0.16, 0.2]}   # rad, Hz
control_period: 2.0e-4                                    # s: the switching ripple rho T stays below the bound
duration: 3.0
