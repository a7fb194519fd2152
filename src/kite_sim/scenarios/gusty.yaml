# Gusty: the thesis's combined random-wind test (6.9: noise power 0.05 / 0.05 / 0.005 (m/s)^2/Hz on
# N / E / D) plus two 1 - cos gusts, starting airborne.
description: 22 m/s with white noise on N/E/D (thesis 6.9) and two gusts, airborne start
duration_s: 300
sim:
  step_s: 0.04
  start: airborne
wind:
  speed_mps: 22
  noise_psd: [0.05, 0.05, 0.005]
  noise_sample_s: 0.04
  seed: 42
  gusts:
    - {start_s: 60, duration_s: 4, speed_mps: 5}
    - {start_s: 150, duration_s: 8, speed_mps: -6}
winch:
  gear_ratio: chain
glider:
  preset: aerosonde
  airborne_length_m: 100
  airborne_theta_deg: 40
  pitch_setpoint_deg: 8
controller:
  mode: auto
  cycle:
    deploy_current_a: 20
    retrieve_current_a: 5
    storage_current_a: 4
    pitch_deploy_deg: 20
    pitch_retrieve_deg: 1
    cable_min_m: 80
    cable_max_m: 160
estimator: kalman
