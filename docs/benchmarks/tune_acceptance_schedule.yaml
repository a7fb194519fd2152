# Gain schedule by kite tune: ADAPTIVE set-points against the wind estimate, thesis-6.4c.
# Load: kite_control.control.schedule.load(path).at(wind_mps) -> {parameter: value}.
# Between points linear in the wind; outside them the end values.
mode: adaptive
points:
- wind_mps: 22.0
  set:
    adaptive.tension_per_speed2: 6.4794939933815066
    adaptive.pitch_deploy_rad: 0.3864399924656924
    adaptive.reel_in_speed_mps: 2.6752201353078937
    adaptive.reel_in_current_max_a: 11.270179813236512
    adaptive.pitch_retrieve_rad: 0.11311560938660316
    adaptive.retrieve_tension_n: 29.02929669679678
    adaptive.pitch_trim_rad_per_n_s: 0.006271902053999707
    adaptive.pitch_rate_rad_per_s: 0.3312714540242311
    adaptive.min_airspeed_mps: 18.39418842653828
    envelope.tension_high_n: 125.08641366451695
    adaptive.cable_max_m: 200.3736568389557
    cycle.cable_min_m: 96.27008012632378
    spoiler.fraction: 0.6888391498169384
- wind_mps: 25.0
  set:
    adaptive.tension_per_speed2: 2.3881715405435187
    adaptive.pitch_deploy_rad: 0.5154453275076075
    adaptive.reel_in_speed_mps: 4.2821413061685405
    adaptive.reel_in_current_max_a: 11.073096466353574
    adaptive.pitch_retrieve_rad: 0.09186279818427157
    adaptive.retrieve_tension_n: 30.517450205057354
    adaptive.pitch_trim_rad_per_n_s: 0.00858248510385928
    adaptive.pitch_rate_rad_per_s: 0.3670580409127069
    adaptive.min_airspeed_mps: 18.375099744460883
    envelope.tension_high_n: 128.2118643025175
    adaptive.cable_max_m: 292.30824204291946
    cycle.cable_min_m: 93.89747573962207
    spoiler.fraction: 0.7490128107937718
about:
  scenario: thesis-6.4c
  scenario_sha256: 3016b1440c690cdc0b7bde24d7018b20e263f1c8d90264e442679b60847ac96d
  git_commit: 7a4bafb67696e085e06bafd3c8a7928c744b2676-dirty:3f33cf0ee128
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
    trial: 148
    search_w: 60.26987875542623
    select_w: 60.80094122443568
    feasible_on_selection_seeds: true
    incumbent: false
  - wind_mps: 25.0
    trial: 145
    search_w: 155.61843679592988
    select_w: 155.4213088863385
    feasible_on_selection_seeds: true
    incumbent: false
