# Open loop: zero torque lets the pendulum swing freely from horizontal (integrated in
# continuous time to tight tolerances: its energy stays put, up to the motor-free damping 0).
name: pendulum_constant_torque
description: A free pendulum (u = 0) released from horizontal, continuous-time integration
robot: {name: pendulum}
initial: {q: zero}
controller: {name: ConstantTorque, u0: [0.0]}            # N m
reference: {kind: setpoint, q: down}                     # logged only: an open loop ignores it
duration: 2.0
control_period: null                                     # continuous time (solve_ivp)
integrator: {method: DOP853, rtol: 1.0e-10, atol: 1.0e-12}
