# Baseline: the field winch (chain gear 48/14) and the Aerosonde in a steady 22 m/s wind, on the
# ground at the end of 30 m of laid-out tether until the controller launches it.
description: steady 22 m/s, chain gear 3.43, Aerosonde on the ground, light sensor noise
duration_s: 300
sim:
  step_s: 0.04
  motor_model: quasi_static
  start: ground
wind:
  speed_mps: 22
  noise_psd: [0.0, 0.0, 0.0]
  seed: 1
winch:
  gear_ratio: chain
glider:
  preset: aerosonde
  ground_length_m: 30
  pitch_setpoint_deg: 5
controller:
  mode: auto
  cycle:
    deploy_current_a: 15    # the controller's default: at 20 A this winch holds the glider at its 0 V point
    retrieve_current_a: 5
    storage_current_a: 4
    pitch_deploy_deg: 20
    pitch_retrieve_deg: 1
    cable_min_m: 80
    cable_max_m: 160
estimator: lag
