# The Monte Carlo of the speed section, scaled down: computed torque on planar2 with an unmodelled
# payload of 0 to 3 kg and a 20 % perturbed model; how often does it stay within 10 mrad?
name: planar2_monte_carlo
description: computed torque on planar2, unmodelled payload U(0, 3) kg, 20 % model error (seeded draws)
robot: {name: planar2, payload: {mass: 0.0}}
model: {perturbation: 0.2}
initial: {q: [0.0, 0.0]}
controller: {name: ComputedTorque, bandwidth: 20.0}
reference: {kind: quintic, q_end: [0.6, 0.4], duration: 0.4}
duration: 0.5                                       # s
sweep:
  random:
    samples: 10
    seed: 7
    draws:
      robot.payload.mass: {dist: uniform, low: 0.0, high: 3.0}     # kg
      seed: {dist: integer, low: 0, high: 1000}                    # the model perturbation's seed
  metrics: [rms_error, max_error, saturation, energy]
  success: {max_error: 0.01}                        # rad
