# What a real loop meets: the arm carries a 0.5 kg payload its controller does not know of, the
# controller's model is 20 % off (seeded), a 5 N m step disturbance hits joint 1 at t = 0.8 s, and
# the law sees q and qd through a 4096-count encoder with a little noise. Computed torque leaves
# an error it cannot cancel.
name: planar2_mismatch_disturbance_noise
description: Computed torque with an unmodelled payload, a wrong model, a step disturbance and a noisy encoder
seed: 7
robot: {name: planar2, payload: {mass: 0.5}}             # kg at the tool frame
model: {perturbation: 0.2}                               # masses, centres of mass, inertias off by up to 20 %
initial: {q: [0.0, 0.0]}
controller: {name: ComputedTorque, bandwidth: 12.0}
reference: {kind: sinusoid, amplitude: [0.4, 0.3], frequency: [0.5, 0.8]}   # rad, Hz
disturbances:
  - {kind: step, torque: [5.0, 0.0], time: 0.8}          # N m from t = 0.8 s
measurement: {q_noise: 1.0e-4, qd_noise: 1.0e-3, encoder_counts: 4096}   # rad, rad/s, counts/rev
duration: 2.0
