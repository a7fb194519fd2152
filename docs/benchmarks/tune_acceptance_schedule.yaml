# Gain schedule by kite tune: ADAPTIVE set-points against the wind estimate, thesis-6.4c.
# Load: kite_control.control.schedule.load(path).at(wind_mps) -> {parameter: value}.
# Between points linear in the wind; outside them the end values.
mode: adaptive
points:
- wind_mps: 22.0
  set:
    adaptive.tension_per_speed2: 8.548164803192181
    adaptive.pitch_deploy_rad: 0.4288617339772126
    adaptive.reel_in_speed_mps: 2.8492234534037806
    adaptive.reel_in_current_max_a: 7.297273019444753
    adaptive.pitch_retrieve_rad: 0.12277793184183212
    adaptive.retrieve_tension_n: 17.431826785731616
    adaptive.pitch_trim_rad_per_n_s: 0.006618697555464821
    adaptive.pitch_rate_rad_per_s: 0.3952823424444969
    adaptive.min_airspeed_mps: 17.836203707641832
    envelope.tension_high_n: 137.30849932197307
    adaptive.cable_max_m: 252.50704846555803
    cycle.cable_min_m: 109.827648550466
    spoiler.fraction: 0.6491631008040342
- wind_mps: 25.0
  set:
    adaptive.tension_per_speed2: 13.161497278036432
    adaptive.pitch_deploy_rad: 0.3600153839811301
    adaptive.reel_in_speed_mps: 3.988293117516503
    adaptive.reel_in_current_max_a: 14.758252642839622
    adaptive.pitch_retrieve_rad: 0.10563536288751108
    adaptive.retrieve_tension_n: 25.00862403699992
    adaptive.pitch_trim_rad_per_n_s: 0.0029101087761780075
    adaptive.pitch_rate_rad_per_s: 0.32831292925879096
    adaptive.min_airspeed_mps: 17.570738784257653
    envelope.tension_high_n: 137.99886817437465
    adaptive.cable_max_m: 293.3092390726659
    cycle.cable_min_m: 118.28842601948477
    spoiler.fraction: 0.32759381100695667
about:
  scenario: thesis-6.4c
  scenario_sha256: 3016b1440c690cdc0b7bde24d7018b20e263f1c8d90264e442679b60847ac96d
  git_commit: d8960a1938bc1721e18ac5ba8639eef118ad7ae0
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
    trial: 45
    search_w: 96.26984632623652
    select_w: 96.43655171230783
    feasible_on_selection_seeds: false
    incumbent: false
  - wind_mps: 25.0
    trial: 133
    search_w: 97.08075880528949
    select_w: 97.65865457568155
    feasible_on_selection_seeds: true
    incumbent: false
