# Gain schedule by kite tune: ADAPTIVE set-points against the wind estimate, thesis-6.4c.
# Load: kite_control.control.schedule.load(path).at(wind_mps) -> {parameter: value}.
# Between points linear in the wind; outside them the end values.
mode: adaptive
points:
- wind_mps: 22.0
  set:
    adaptive.tension_per_speed2: 6.766730391584443
    adaptive.pitch_deploy_rad: 0.4888572328216887
    adaptive.reel_in_speed_mps: 2.8363391824659123
    adaptive.reel_in_current_max_a: 13.494671762194864
    adaptive.pitch_retrieve_rad: 0.07239581223446843
    adaptive.retrieve_tension_n: 22.702745663123345
    adaptive.pitch_trim_rad_per_n_s: 0.00245103304836263
    adaptive.pitch_rate_rad_per_s: 0.09497492294673963
    adaptive.min_airspeed_mps: 18.860576160089302
    envelope.tension_high_n: 137.4598642332278
    adaptive.cable_max_m: 249.5170138590118
    cycle.cable_min_m: 63.9416647178191
    spoiler.fraction: 0.3665627813109607
- wind_mps: 25.0
  set:
    adaptive.tension_per_speed2: 11.709557252436976
    adaptive.pitch_deploy_rad: 0.3687800460645728
    adaptive.reel_in_speed_mps: 3.5169910826068196
    adaptive.reel_in_current_max_a: 16.054134927315683
    adaptive.pitch_retrieve_rad: 0.04171633587002751
    adaptive.retrieve_tension_n: 26.425058362984277
    adaptive.pitch_trim_rad_per_n_s: 0.004885239727481792
    adaptive.pitch_rate_rad_per_s: 0.12135111117086503
    adaptive.min_airspeed_mps: 20.6208244233564
    envelope.tension_high_n: 149.9544691494925
    adaptive.cable_max_m: 237.61110270216227
    cycle.cable_min_m: 77.85398370030414
    spoiler.fraction: 0.4382509392123882
about:
  scenario: thesis-6.4c
  scenario_sha256: 3016b1440c690cdc0b7bde24d7018b20e263f1c8d90264e442679b60847ac96d
  git_commit: 5fb98db892939af101a23be7b67da3d3cd56300c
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
    trial: 106
    search_w: 69.70787203041061
    select_w: 69.95707466827679
    feasible_on_selection_seeds: false
    incumbent: false
  - wind_mps: 25.0
    trial: 107
    search_w: 90.28949333560384
    select_w: 91.35442261764497
    feasible_on_selection_seeds: true
    incumbent: false
