# Gain schedule by kite tune: ADAPTIVE set-points against the wind estimate, thesis-6.4c.
# Load: kite_control.control.schedule.load(path).at(wind_mps) -> {parameter: value}.
# Between points linear in the wind; outside them the end values.
mode: adaptive
points:
- wind_mps: 22.0
  set:
    adaptive.tension_per_speed2: 15.239892571447728
    adaptive.pitch_deploy_rad: 0.398174490570453
    adaptive.reel_in_speed_mps: 4.7064684842928495
    adaptive.reel_in_current_max_a: 10.943330035598631
    adaptive.pitch_retrieve_rad: 0.11052785640895979
    adaptive.retrieve_tension_n: 23.33513588812065
    adaptive.pitch_trim_rad_per_n_s: 0.0038607580241276818
    adaptive.pitch_rate_rad_per_s: 0.05840322726676275
    adaptive.min_airspeed_mps: 18.47691759726049
    envelope.tension_high_n: 138.15075474795117
    adaptive.cable_max_m: 244.04084718061193
    cycle.cable_min_m: 115.18888309103437
    spoiler.fraction: 0.042213964405624534
- wind_mps: 25.0
  set:
    adaptive.tension_per_speed2: 15.098973138701572
    adaptive.pitch_deploy_rad: 0.45753958852763976
    adaptive.reel_in_speed_mps: 3.905240732886521
    adaptive.reel_in_current_max_a: 17.383226845585263
    adaptive.pitch_retrieve_rad: 0.01850040382363142
    adaptive.retrieve_tension_n: 26.711845132442633
    adaptive.pitch_trim_rad_per_n_s: 0.007924909967307804
    adaptive.pitch_rate_rad_per_s: 0.09857703679496391
    adaptive.min_airspeed_mps: 22.791382926162232
    envelope.tension_high_n: 128.5670003092521
    adaptive.cable_max_m: 233.21318139579338
    cycle.cable_min_m: 62.02044394169612
    spoiler.fraction: 0.3986383808636852
about:
  scenario: thesis-6.4c
  scenario_sha256: 3016b1440c690cdc0b7bde24d7018b20e263f1c8d90264e442679b60847ac96d
  git_commit: f4d7827e154d9eab3435b368aa2da3cae711c0ea
  fixed_overrides:
  - wind.noise_psd=[0.05,0.05,0.005]
  training_seeds:
  - 1
  - 2
  select_k: 4
  select_seeds:
  - 11
  - 12
  - 13
  validate_winds:
  - 22.0
  - 23.5
  - 25.0
  validate_seeds:
  - 101
  - 102
  - 103
  - 104
  - 105
  validate_duration: 600.0
  points:
  - wind_mps: 22.0
    trial: 108
    search_w: 58.32659410159437
    select_w: 58.614216184641435
    feasible_on_selection_seeds: false
    incumbent: false
  - wind_mps: 25.0
    trial: 145
    search_w: 119.78406199728104
    select_w: 120.00613911585286
    feasible_on_selection_seeds: true
    incumbent: false
