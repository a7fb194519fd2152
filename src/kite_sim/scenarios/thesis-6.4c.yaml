# Thesis Table 6.4 row (Figure 6.4c series): wind 22 m/s, gear 2, retrieve 3 A, deploy 25 A,
# retrieve pitch -3 deg. The thesis reports 130 W mechanical, 80 W electrical (62% efficiency).
# As in the thesis's Chapter 6 model the storage drum and the cable's drag are left out (eq 3.29);
# the cable-length limits are not given there and are our choice.
description: thesis Table 6.4 - 22 m/s, gear 2, retrieve 3 A, deploy 25 A, retrieve pitch -3 deg
duration_s: 300
sim:
  step_s: 0.04
  start: airborne
wind:
  speed_mps: 22
  seed: 1
winch:
  gear_ratio: 2
  storage_drum: false
tether:
  drag_coefficient: 0
glider:
  preset: aerosonde
  airborne_length_m: 100
  airborne_theta_deg: 40
  pitch_setpoint_deg: 20
controller:
  mode: auto
  cycle:
    deploy_current_a: 25
    retrieve_current_a: 3
    storage_current_a: 0
    pitch_deploy_deg: 20
    pitch_retrieve_deg: -3
    cable_min_m: 80
    cable_max_m: 160
  limits:
    # the thesis's Chapter 6 runs held 20-25 A through minutes-long reel-outs, so its model did not
    # enforce the 12.5 A continuous rating (Table 6.3); our rms limit would cut AUTO to 12.5 A within
    # a 600 s run: off here, as there (the peak limit stays)
    main_current_cont_a: 29
  thesis_mech_w: 130
  thesis_elec_w: 80
estimator: lag
